// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/depth/descriptors.h"

#include <algorithm>
#include <cstring>

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#define LFSLAM_DESCRIPTORS_SSE2 1
#else
#define LFSLAM_DESCRIPTORS_SSE2 0
#endif

#include "descriptors_cl.h"

namespace lfslam {
namespace {

// Clamped gradients of the definition are the plain ones on the image with its border replicated;
// clamped sample positions are plain reads of gradients with theirs replicated.
constexpr int kPad = 2;  // Gradient border: the reach of the sample patterns.

// Step 1 of the definition in descriptors.h for image rows `rows` into gu and gv, (w + 2 kPad) x
// (h + 2 kPad) buffers with the gradient of pixel (x, y) at (x + kPad, y + kPad), with the left
// and right borders replicated. `padded` is the image with a 1 px replicated border.
void sobelRows(const cv::Mat& padded, cv::Mat& gu, cv::Mat& gv, const cv::Range& rows) {
  const int w = padded.cols - 2;
  for (int y = rows.start; y < rows.end; ++y) {
    const uchar* rm = padded.ptr<uchar>(y) + 1;  // Rows y-1, y, y+1 of the image; column x at [x].
    const uchar* r0 = padded.ptr<uchar>(y + 1) + 1;
    const uchar* rp = padded.ptr<uchar>(y + 2) + 1;
    uchar* ou = gu.ptr<uchar>(y + kPad) + kPad;
    uchar* ov = gv.ptr<uchar>(y + kPad) + kPad;
    int x = 0;
#if LFSLAM_DESCRIPTORS_SSE2
    // 16 pixels at a time in 16-bit lanes; packus saturates exactly as clamp(d + 128, 0, 255).
    const __m128i zero = _mm_setzero_si128(), offset = _mm_set1_epi16(128);
    auto load = [&](const uchar* p) {
      return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
    };
    auto gradients = [&](int x0, __m128i& du, __m128i& dv) {
      __m128i out_u[2], out_v[2];
      const __m128i m_l = load(rm + x0 - 1), m_c = load(rm + x0), m_r = load(rm + x0 + 1);
      const __m128i c_l = load(r0 + x0 - 1), c_r = load(r0 + x0 + 1);
      const __m128i p_l = load(rp + x0 - 1), p_c = load(rp + x0), p_r = load(rp + x0 + 1);
      for (int half = 0; half < 2; ++half) {
        auto widen = [&](__m128i v) {
          return half == 0 ? _mm_unpacklo_epi8(v, zero) : _mm_unpackhi_epi8(v, zero);
        };
        const __m128i ml = widen(m_l), mc = widen(m_c), mr = widen(m_r);
        const __m128i cl = widen(c_l), cr = widen(c_r);
        const __m128i pl = widen(p_l), pc = widen(p_c), pr = widen(p_r);
        const __m128i right = _mm_add_epi16(_mm_add_epi16(mr, pr), _mm_add_epi16(cr, cr));
        const __m128i left = _mm_add_epi16(_mm_add_epi16(ml, pl), _mm_add_epi16(cl, cl));
        const __m128i below = _mm_add_epi16(_mm_add_epi16(pl, pr), _mm_add_epi16(pc, pc));
        const __m128i above = _mm_add_epi16(_mm_add_epi16(ml, mr), _mm_add_epi16(mc, mc));
        out_u[half] = _mm_add_epi16(_mm_sub_epi16(right, left), offset);
        out_v[half] = _mm_add_epi16(_mm_sub_epi16(below, above), offset);
      }
      du = _mm_packus_epi16(out_u[0], out_u[1]);
      dv = _mm_packus_epi16(out_v[0], out_v[1]);
    };
    // Reads reach one column past the block on each side, inside the padded image; the last
    // block may overlap the one before it (same values).
    auto store = [&](int x0) {
      __m128i du, dv;
      gradients(x0, du, dv);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(ou + x0), du);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(ov + x0), dv);
    };
    if (w >= 16) {
      for (x = 0; x + 16 <= w; x += 16) store(x);
      if (x < w) store(w - 16);
      x = w;
    }
#endif
    for (; x < w; ++x) {
      const int d_u =
          (rm[x + 1] + 2 * r0[x + 1] + rp[x + 1]) - (rm[x - 1] + 2 * r0[x - 1] + rp[x - 1]);
      const int d_v = (rp[x - 1] + 2 * rp[x] + rp[x + 1]) - (rm[x - 1] + 2 * rm[x] + rm[x + 1]);
      ou[x] = static_cast<uchar>(std::clamp(d_u + 128, 0, 255));
      ov[x] = static_cast<uchar>(std::clamp(d_v + 128, 0, 255));
    }
    for (uchar* o : {ou, ov}) {
      std::memset(o - kPad, o[0], kPad);
      std::memset(o + w, o[w - 1], kPad);
    }
  }
}

// Replicates the first and last rows of a gradient buffer into its top and bottom borders.
void replicateRows(cv::Mat& g) {
  const int h = g.rows - 2 * kPad;
  for (int y = 0; y < kPad; ++y) {
    std::memcpy(g.ptr<uchar>(y), g.ptr<uchar>(kPad), static_cast<size_t>(g.cols));
    std::memcpy(g.ptr<uchar>(h + kPad + y), g.ptr<uchar>(h + kPad - 1),
                static_cast<size_t>(g.cols));
  }
}

#if LFSLAM_DESCRIPTORS_SSE2
// Transposes 16 rows of 16 bytes in place: four rounds of interleaving rows i and i + 8 each
// rotate the 8-bit (row, column) index by one bit, so four make (column, row).
inline void transpose16x16(__m128i r[16]) {
  for (int round = 0; round < 4; ++round) {
    __m128i t[16];
    for (int i = 0; i < 8; ++i) {
      t[2 * i] = _mm_unpacklo_epi8(r[i], r[i + 8]);
      t[2 * i + 1] = _mm_unpackhi_epi8(r[i], r[i + 8]);
    }
    for (int i = 0; i < 16; ++i) r[i] = t[i];
  }
}
#endif

// Step 2 of the definition for image rows `rows`: byte i of pixel x's descriptor is the gradient
// buffer's row of sample i at column x + its dx.
void describeRows(const cv::Mat& gu, const cv::Mat& gv, DescriptorImage& out,
                  const cv::Range& rows) {
  const int w = out.cols;
  for (int y = rows.start; y < rows.end; ++y) {
    const uchar* sample[kDescriptorBytes];
    for (size_t i = 0; i < kDuPattern.size(); ++i)
      sample[i] = gu.ptr<uchar>(y + kPad + kDuPattern[i].dy) + kPad + kDuPattern[i].dx;
    for (size_t i = 0; i < kDvPattern.size(); ++i)
      sample[kDuPattern.size() + i] =
          gv.ptr<uchar>(y + kPad + kDvPattern[i].dy) + kPad + kDvPattern[i].dx;
    uchar* d = out.ptr<uchar>(y);
    int x = 0;
#if LFSLAM_DESCRIPTORS_SSE2
    // 16 pixels at a time: 16 rows of 16 bytes transposed into 16 descriptors (reads stay inside
    // the kPad border); the last block may overlap the one before it.
    auto block = [&](int x0) {
      __m128i r[16];
      for (int i = 0; i < 16; ++i)
        r[i] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(sample[i] + x0));
      transpose16x16(r);
      for (int j = 0; j < 16; ++j)
        _mm_storeu_si128(reinterpret_cast<__m128i*>(d + (x0 + j) * kDescriptorBytes), r[j]);
    };
    if (w >= 16) {
      for (x = 0; x + 16 <= w; x += 16) block(x);
      if (x < w) block(w - 16);
      x = w;
    }
#endif
    for (; x < w; ++x)
      for (int i = 0; i < kDescriptorBytes; ++i) d[x * kDescriptorBytes + i] = sample[i][x];
  }
}

// Rows per parallel stripe.
constexpr int kStripeRows = 32;

}  // namespace

DescriptorImage computeDescriptorsCpu(const cv::Mat& gray) {
  CV_Assert(gray.type() == CV_8UC1 && !gray.empty());
  const int w = gray.cols, h = gray.rows;
  cv::Mat padded;
  // Isolated: a view into a larger image must not take its border from the pixels around it.
  cv::copyMakeBorder(gray, padded, 1, 1, 1, 1, cv::BORDER_REPLICATE | cv::BORDER_ISOLATED);
  cv::Mat gu(h + 2 * kPad, w + 2 * kPad, CV_8UC1), gv(gu.size(), CV_8UC1);
  DescriptorImage out(gray.size(), CV_8UC(kDescriptorBytes));
  const int stripes = (h + kStripeRows - 1) / kStripeRows;
  auto rowsOf = [&](const cv::Range& r) {
    return cv::Range(r.start * kStripeRows, std::min(h, r.end * kStripeRows));
  };
  cv::parallel_for_(cv::Range(0, stripes),
                    [&](const cv::Range& r) { sobelRows(padded, gu, gv, rowsOf(r)); });
  replicateRows(gu);
  replicateRows(gv);
  cv::parallel_for_(cv::Range(0, stripes),
                    [&](const cv::Range& r) { describeRows(gu, gv, out, rowsOf(r)); });
  return out;
}

DescriptorKernel::DescriptorKernel(ComputeContext& context) : context_(context) {
  const cl::Program program = context_.program("descriptors.cl", kernels::kDescriptorsCl);
  sobel_ = context_.kernel(program, "sobel");
  describe_ = context_.kernel(program, "describe");
}

DescriptorImage DescriptorKernel::compute(const cv::Mat& gray) {
  CV_Assert(gray.type() == CV_8UC1 && !gray.empty());
  const cl_int w = gray.cols, h = gray.rows;
  const size_t pixels = gray.total();
  const cv::Mat continuous = gray.isContinuous() ? gray : gray.clone();
  cl::Buffer& image = image_.reserve(context_, pixels);
  if (const cl_int err =
          context_.queue().enqueueWriteBuffer(image, CL_FALSE, 0, pixels, continuous.ptr());
      err != CL_SUCCESS) {
    throw ComputeError("descriptors: clEnqueueWriteBuffer failed: " + clErrorName(err));
  }
  cl::Buffer& grad_u = grad_u_.reserve(context_, pixels);
  cl::Buffer& grad_v = grad_v_.reserve(context_, pixels);
  cl::Buffer& descriptors = descriptors_.reserve(context_, pixels * kDescriptorBytes);

  setArgs(sobel_, image, w, h, grad_u, grad_v);
  setArgs(describe_, grad_u, grad_v, w, h, descriptors);
  const cl::NDRange global(static_cast<size_t>(w), static_cast<size_t>(h));
  context_.enqueue(sobel_, global);
  context_.enqueue(describe_, global);

  DescriptorImage out(gray.size(), CV_8UC(kDescriptorBytes));
  context_.download(descriptors, out);  // In-order queue: waits for both kernels.
  return out;
}

}  // namespace lfslam
