// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/compute/compute_context.h"

#include <algorithm>
#include <cctype>
#include <sstream>
#include <vector>

namespace lfslam {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool containsNoCase(const std::string& haystack, const std::string& needle) {
  return lower(haystack).find(lower(needle)) != std::string::npos;
}

// Strings returned by OpenCL may carry their terminating NUL inside the std::string.
std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\0' || std::isspace(static_cast<unsigned char>(s.back())))) {
    s.pop_back();
  }
  return s;
}

void check(cl_int err, const std::string& what) {
  if (err != CL_SUCCESS) throw ComputeError(what + " failed: " + clErrorName(err));
}

std::vector<cl::Platform> platforms() {
  std::vector<cl::Platform> list;
  // ocl-icd answers CL_PLATFORM_NOT_FOUND_KHR (-1001) when no ICD is installed: that is "none".
  cl::Platform::get(&list);
  return list;
}

bool deviceMatches(const cl::Device& device, const std::string& selector) {
  const cl_device_type type = device.getInfo<CL_DEVICE_TYPE>();
  if (selector == "auto") return true;
  if (selector == "cpu") return (type & CL_DEVICE_TYPE_CPU) != 0;
  if (selector == "gpu") return (type & CL_DEVICE_TYPE_GPU) != 0;
  return containsNoCase(trimmed(device.getInfo<CL_DEVICE_NAME>()), selector);
}

cl::ImageFormat imageFormat(const cv::Mat& mat) {
  cl_channel_order order = 0;
  if (mat.channels() == 1) order = CL_R;
  if (mat.channels() == 4) order = CL_RGBA;
  cl_channel_type type = 0;
  if (mat.depth() == CV_8U) type = CL_UNSIGNED_INT8;
  if (mat.depth() == CV_32F) type = CL_FLOAT;
  if (order == 0 || type == 0) {
    throw ComputeError("OpenCL images hold CV_8U or CV_32F with 1 or 4 channels, not type " +
                       std::to_string(mat.type()));
  }
  return cl::ImageFormat(order, type);
}

std::array<cl::size_type, 3> region(const cv::Mat& mat) {
  return {static_cast<cl::size_type>(mat.cols), static_cast<cl::size_type>(mat.rows), 1};
}

}  // namespace

std::string clErrorName(cl_int err) {
  const char* name = "unknown OpenCL error";
  switch (err) {
#define LFSLAM_CL_ERROR(e) \
  case e:                  \
    name = #e;             \
    break;
    LFSLAM_CL_ERROR(CL_DEVICE_NOT_FOUND)
    LFSLAM_CL_ERROR(CL_DEVICE_NOT_AVAILABLE)
    LFSLAM_CL_ERROR(CL_COMPILER_NOT_AVAILABLE)
    LFSLAM_CL_ERROR(CL_MEM_OBJECT_ALLOCATION_FAILURE)
    LFSLAM_CL_ERROR(CL_OUT_OF_RESOURCES)
    LFSLAM_CL_ERROR(CL_OUT_OF_HOST_MEMORY)
    LFSLAM_CL_ERROR(CL_IMAGE_FORMAT_NOT_SUPPORTED)
    LFSLAM_CL_ERROR(CL_BUILD_PROGRAM_FAILURE)
    LFSLAM_CL_ERROR(CL_INVALID_VALUE)
    LFSLAM_CL_ERROR(CL_INVALID_DEVICE)
    LFSLAM_CL_ERROR(CL_INVALID_CONTEXT)
    LFSLAM_CL_ERROR(CL_INVALID_COMMAND_QUEUE)
    LFSLAM_CL_ERROR(CL_INVALID_MEM_OBJECT)
    LFSLAM_CL_ERROR(CL_INVALID_IMAGE_SIZE)
    LFSLAM_CL_ERROR(CL_INVALID_BINARY)
    LFSLAM_CL_ERROR(CL_INVALID_BUILD_OPTIONS)
    LFSLAM_CL_ERROR(CL_INVALID_PROGRAM)
    LFSLAM_CL_ERROR(CL_INVALID_PROGRAM_EXECUTABLE)
    LFSLAM_CL_ERROR(CL_INVALID_KERNEL_NAME)
    LFSLAM_CL_ERROR(CL_INVALID_KERNEL)
    LFSLAM_CL_ERROR(CL_INVALID_ARG_INDEX)
    LFSLAM_CL_ERROR(CL_INVALID_ARG_VALUE)
    LFSLAM_CL_ERROR(CL_INVALID_ARG_SIZE)
    LFSLAM_CL_ERROR(CL_INVALID_KERNEL_ARGS)
    LFSLAM_CL_ERROR(CL_INVALID_WORK_DIMENSION)
    LFSLAM_CL_ERROR(CL_INVALID_WORK_GROUP_SIZE)
    LFSLAM_CL_ERROR(CL_INVALID_GLOBAL_OFFSET)
    LFSLAM_CL_ERROR(CL_INVALID_BUFFER_SIZE)
    LFSLAM_CL_ERROR(CL_INVALID_GLOBAL_WORK_SIZE)
#undef LFSLAM_CL_ERROR
    case -1001:  // CL_PLATFORM_NOT_FOUND_KHR, from the ICD loader.
      name = "CL_PLATFORM_NOT_FOUND_KHR";
      break;
    default:
      break;
  }
  return std::string(name) + " (" + std::to_string(err) + ")";
}

bool hasOpenClPlatform() { return !platforms().empty(); }

std::unique_ptr<ComputeContext> ComputeContext::create(const ComputeOptions& options) {
  const std::vector<cl::Platform> all = platforms();
  if (all.empty()) throw ComputeError("no OpenCL platform (install pocl-opencl-icd)");

  std::string seen;  // Every platform and device, for the error message.
  bool any_platform = false;
  // "auto" prefers a GPU: look for one first, then take whatever device comes first.
  const std::vector<std::string> passes = options.device == "auto"
                                              ? std::vector<std::string>{"gpu", "auto"}
                                              : std::vector<std::string>{options.device};
  for (const std::string& selector : passes) {
    for (const cl::Platform& platform : all) {
      const std::string platform_name = trimmed(platform.getInfo<CL_PLATFORM_NAME>());
      if (!options.platform.empty() && !containsNoCase(platform_name, options.platform)) continue;
      any_platform = true;
      std::vector<cl::Device> devices;
      platform.getDevices(CL_DEVICE_TYPE_ALL, &devices);  // CL_DEVICE_NOT_FOUND leaves it empty.
      for (const cl::Device& device : devices) {
        const std::string device_name = trimmed(device.getInfo<CL_DEVICE_NAME>());
        if (selector == passes.back()) seen += (seen.empty() ? "" : ", ") + device_name;
        if (!deviceMatches(device, selector)) continue;
        cl_int err = CL_SUCCESS;
        cl::Context context(device, nullptr, nullptr, nullptr, &err);
        check(err, "clCreateContext on " + device_name);
        cl::CommandQueue queue(context, device, 0, &err);
        check(err, "clCreateCommandQueue on " + device_name);
        return std::unique_ptr<ComputeContext>(
            new ComputeContext(std::move(context), device, std::move(queue),
                               device_name + " (" + platform_name + ")"));
      }
    }
  }
  if (!any_platform) {
    std::string names;
    for (const cl::Platform& p : all) {
      names += (names.empty() ? "" : ", ") + trimmed(p.getInfo<CL_PLATFORM_NAME>());
    }
    throw ComputeError("no OpenCL platform matching '" + options.platform + "' (have: " + names +
                       ")");
  }
  throw ComputeError("no device matching '" + options.device +
                     "' (have: " + (seen.empty() ? "none" : seen) + ")");
}

ComputeContext::ComputeContext(cl::Context context, cl::Device device, cl::CommandQueue queue,
                               std::string device_name)
    : context_(std::move(context)),
      device_(std::move(device)),
      queue_(std::move(queue)),
      device_name_(std::move(device_name)) {}

cl::Program ComputeContext::program(const std::string& name, const std::string& source,
                                    const std::string& build_options) {
  std::lock_guard lock(cache_mutex_);
  const auto key = std::make_pair(source, build_options);
  if (auto it = programs_.find(key); it != programs_.end()) return it->second;

  cl_int err = CL_SUCCESS;
  cl::Program program(context_, source, false, &err);
  check(err, "clCreateProgramWithSource for '" + name + "'");
  err = program.build(std::vector<cl::Device>{device_}, build_options.c_str());
  if (err != CL_SUCCESS) {
    std::string log = trimmed(program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device_));
    if (log.empty() && err == CL_BUILD_PROGRAM_FAILURE) {
      // PoCL fails this way, without a log, when its kernel cache cannot be written.
      log = "(empty log; with PoCL check that POCL_CACHE_DIR or ~/.cache/pocl is writable)";
    }
    throw ComputeError("OpenCL program '" + name + "' failed to build on " + device_name_ + ": " +
                       clErrorName(err) + "\n" + log);
  }
  programs_.emplace(key, program);
  return program;
}

cl::Kernel ComputeContext::kernel(const cl::Program& program, const std::string& kernel_name) {
  cl_int err = CL_SUCCESS;
  cl::Kernel kernel(program, kernel_name.c_str(), &err);
  check(err, "clCreateKernel '" + kernel_name + "'");
  return kernel;
}

cl::Buffer ComputeContext::upload(const cv::Mat& mat) {
  const cv::Mat continuous = mat.isContinuous() ? mat : mat.clone();
  const size_t bytes = continuous.total() * continuous.elemSize();
  cl_int err = CL_SUCCESS;
  // COPY_HOST_PTR copies now, so the Mat may go away right after.
  cl::Buffer buffer(context_, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, std::max<size_t>(bytes, 1),
                    const_cast<uchar*>(continuous.ptr()), &err);
  check(err, "clCreateBuffer of " + std::to_string(bytes) + " bytes");
  return buffer;
}

cl::Buffer ComputeContext::allocate(size_t bytes) {
  cl_int err = CL_SUCCESS;
  cl::Buffer buffer(context_, CL_MEM_READ_WRITE, std::max<size_t>(bytes, 1), nullptr, &err);
  check(err, "clCreateBuffer of " + std::to_string(bytes) + " bytes");
  return buffer;
}

void ComputeContext::download(const cl::Buffer& buffer, cv::Mat& mat) {
  if (!mat.isContinuous()) throw ComputeError("download needs a continuous cv::Mat");
  const size_t bytes = mat.total() * mat.elemSize();
  if (bytes == 0) return;
  check(queue_.enqueueReadBuffer(buffer, CL_TRUE, 0, bytes, mat.ptr()), "clEnqueueReadBuffer");
}

cl::Image2D ComputeContext::uploadImage(const cv::Mat& mat) {
  const cv::Mat continuous = mat.isContinuous() ? mat : mat.clone();
  cl_int err = CL_SUCCESS;
  cl::Image2D image(context_, CL_MEM_READ_WRITE | CL_MEM_COPY_HOST_PTR, imageFormat(continuous),
                    continuous.cols, continuous.rows, continuous.step[0],
                    const_cast<uchar*>(continuous.ptr()), &err);
  check(err, "clCreateImage2D " + std::to_string(mat.cols) + "x" + std::to_string(mat.rows));
  return image;
}

void ComputeContext::downloadImage(const cl::Image2D& image, cv::Mat& mat) {
  if (!mat.isContinuous()) throw ComputeError("downloadImage needs a continuous cv::Mat");
  imageFormat(mat);  // Rejects types no image can hold.
  check(queue_.enqueueReadImage(image, CL_TRUE, {0, 0, 0}, region(mat), mat.step[0], 0, mat.ptr()),
        "clEnqueueReadImage");
}

cl::Buffer& DeviceBuffer::reserve(ComputeContext& context, size_t bytes) {
  bytes = std::max<size_t>(bytes, 1);
  if (bytes_ < bytes) {
    buffer_ = context.allocate(bytes);
    bytes_ = bytes;
  }
  return buffer_;
}

void ComputeContext::enqueue(const cl::Kernel& kernel, const cl::NDRange& global) {
  check(queue_.enqueueNDRangeKernel(kernel, cl::NullRange, global, cl::NullRange),
        "clEnqueueNDRangeKernel '" + trimmed(kernel.getInfo<CL_KERNEL_FUNCTION_NAME>()) + "'");
}

void ComputeContext::finish() { check(queue_.finish(), "clFinish"); }

}  // namespace lfslam
