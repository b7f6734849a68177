// Seeded, platform-independent random numbers for the simulator. std:: distributions are
// implementation-defined, so they would break byte-identical output across standard libraries.
#pragma once

#include <cmath>
#include <cstdint>

namespace lfslam::sim {

/// SplitMix64 finaliser: a strong 64-bit mix, used as a counter-based hash.
inline uint64_t mix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// Hash of a seed and up to three counters.
inline uint64_t hash64(uint64_t seed, uint64_t a, uint64_t b = 0, uint64_t c = 0) {
  return mix64(mix64(mix64(seed ^ mix64(a)) ^ b) ^ c);
}

/// A small sequential generator (SplitMix64 stream).
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  /// Next 64 random bits.
  uint64_t next() { return mix64(state_++ * 0x9e3779b97f4a7c15ULL + 0x632be59bd9b4e019ULL); }
  /// Uniform in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  /// Uniform integer in [lo, hi].
  int integer(int lo, int hi) {
    return lo + static_cast<int>(next() % static_cast<uint64_t>(hi - lo + 1));
  }
  /// Log-uniform in [lo, hi), lo > 0.
  double logUniform(double lo, double hi) { return lo * std::pow(hi / lo, uniform()); }

 private:
  uint64_t state_;
};

/// Approximately standard normal from 64 hash bits: the sum of four 16-bit uniforms (Irwin-Hall),
/// rescaled to unit variance. Cheap enough for per-pixel sensor noise.
inline float gaussianFromBits(uint64_t bits) {
  const uint32_t s =
      static_cast<uint32_t>(bits & 0xffff) + static_cast<uint32_t>((bits >> 16) & 0xffff) +
      static_cast<uint32_t>((bits >> 32) & 0xffff) + static_cast<uint32_t>(bits >> 48);
  // Mean 4 * 32767.5, variance 4 * 65536^2 / 12.
  return (static_cast<float>(s) - 131070.0f) * (1.7320508f / 65536.0f);
}

/// Three approximately standard normal values from one 64-bit hash: each the sum of three 7-bit
/// uniforms (Irwin-Hall, already close to Gaussian), rescaled to unit variance. One hash per
/// pixel for its three colour channels keeps sensor noise cheap.
inline void gaussian3FromBits(uint64_t bits, float out[3]) {
  // Channel c owns bits [21c, 21c + 21): all three channels' sums at once, each in its own
  // 21-bit field (a sum is at most 381, so the fields cannot carry into each other).
  constexpr uint64_t kLow7 = 127u | (127u << 21) | (uint64_t{127} << 42);
  const uint64_t sums = (bits & kLow7) + ((bits >> 7) & kLow7) + ((bits >> 14) & kLow7);
  for (int c = 0; c < 3; ++c) {
    const uint32_t s = static_cast<uint32_t>(sums >> (21 * c)) & 511u;
    // Mean 3 * 63.5, variance 3 * (128^2 - 1) / 12 = 4095.75.
    // Through int: an unsigned conversion costs a 64-bit one on x86-64.
    out[c] = (static_cast<float>(static_cast<int>(s)) - 190.5f) * (1.0f / 63.998f);
  }
}

}  // namespace lfslam::sim
