// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/refocus/see_through_refocus.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include <opencv2/core/utility.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "see_through_refocus_cl.h"

namespace lfslam {
namespace {

// Checks the inputs against the geometry (std::invalid_argument on misuse); returns the number
// of channels (1 or 3).
int validateInputs(const ArrayGeometry& geometry, const std::vector<cv::Mat>& images,
                   const std::vector<cv::Mat>& static_masks, const cv::Mat& disparity) {
  const int view_count = geometry.viewCount();
  const int ref = geometry.referenceView();
  if (static_cast<int>(images.size()) != view_count ||
      static_cast<int>(static_masks.size()) != view_count)
    throw std::invalid_argument("see-through refocus: " + std::to_string(images.size()) +
                                " images and " + std::to_string(static_masks.size()) +
                                " masks for " + std::to_string(view_count) + " views");
  if (images[static_cast<size_t>(ref)].empty())
    throw std::invalid_argument("see-through refocus: the reference view's image is empty");
  const int type = images[static_cast<size_t>(ref)].type();
  if (type != CV_8UC3 && type != CV_8UC1)
    throw std::invalid_argument("see-through refocus: images must be CV_8UC3 or CV_8UC1");
  for (int k = 0; k < view_count; ++k) {
    const cv::Mat& image = images[static_cast<size_t>(k)];
    const cv::Mat& mask = static_masks[static_cast<size_t>(k)];
    const std::string view = "see-through refocus: view " + std::to_string(k);
    if (image.empty()) {  // A missing view: nothing of it may claim to be static.
      if (!mask.empty() && (mask.type() != CV_8UC1 || cv::countNonZero(mask) != 0))
        throw std::invalid_argument(view + " has no image but a mask with static pixels");
      continue;
    }
    if (image.type() != type)
      throw std::invalid_argument(view + "'s image type differs from the reference's");
    if (image.size() != geometry.size(k))
      throw std::invalid_argument(view + "'s image size differs from its calibration");
    if (mask.type() != CV_8UC1 || mask.size() != image.size())
      throw std::invalid_argument(view + "'s static mask must be CV_8UC1 of the image's size");
  }
  if (disparity.type() != CV_32FC1 || disparity.size() != geometry.size(ref))
    throw std::invalid_argument(
        "see-through refocus: the disparity must be CV_32FC1 of the reference's size");
  return CV_MAT_CN(type);
}

// Checks `options` against the views (std::invalid_argument on misuse).
void validateOptions(const ArrayGeometry& geometry, const SeeThroughOptions& options) {
  const size_t view_count = static_cast<size_t>(geometry.viewCount());
  if ((!options.gains.empty() && options.gains.size() != view_count) ||
      (!options.nearest.empty() && options.nearest.size() != view_count))
    throw std::invalid_argument("see-through refocus: " + std::to_string(options.gains.size()) +
                                " gains and " + std::to_string(options.nearest.size()) +
                                " visibility buffers for " + std::to_string(view_count) + " views");
  for (size_t k = 0; k < options.nearest.size(); ++k) {
    const cv::Mat& nearest = options.nearest[k];
    if (static_cast<int>(k) != geometry.referenceView() &&
        (nearest.type() != CV_32FC1 || nearest.size() != geometry.size(static_cast<int>(k))))
      throw std::invalid_argument("see-through refocus: view " + std::to_string(k) +
                                  "'s visibility buffer must be CV_32FC1 of its size");
  }
}

// What the per-pixel loop needs of one view.
struct ViewSource {
  const cv::Mat* image = nullptr;
  const cv::Mat* mask = nullptr;
  const ViewWarp* warp = nullptr;
  int width = 0, height = 0;         // 0 for a missing view: no position is inside.
  const cv::Mat* nearest = nullptr;  // nearestDisparities() of the view, or none
  float gain[3] = {1, 1, 1};
};

template <int kChannels>
void refocusRows(const std::vector<ViewSource>& views, int ref, const cv::Mat& disparity,
                 float margin, const cv::Range& rows, SeeThroughImage& out) {
  using Pixel = cv::Vec<uchar, kChannels>;
  const ViewSource& reference = views[static_cast<size_t>(ref)];
  for (int y = rows.start; y < rows.end; ++y) {
    const Pixel* ref_row = reference.image->ptr<Pixel>(y);
    const uchar* ref_mask = reference.mask->ptr<uchar>(y);
    const float* disp_row = disparity.ptr<float>(y);
    Pixel* out_row = out.image.ptr<Pixel>(y);
    uchar* unseen_row = out.unseen.ptr<uchar>(y);
    uchar* rays_row = out.rays.ptr<uchar>(y);
    for (int x = 0; x < reference.width; ++x) {
      if (ref_mask[x] != 0) {
        out_row[x] = ref_row[x];
        unseen_row[x] = 0;
        rays_row[x] = 1;
        continue;
      }
      const float d = disp_row[x];
      const float u = static_cast<float>(x), v = static_cast<float>(y);
      std::array<float, kChannels> sum{};
      int rays = 0;
      if (d >= 0) {
        for (size_t k = 0; k < views.size(); ++k) {
          if (static_cast<int>(k) == ref) continue;
          const ViewSource& view = views[k];
          if (!(view.warp->depthRatio(u, v, d) > 0)) continue;  // Behind view k.
          const cv::Point2f p = view.warp->apply(u, v, d);
          if (!(p.x >= 0 && p.y >= 0 && p.x <= static_cast<float>(view.width - 1) &&
                p.y <= static_cast<float>(view.height - 1)))
            continue;
          // Non-negative, so truncation is floor (the kernel does the same).
          const int mx = static_cast<int>(p.x + 0.5f), my = static_cast<int>(p.y + 0.5f);
          if (view.mask->ptr<uchar>(my)[mx] == 0) continue;
          if (view.nearest && view.nearest->ptr<float>(my)[mx] > d + margin) continue;  // occluded
          const int x0 = static_cast<int>(p.x), y0 = static_cast<int>(p.y);
          const int x1 = std::min(x0 + 1, view.width - 1), y1 = std::min(y0 + 1, view.height - 1);
          const float fx = p.x - static_cast<float>(x0), fy = p.y - static_cast<float>(y0);
          const Pixel* r0 = view.image->ptr<Pixel>(y0);
          const Pixel* r1 = view.image->ptr<Pixel>(y1);
          for (int c = 0; c < kChannels; ++c) {
            const float p00 = r0[x0][c], p10 = r0[x1][c], p01 = r1[x0][c], p11 = r1[x1][c];
            const float top = p00 + fx * (p10 - p00);
            const float bottom = p01 + fx * (p11 - p01);
            sum[static_cast<size_t>(c)] += view.gain[c] * (top + fy * (bottom - top));
          }
          ++rays;
        }
      }
      rays_row[x] = static_cast<uchar>(rays);
      unseen_row[x] = rays == 0 ? 255 : 0;
      for (int c = 0; c < kChannels; ++c) {
        const float mean =
            rays == 0 ? 0.0f : sum[static_cast<size_t>(c)] / static_cast<float>(rays);
        out_row[x][c] = static_cast<uchar>(std::min(std::floor(mean + 0.5f), 255.0f));
      }
    }
  }
}

SeeThroughImage allocateOutput(cv::Size size, int type) {
  SeeThroughImage out;
  out.image.create(size, type);
  out.unseen.create(size, CV_8UC1);
  out.rays.create(size, CV_8UC1);
  return out;
}

}  // namespace

std::vector<cv::Mat> nearestDisparities(const ArrayGeometry& geometry, const cv::Mat& disparity) {
  const int view_count = geometry.viewCount();
  const int ref = geometry.referenceView();
  if (disparity.type() != CV_32FC1 || disparity.size() != geometry.size(ref))
    throw std::invalid_argument(
        "nearestDisparities: the disparity must be CV_32FC1 of the reference's size");
  std::vector<cv::Mat> nearest(static_cast<size_t>(view_count));
  cv::parallel_for_(cv::Range(0, view_count), [&](const cv::Range& range) {
    for (int k = range.start; k < range.end; ++k) {
      if (k == ref) continue;
      cv::Mat& buffer = nearest[static_cast<size_t>(k)];
      buffer.create(geometry.size(k), CV_32FC1);
      buffer.setTo(-1.0f);
      const ViewWarp& w = geometry.warp(k, ref);
      const float w1 = static_cast<float>(buffer.cols - 1),
                  h1 = static_cast<float>(buffer.rows - 1);
      std::vector<float> xs(static_cast<size_t>(disparity.cols)),
          ys(static_cast<size_t>(disparity.cols));
      for (int y = 0; y < disparity.rows; ++y) {
        const float* d = disparity.ptr<float>(y);
        const float v = static_cast<float>(y);
        const float bx = w.A(0, 1) * v + w.A(0, 2), by = w.A(1, 1) * v + w.A(1, 2),
                    bz = w.A(2, 1) * v + w.A(2, 2);
        // Positions first (four at a time with SSE2); outside, behind or invalid: -1.
        int x = 0;
#if defined(__SSE2__)
        const __m128 a0 = _mm_set1_ps(w.A(0, 0)), a3 = _mm_set1_ps(w.A(1, 0)),
                     a6 = _mm_set1_ps(w.A(2, 0)), c0 = _mm_set1_ps(w.c[0]),
                     c1 = _mm_set1_ps(w.c[1]), c2 = _mm_set1_ps(w.c[2]), vbx = _mm_set1_ps(bx),
                     vby = _mm_set1_ps(by), vbz = _mm_set1_ps(bz), zero = _mm_setzero_ps(),
                     right = _mm_set1_ps(w1), bottom = _mm_set1_ps(h1), none = _mm_set1_ps(-1.0f),
                     four = _mm_set1_ps(4.0f);
        __m128 u = _mm_setr_ps(0, 1, 2, 3);
        for (; x + 4 <= disparity.cols; x += 4, u = _mm_add_ps(u, four)) {
          const __m128 dv = _mm_loadu_ps(d + x);
          const __m128 hz = _mm_add_ps(_mm_add_ps(_mm_mul_ps(a6, u), vbz), _mm_mul_ps(dv, c2));
          const __m128 px =
              _mm_div_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(a0, u), vbx), _mm_mul_ps(dv, c0)), hz);
          const __m128 py =
              _mm_div_ps(_mm_add_ps(_mm_add_ps(_mm_mul_ps(a3, u), vby), _mm_mul_ps(dv, c1)), hz);
          // NaN disparities fail the ordered comparisons, as in the scalar loop.
          const __m128 inside =
              _mm_and_ps(_mm_and_ps(_mm_and_ps(_mm_cmpge_ps(dv, zero), _mm_cmpgt_ps(hz, zero)),
                                    _mm_and_ps(_mm_cmpge_ps(px, zero), _mm_cmpge_ps(py, zero))),
                         _mm_and_ps(_mm_cmple_ps(px, right), _mm_cmple_ps(py, bottom)));
          _mm_storeu_ps(&xs[static_cast<size_t>(x)],
                        _mm_or_ps(_mm_and_ps(inside, px), _mm_andnot_ps(inside, none)));
          _mm_storeu_ps(&ys[static_cast<size_t>(x)], py);
        }
#endif
        for (; x < disparity.cols; ++x) {
          const float u = static_cast<float>(x);
          const float hz = w.A(2, 0) * u + bz + d[x] * w.c[2];
          const float px = (w.A(0, 0) * u + bx + d[x] * w.c[0]) / hz;
          const float py = (w.A(1, 0) * u + by + d[x] * w.c[1]) / hz;
          const bool inside = d[x] >= 0 && hz > 0 && px >= 0 && py >= 0 && px <= w1 && py <= h1;
          xs[static_cast<size_t>(x)] = inside ? px : -1.0f;
          ys[static_cast<size_t>(x)] = py;
        }
        for (x = 0; x < disparity.cols; ++x) {
          const float px = xs[static_cast<size_t>(x)];
          if (px < 0) continue;
          // The 2x2 pixels around the point: a surface that the warp stretches leaves no holes.
          const int x0 = static_cast<int>(px), y0 = static_cast<int>(ys[static_cast<size_t>(x)]);
          const int x1 = std::min(x0 + 1, buffer.cols - 1), y1 = std::min(y0 + 1, buffer.rows - 1);
          float* r0 = buffer.ptr<float>(y0);
          float* r1 = buffer.ptr<float>(y1);
          r0[x0] = std::max(r0[x0], d[x]);
          r0[x1] = std::max(r0[x1], d[x]);
          r1[x0] = std::max(r1[x0], d[x]);
          r1[x1] = std::max(r1[x1], d[x]);
        }
      }
    }
  });
  return nearest;
}

SeeThroughImage refocusSeeThroughCpu(const ArrayGeometry& geometry,
                                     const std::vector<cv::Mat>& images,
                                     const std::vector<cv::Mat>& static_masks,
                                     const cv::Mat& disparity, const SeeThroughOptions& options) {
  const int channels = validateInputs(geometry, images, static_masks, disparity);
  validateOptions(geometry, options);
  const int ref = geometry.referenceView();
  std::vector<ViewSource> views(images.size());
  for (size_t k = 0; k < images.size(); ++k) {
    views[k].warp = &geometry.warp(static_cast<int>(k), ref);
    if (images[k].empty()) continue;
    views[k].image = &images[k];
    views[k].mask = &static_masks[k];
    views[k].width = images[k].cols;
    views[k].height = images[k].rows;
    if (!options.nearest.empty() && static_cast<int>(k) != ref)
      views[k].nearest = &options.nearest[k];
    if (!options.gains.empty())
      for (int c = 0; c < 3; ++c) views[k].gain[c] = static_cast<float>(options.gains[k][c]);
  }
  const cv::Mat& reference = images[static_cast<size_t>(ref)];
  SeeThroughImage out = allocateOutput(reference.size(), reference.type());
  cv::parallel_for_(cv::Range(0, reference.rows), [&](const cv::Range& rows) {
    if (channels == 3)
      refocusRows<3>(views, ref, disparity, options.visibility_margin, rows, out);
    else
      refocusRows<1>(views, ref, disparity, options.visibility_margin, rows, out);
  });
  return out;
}

SeeThroughRefocusKernel::SeeThroughRefocusKernel(ComputeContext& context) : context_(context) {
  kernel_ = kernelFor(3);
}

cl::Kernel& SeeThroughRefocusKernel::kernelFor(int channels) {
  cl::Kernel& kernel = channels == 3 ? kernel_ : gray_kernel_;
  if (kernel() == nullptr) {
    const std::string options =
        "-cl-fp32-correctly-rounded-divide-sqrt -DCHANNELS=" + std::to_string(channels);
    const cl::Program program =
        context_.program("see_through_refocus.cl", kernels::kSeeThroughRefocusCl, options);
    kernel = context_.kernel(program, "see_through");
  }
  return kernel;
}

SeeThroughImage SeeThroughRefocusKernel::refocus(const ArrayGeometry& geometry,
                                                 const std::vector<cv::Mat>& images,
                                                 const std::vector<cv::Mat>& static_masks,
                                                 const cv::Mat& disparity,
                                                 const SeeThroughOptions& options) {
  const int channels = validateInputs(geometry, images, static_masks, disparity);
  validateOptions(geometry, options);
  cl::Kernel& kernel = kernelFor(channels);
  const int view_count = geometry.viewCount();
  const int ref = geometry.referenceView();
  const cv::Mat& reference = images[static_cast<size_t>(ref)];
  const cv::Mat& ref_mask = static_masks[static_cast<size_t>(ref)];

  // Static pixels are the reference's own; only the dynamic ones go to the device (the paper
  // does the same: the cost scales with the dynamic content), as a list with their disparities.
  SeeThroughImage out;
  out.image = reference.clone();
  out.unseen = cv::Mat::zeros(reference.size(), CV_8UC1);
  out.rays = cv::Mat(reference.size(), CV_8UC1, cv::Scalar(1));
  std::vector<cl_int> pixels;
  std::vector<float> disparities;
  pixels.reserve(reference.total() - static_cast<size_t>(cv::countNonZero(ref_mask)));
  disparities.reserve(pixels.capacity());
  for (int y = 0; y < reference.rows; ++y) {
    const uchar* m = ref_mask.ptr<uchar>(y);
    const float* d = disparity.ptr<float>(y);
    for (int x = 0; x < reference.cols; ++x) {
      if (m[x] != 0) continue;
      pixels.push_back(y * reference.cols + x);
      disparities.push_back(d[x]);
    }
  }
  if (pixels.empty()) return out;

  // Pack the other views: layout (image offset, mask offset, width, height) and the warps. The
  // reference is never sampled (its dynamic pixels are what is refocused), so it is left out.
  std::vector<cl_int4> layout(static_cast<size_t>(view_count));
  std::vector<float> warps(static_cast<size_t>(view_count) * 12);
  std::vector<float> gains(static_cast<size_t>(view_count) * 4, 1.0f);
  size_t image_bytes = 0, mask_bytes = 0;
  for (int k = 0; k < view_count; ++k) {
    const cv::Mat& image = k == ref ? cv::Mat() : images[static_cast<size_t>(k)];
    if (!options.gains.empty())
      for (int c = 0; c < 3; ++c)
        gains[static_cast<size_t>(k) * 4 + static_cast<size_t>(c)] =
            static_cast<float>(options.gains[static_cast<size_t>(k)][c]);
    layout[static_cast<size_t>(k)] = {{static_cast<cl_int>(image_bytes),
                                       static_cast<cl_int>(mask_bytes), image.cols, image.rows}};
    image_bytes += image.total() * image.elemSize();
    mask_bytes += image.total();
    if (image_bytes > static_cast<size_t>(INT32_MAX))
      throw std::invalid_argument("see-through refocus: the views exceed 2 GiB together");
    const ViewWarp& w = geometry.warp(k, ref);
    float* dst = &warps[static_cast<size_t>(k) * 12];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) dst[r * 3 + c] = w.A(r, c);
      dst[9 + r] = w.c[r];
    }
  }

  const size_t count = pixels.size();
  const cl::Buffer& image_buf = images_.reserve(context_, image_bytes);
  const cl::Buffer& mask_buf = masks_.reserve(context_, mask_bytes);
  const cl::Buffer& layout_buf = layout_.reserve(context_, layout.size() * sizeof(cl_int4));
  const cl::Buffer& warp_buf = warps_.reserve(context_, warps.size() * sizeof(float));
  const cl::Buffer& gain_buf = gains_.reserve(context_, gains.size() * sizeof(float));
  // The visibility buffers, packed like the masks (one float per mask byte); one float when unused.
  const bool visibility = !options.nearest.empty();
  const cl::Buffer& nearest_buf =
      nearest_.reserve(context_, (visibility ? mask_bytes : 1) * sizeof(float));
  const cl::Buffer& pixel_buf = pixels_.reserve(context_, count * sizeof(cl_int));
  const cl::Buffer& disp_buf = disparities_.reserve(context_, count * sizeof(float));
  const cl::Buffer& colour_buf = colours_.reserve(context_, count * static_cast<size_t>(channels));
  const cl::Buffer& rays_buf = rays_.reserve(context_, count);
  cl::CommandQueue& queue = context_.queue();
  auto check = [](cl_int err, const char* what) {
    if (err != CL_SUCCESS)
      throw ComputeError(std::string("see-through refocus: ") + what +
                         " failed: " + clErrorName(err));
  };
  // Non-blocking writes: every source outlives the blocking reads at the end.
  std::vector<cv::Mat> keep_alive;
  keep_alive.reserve(images.size() * 2);
  auto write = [&](const cl::Buffer& buffer, size_t offset, const void* data, size_t bytes) {
    if (bytes > 0)
      check(queue.enqueueWriteBuffer(buffer, CL_FALSE, offset, bytes, data),
            "clEnqueueWriteBuffer");
  };
  auto writeMat = [&](const cl::Buffer& buffer, size_t offset, const cv::Mat& mat) {
    const cv::Mat& src = mat.isContinuous() ? mat : keep_alive.emplace_back(mat.clone());
    write(buffer, offset, src.ptr(), src.total() * src.elemSize());
  };
  for (int k = 0; k < view_count; ++k) {
    const cl_int4& l = layout[static_cast<size_t>(k)];
    if (l.s[2] == 0) continue;  // the reference or a missing view
    writeMat(image_buf, static_cast<size_t>(l.s[0]), images[static_cast<size_t>(k)]);
    writeMat(mask_buf, static_cast<size_t>(l.s[1]), static_masks[static_cast<size_t>(k)]);
    if (visibility)
      writeMat(nearest_buf, static_cast<size_t>(l.s[1]) * sizeof(float),
               options.nearest[static_cast<size_t>(k)]);
  }
  write(layout_buf, 0, layout.data(), layout.size() * sizeof(cl_int4));
  write(warp_buf, 0, warps.data(), warps.size() * sizeof(float));
  write(gain_buf, 0, gains.data(), gains.size() * sizeof(float));
  write(pixel_buf, 0, pixels.data(), count * sizeof(cl_int));
  write(disp_buf, 0, disparities.data(), count * sizeof(float));

  setArgs(kernel, image_buf, mask_buf, layout_buf, warp_buf, gain_buf, nearest_buf,
          static_cast<cl_int>(visibility ? 1 : 0), options.visibility_margin,
          static_cast<cl_int>(view_count), static_cast<cl_int>(ref),
          static_cast<cl_int>(reference.cols), pixel_buf, disp_buf, static_cast<cl_int>(count),
          colour_buf, rays_buf);
  const size_t local = std::max<size_t>(
      1,
      std::min(kWorkGroup, kernel.getWorkGroupInfo<CL_KERNEL_WORK_GROUP_SIZE>(context_.device())));
  const size_t global = (count + local - 1) / local * local;
  check(queue.enqueueNDRangeKernel(kernel, cl::NullRange, cl::NDRange(global), cl::NDRange(local)),
        "clEnqueueNDRangeKernel");
  std::vector<uchar> colours(count * static_cast<size_t>(channels)), rays(count);
  check(queue.enqueueReadBuffer(colour_buf, CL_FALSE, 0, colours.size(), colours.data()),
        "clEnqueueReadBuffer");
  check(queue.enqueueReadBuffer(rays_buf, CL_TRUE, 0, rays.size(), rays.data()),
        "clEnqueueReadBuffer");  // In-order queue: the colours are read by now too.

  // Scatter the results into the full-size outputs.
  uchar* image = out.image.ptr();
  uchar* unseen = out.unseen.ptr();
  uchar* ray_count = out.rays.ptr();
  for (size_t j = 0; j < count; ++j) {
    const size_t i = static_cast<size_t>(pixels[j]);
    ray_count[i] = rays[j];
    unseen[i] = rays[j] == 0 ? 255 : 0;
    for (int c = 0; c < channels; ++c)
      image[i * static_cast<size_t>(channels) + static_cast<size_t>(c)] =
          colours[j * static_cast<size_t>(channels) + static_cast<size_t>(c)];
  }
  return out;
}

}  // namespace lfslam
