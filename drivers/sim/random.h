// SPDX-License-Identifier: GPL-3.0-or-later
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

}  // namespace lfslam::sim
