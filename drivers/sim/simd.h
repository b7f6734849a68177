// SPDX-License-Identifier: GPL-3.0-or-later
// Four-float vectors for the simulator's per-pixel colour work. GCC (and Clang) vector
// extensions: SSE2 or NEON, no target flags. Every lane computes exactly what the scalar code
// would, so results do not depend on which path is compiled.
#pragma once

#include <cstdint>
#include <cstring>

#include <opencv2/core.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace lfslam::sim {

using Float4 = float __attribute__((vector_size(16)));
using Int4 = int32_t __attribute__((vector_size(16)));    // also the lane masks of comparisons
using UInt4 = uint32_t __attribute__((vector_size(16)));  // wrapping multiplies, logical shifts

/// A vector with all four lanes `v`.
inline Float4 splat(float v) { return Float4{v, v, v, v}; }
inline Int4 splat(int v) { return Int4{v, v, v, v}; }

/// Four bytes (a BGRA texel) as four floats. GCC widens bytes one at a time unless told how:
/// SSE2 has no single widening instruction.
inline Float4 bytesToFloat4(const uint8_t* bytes) {
#if defined(__SSE2__)
  int32_t packed;
  std::memcpy(&packed, bytes, sizeof(packed));
  const __m128i zero = _mm_setzero_si128();
  const __m128i words = _mm_unpacklo_epi8(_mm_cvtsi32_si128(packed), zero);
  return _mm_cvtepi32_ps(_mm_unpacklo_epi16(words, zero));
#else
  return Float4{static_cast<float>(bytes[0]), static_cast<float>(bytes[1]),
                static_cast<float>(bytes[2]), static_cast<float>(bytes[3])};
#endif
}

/// Sensor noise for a span of pixels: three approximately standard normal values per pixel
/// (lanes 0-2; lane 3 is junk). The span's start counter is hashed (lowbias32, a bijection, so
/// distinct counters never share a stream) to seed four xorshift32 lanes; each pixel steps them
/// and sums three 10-bit uniforms of each lane (Irwin-Hall, close to Gaussian), rescaled to unit
/// variance. Shifts and xors only per pixel: SSE2 has no 32-bit multiply for a hash per pixel.
class NoiseStream {
 public:
  explicit NoiseStream(uint32_t counter) {
    UInt4 h = UInt4{counter, counter, counter, counter} + UInt4{0, 1, 2, 3};
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    state_ = h | 1u;  // xorshift must not start at 0
  }
  Float4 next() {
    state_ ^= state_ << 13;
    state_ ^= state_ >> 17;
    state_ ^= state_ << 5;
    const UInt4 sum = (state_ & 1023u) + ((state_ >> 10) & 1023u) + ((state_ >> 20) & 1023u);
    // Mean 3 * 511.5, variance 3 * (1024^2 - 1) / 12. Through int: cvtdq2ps is signed.
    return (__builtin_convertvector(__builtin_convertvector(sum, Int4), Float4) - 1534.5f) *
           (1.0f / 511.99976f);
  }

 private:
  UInt4 state_;
};

/// Stores the first three lanes as bytes, rounded and saturated as cv::saturate_cast<uchar>.
inline void storeBgr(Float4 v, cv::Vec3b& out) {
#if defined(__SSE2__)
  // Round to nearest even (as cvRound), then saturate through int16 to uint8.
  const __m128i ints = _mm_cvtps_epi32(v);
  const __m128i bytes = _mm_packus_epi16(_mm_packs_epi32(ints, ints), ints);
  const int32_t packed = _mm_cvtsi128_si32(bytes);
  std::memcpy(out.val, &packed, 3);
#else
  for (int c = 0; c < 3; ++c) out[c] = cv::saturate_cast<uchar>(v[c]);
#endif
}

}  // namespace lfslam::sim
