#include "pipeline/depth/descriptors.h"

#include <algorithm>

#include <opencv2/core.hpp>

#include "descriptors_cl.h"

namespace lfslam {
namespace {

// Clamped Sobel du (1) or dv (0), offset to uint8: step 1 of the definition in descriptors.h.
cv::Mat gradient(const cv::Mat& gray, bool horizontal) {
  cv::Mat out(gray.size(), CV_8UC1);
  const int w = gray.cols, h = gray.rows;
  for (int y = 0; y < h; ++y) {
    const uchar* rm = gray.ptr<uchar>(std::max(y - 1, 0));
    const uchar* r0 = gray.ptr<uchar>(y);
    const uchar* rp = gray.ptr<uchar>(std::min(y + 1, h - 1));
    uchar* o = out.ptr<uchar>(y);
    for (int x = 0; x < w; ++x) {
      const int xm = std::max(x - 1, 0), xp = std::min(x + 1, w - 1);
      const int d = horizontal ? (rm[xp] + 2 * r0[xp] + rp[xp]) - (rm[xm] + 2 * r0[xm] + rp[xm])
                               : (rp[xm] + 2 * rp[x] + rp[xp]) - (rm[xm] + 2 * rm[x] + rm[xp]);
      o[x] = static_cast<uchar>(std::clamp(d + 128, 0, 255));
    }
  }
  return out;
}

}  // namespace

DescriptorImage computeDescriptorsCpu(const cv::Mat& gray) {
  CV_Assert(gray.type() == CV_8UC1 && !gray.empty());
  // Clamped sample positions are what a 2 px replicated border of the gradients gives.
  constexpr int kPad = 2;
  cv::Mat gu, gv;
  cv::copyMakeBorder(gradient(gray, true), gu, kPad, kPad, kPad, kPad, cv::BORDER_REPLICATE);
  cv::copyMakeBorder(gradient(gray, false), gv, kPad, kPad, kPad, kPad, cv::BORDER_REPLICATE);
  DescriptorImage out(gray.size(), CV_8UC(kDescriptorBytes));
  for (int y = 0; y < gray.rows; ++y) {
    uchar* d = out.ptr<uchar>(y);
    for (int x = 0; x < gray.cols; ++x, d += kDescriptorBytes) {
      for (size_t i = 0; i < kDuPattern.size(); ++i) {
        d[i] = gu.at<uchar>(y + kPad + kDuPattern[i].dy, x + kPad + kDuPattern[i].dx);
      }
      for (size_t i = 0; i < kDvPattern.size(); ++i) {
        d[kDuPattern.size() + i] =
            gv.at<uchar>(y + kPad + kDvPattern[i].dy, x + kPad + kDvPattern[i].dx);
      }
    }
  }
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
  cl::Buffer image = context_.upload(gray);
  cl::Buffer grad_u = context_.allocate(pixels);
  cl::Buffer grad_v = context_.allocate(pixels);
  cl::Buffer descriptors = context_.allocate(pixels * kDescriptorBytes);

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
