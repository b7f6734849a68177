// SPDX-License-Identifier: GPL-3.0-or-later
// A small, typed OpenCL layer: device choice, program building and caching, cv::Mat transfers.
#pragma once

#include <array>
#include <map>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <utility>

#include <CL/opencl.hpp>
#include <opencv2/core.hpp>

namespace lfslam {

/// Anything OpenCL could not do; what() says what is missing or failed (and the build log).
class ComputeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Which OpenCL device to run on.
struct ComputeOptions {
  std::string device = "auto";  ///< "auto" (a GPU if any, else any device), "cpu", "gpu", or a
                                ///< case-insensitive substring of the device name.
  std::string platform;         ///< Case-insensitive substring of the platform name; empty: any.
};

/// True when the OpenCL loader finds at least one platform (tests skip when it does not).
bool hasOpenClPlatform();

/// One device with its context and an in-order queue, plus the programs built for it.
/// Not copyable (it owns the program cache); share it by reference.
class ComputeContext {
 public:
  /// Picks a platform and device by `options`; throws ComputeError naming what is missing.
  static std::unique_ptr<ComputeContext> create(const ComputeOptions& options = {});

  ComputeContext(const ComputeContext&) = delete;
  ComputeContext& operator=(const ComputeContext&) = delete;

  /// The program built from `source` with `build_options`, built once per process and cached.
  /// `name` labels it in errors; a failed build throws ComputeError with the compiler's log.
  cl::Program program(const std::string& name, const std::string& source,
                      const std::string& build_options = "");
  /// Kernel `kernel_name` of `program`; throws ComputeError when the program has no such kernel.
  cl::Kernel kernel(const cl::Program& program, const std::string& kernel_name);

  /// A device buffer holding a copy of `mat` (any type; made continuous first).
  cl::Buffer upload(const cv::Mat& mat);
  /// A device buffer of `bytes` bytes, uninitialised.
  cl::Buffer allocate(size_t bytes);
  /// Reads `buffer` into `mat`, which must already have its size and type (blocking).
  void download(const cl::Buffer& buffer, cv::Mat& mat);
  /// A 2D image holding `mat`: CV_8U or CV_32F with 1 or 4 channels (CL_R / CL_RGBA).
  cl::Image2D uploadImage(const cv::Mat& mat);
  /// Reads `image` into `mat`, which must already have its size and type (blocking).
  void downloadImage(const cl::Image2D& image, cv::Mat& mat);

  /// Queues `kernel` over `global` work items (local size left to the driver). The queue is
  /// in order, so a later download() waits for it; finish() waits explicitly.
  void enqueue(const cl::Kernel& kernel, const cl::NDRange& global);
  /// Waits for everything queued.
  void finish();

  const cl::Context& context() const { return context_; }
  const cl::Device& device() const { return device_; }
  cl::CommandQueue& queue() { return queue_; }
  /// "DEVICE (PLATFORM)", for logs and benchmark reports.
  const std::string& deviceName() const { return device_name_; }

 private:
  ComputeContext(cl::Context context, cl::Device device, cl::CommandQueue queue,
                 std::string device_name);

  cl::Context context_;
  cl::Device device_;
  cl::CommandQueue queue_;
  std::string device_name_;
  std::mutex cache_mutex_;
  std::map<std::pair<std::string, std::string>, cl::Program> programs_;  ///< (source, options).
};

/// A device buffer kept between a kernel's calls: reallocated only when a call needs more bytes
/// than it holds (allocation and first touch cost milliseconds per call on PoCL).
class DeviceBuffer {
 public:
  /// The buffer, at least `bytes` (>= 1) large; its contents are undefined after a regrowth.
  cl::Buffer& reserve(ComputeContext& context, size_t bytes);

 private:
  cl::Buffer buffer_;
  size_t bytes_ = 0;
};

/// "CL_OUT_OF_RESOURCES (-5)" and so on, for messages.
std::string clErrorName(cl_int err);

/// Sets `kernel`'s arguments 0, 1, ... to `args`; throws ComputeError naming a rejected one.
template <typename... Args>
void setArgs(cl::Kernel& kernel, const Args&... args) {
  cl_uint index = 0;
  auto set = [&](const auto& arg) {
    if (const cl_int err = kernel.setArg(index, arg); err != CL_SUCCESS) {
      throw ComputeError("clSetKernelArg " + std::to_string(index) +
                         " failed: " + clErrorName(err));
    }
    ++index;
  };
  (set(args), ...);
}

}  // namespace lfslam
