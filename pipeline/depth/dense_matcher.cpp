#include "pipeline/depth/dense_matcher.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <opencv2/core/utility.hpp>

#include "dense_matcher_cl.h"

// The float expressions below are repeated operation for operation by dense_matcher.cl; this
// file is built with -ffp-contract=off (pipeline/depth/CMakeLists.txt) so that no multiply-add
// is fused here either.

namespace lfslam {
namespace {

constexpr int kBytes = kDescriptorBytes;
constexpr uchar kStatic = 255;

std::string viewName(int k) { return "view " + std::to_string(k); }

// Throws std::invalid_argument for inputs that do not fit the geometry or the options.
void checkInputs(const ArrayGeometry& geometry, const std::vector<DescriptorImage>& descriptors,
                 const std::vector<cv::Mat>& static_masks, const DisparityPrior& prior,
                 const DepthOptions& options) {
  options.validate();
  const int K = geometry.viewCount();
  auto fail = [](const std::string& what) {
    throw std::invalid_argument("dense matching: " + what);
  };
  if (K > kMaxDenseViews) {
    fail(std::to_string(K) + " views, at most " + std::to_string(kMaxDenseViews) + " supported");
  }
  if (static_cast<int>(descriptors.size()) != K || static_cast<int>(static_masks.size()) != K) {
    fail(std::to_string(descriptors.size()) + " descriptor images and " +
         std::to_string(static_masks.size()) + " static masks for " + std::to_string(K) + " views");
  }
  for (int k = 0; k < K; ++k) {
    const cv::Size size = geometry.size(k);
    const cv::Mat& mask = static_masks[static_cast<size_t>(k)];
    const cv::Mat& desc = descriptors[static_cast<size_t>(k)];
    if (mask.type() != CV_8UC1 || mask.size() != size) {
      fail("the static mask of " + viewName(k) + " must be CV_8UC1 " + std::to_string(size.width) +
           "x" + std::to_string(size.height));
    }
    if (desc.empty()) {
      if (cv::countNonZero(mask) != 0) {
        fail("the descriptors of " + viewName(k) + " are empty but its mask has static pixels");
      }
    } else if (desc.type() != CV_8UC(kBytes) || desc.size() != size) {
      fail("the descriptors of " + viewName(k) + " must be CV_8UC(16) " +
           std::to_string(size.width) + "x" + std::to_string(size.height));
    }
  }
  const cv::Size ref_size = geometry.size(geometry.referenceView());
  if (prior.mean.type() != CV_32FC1 || prior.mean.size() != ref_size) {
    fail("the prior's mean must be CV_32FC1 of the reference size");
  }
  if (prior.grid_cols < 0 || prior.grid_rows < 0) fail("negative prior grid size");
  const int cells = prior.grid_cols * prior.grid_rows;
  if (cells > 0 ? prior.grid.type() != CV_16SC1 || prior.grid.rows != cells ||
                      prior.grid.cols != 1 + kMaxGridCandidates
                : !prior.grid.empty()) {
    fail("the prior's grid must be CV_16SC1 with grid_rows * grid_cols rows and " +
         std::to_string(1 + kMaxGridCandidates) + " columns");
  }
}

// max(ceil(sigma * sradius), 2) px, as a float for both matchers.
float candidateRadius(const DepthOptions& o) {
  return static_cast<float>(std::max(static_cast<int>(std::ceil(o.sigma * o.sradius)), 2));
}

// The window of labels within `radius` of mu, clipped to [0, labels); empty: lo > hi.
void windowLabels(float mu, float radius, const DepthOptions& o, int labels, int& lo, int& hi) {
  lo = 0;
  hi = -1;
  if (!std::isfinite(mu)) return;
  const float lo_f = std::max(std::ceil((mu - radius - o.disp_min) / o.disp_step), 0.0f);
  const float hi_f = std::min(std::floor((mu + radius - o.disp_min) / o.disp_step),
                              static_cast<float>(labels - 1));
  if (lo_f <= hi_f) {
    lo = static_cast<int>(lo_f);
    hi = static_cast<int>(hi_f);
  }
}

// Index into the prior table of a disparity delta px from the plane.
int priorIndex(float delta, int table_size) {
  const float q = std::round(std::fabs(delta) * static_cast<float>(kPriorTableStepsPerPx));
  return q < static_cast<float>(table_size - 1) ? static_cast<int>(q) : table_size - 1;
}

// One view as the CPU matcher reads it.
struct View {
  const uchar* desc = nullptr;
  size_t desc_step = 0;
  const uchar* mask = nullptr;
  size_t mask_step = 0;
  int width = 0, height = 0;
  float max_x = 0, max_y = 0;  // (float)(width - 1), (float)(height - 1)
  cv::Vec3f c;                 // the warp's d-term from the reference
};

// A static ray of a view at disparity d: its position and nearest pixel.
struct Ray {
  float x, y;
  int nx, ny;
};

// Whether view `w`'s ray counts at disparity d. `base` is A p of the warp from the reference
// ((A00 u + A01 v) + A02 and so on), so x, y are exactly ViewWarp::apply(u, v, d).
inline bool staticRay(const View& w, const float* base, float d, Ray& r) {
  const float hx = base[0] + d * w.c[0];
  const float hy = base[1] + d * w.c[1];
  const float hz = base[2] + d * w.c[2];
  if (!(hz > 0.0f)) return false;  // behind view k
  r.x = hx / hz;
  r.y = hy / hz;
  const float rx = std::floor(r.x + 0.5f), ry = std::floor(r.y + 0.5f);
  if (!(rx >= 0.0f && rx <= w.max_x && ry >= 0.0f && ry <= w.max_y)) return false;
  r.nx = static_cast<int>(rx);
  r.ny = static_cast<int>(ry);
  return w.mask[static_cast<size_t>(r.ny) * w.mask_step + static_cast<size_t>(r.nx)] == kStatic;
}

inline const uchar* descriptorAt(const View& w, int x, int y) {
  return w.desc + static_cast<size_t>(y) * w.desc_step + static_cast<size_t>(x) * kBytes;
}

// The 16 bytes interpolated bilinearly at (x, y), reads clamped to the image.
inline void bilinear(const View& w, float x, float y, float (&out)[kBytes]) {
  const float x0 = std::floor(x), y0 = std::floor(y);
  const float ax = x - x0, ay = y - y0;
  const int ix = static_cast<int>(x0), iy = static_cast<int>(y0);
  const int xa = std::clamp(ix, 0, w.width - 1), xb = std::clamp(ix + 1, 0, w.width - 1);
  const int ya = std::clamp(iy, 0, w.height - 1), yb = std::clamp(iy + 1, 0, w.height - 1);
  const uchar* p00 = descriptorAt(w, xa, ya);
  const uchar* p01 = descriptorAt(w, xb, ya);
  const uchar* p10 = descriptorAt(w, xa, yb);
  const uchar* p11 = descriptorAt(w, xb, yb);
  float f[kBytes];  // local, so that the byte loop vectorizes (uchar reads may alias `out`)
  for (int b = 0; b < kBytes; ++b) {
    const float a = p00[b], bb = p01[b], c = p10[b], e = p11[b];
    const float top = a + ax * (bb - a);
    const float bottom = c + ax * (e - c);
    f[b] = top + ay * (bottom - top);
  }
  std::copy(f, f + kBytes, out);
}

// Sorts the rows v[0..n) byte by byte (lane-wise) with the compare-exchange insertion network
// of the kernel: afterwards v[i][b] is the i-th smallest of byte b.
template <typename T>
inline void sortLanes(T (*v)[kBytes], int n) {
  for (int i = 1; i < n; ++i) {
    for (int j = i; j > 0; --j) {
      for (int b = 0; b < kBytes; ++b) {
        const T lo = std::min(v[j - 1][b], v[j][b]), hi = std::max(v[j - 1][b], v[j][b]);
        v[j - 1][b] = lo;
        v[j][b] = hi;
      }
    }
  }
}

// The data term at disparity d and the number n of static rays; meaningless when n < 2.
// Byte loops run over the 16 lanes so that they vectorize as the kernel's uchar16 / float16.
template <MatchCost kCost, Sampling kSampling>
float dataTerm(const View* views, int K, const float* base, float d, int& n) {
  n = 0;
  Ray r;
  if constexpr (kSampling == Sampling::kNearest) {
    if constexpr (kCost == MatchCost::kVariance) {
      int s1[kBytes] = {}, s2[kBytes] = {};
      for (int k = 0; k < K; ++k) {
        if (!staticRay(views[k], base + 3 * k, d, r)) continue;
        const uchar* f = descriptorAt(views[k], r.nx, r.ny);
        for (int b = 0; b < kBytes; ++b) {
          s1[b] += f[b];
          s2[b] += f[b] * f[b];
        }
        ++n;
      }
      if (n < 2) return 0;
      int total = 0;  // n^2 times the summed variances: exact in int up to 32 views
      for (int b = 0; b < kBytes; ++b) total += n * s2[b] - s1[b] * s1[b];
      return static_cast<float>(total) / static_cast<float>(n * n);
    } else {
      uchar f[kMaxDenseViews][kBytes], sorted[kMaxDenseViews][kBytes];
      for (int k = 0; k < K; ++k) {
        if (!staticRay(views[k], base + 3 * k, d, r)) continue;
        std::copy_n(descriptorAt(views[k], r.nx, r.ny), kBytes, f[n]);
        std::copy_n(f[n], kBytes, sorted[n]);
        ++n;
      }
      if (n < 2) return 0;
      sortLanes(sorted, n);
      const uchar* median = sorted[(n - 1) / 2];
      int total = 0;  // n times the summed mean absolute deviations
      for (int i = 0; i < n; ++i) {
        for (int b = 0; b < kBytes; ++b) total += std::abs(f[i][b] - median[b]);
      }
      return static_cast<float>(total) / static_cast<float>(n);
    }
  } else {
    float f[kMaxDenseViews][kBytes];
    for (int k = 0; k < K; ++k) {
      if (staticRay(views[k], base + 3 * k, d, r)) bilinear(views[k], r.x, r.y, f[n++]);
    }
    if (n < 2) return 0;
    const float fn = static_cast<float>(n);
    // Per byte, the rays in view order; then the bytes summed in order 0..15, as the kernel.
    float acc[kBytes] = {};
    if constexpr (kCost == MatchCost::kVariance) {
      float mean[kBytes] = {};
      for (int i = 0; i < n; ++i) {
        for (int b = 0; b < kBytes; ++b) mean[b] += f[i][b];
      }
      for (int b = 0; b < kBytes; ++b) mean[b] /= fn;
      for (int i = 0; i < n; ++i) {
        for (int b = 0; b < kBytes; ++b) {
          const float t = f[i][b] - mean[b];
          acc[b] += t * t;
        }
      }
    } else {
      float sorted[kMaxDenseViews][kBytes];
      std::copy_n(&f[0][0], n * kBytes, &sorted[0][0]);
      sortLanes(sorted, n);
      const float* median = sorted[(n - 1) / 2];
      for (int i = 0; i < n; ++i) {
        for (int b = 0; b < kBytes; ++b) acc[b] += std::fabs(f[i][b] - median[b]);
      }
    }
    float total = 0;
    for (int b = 0; b < kBytes; ++b) total += acc[b];
    return total / fn;
  }
}

// Static rays at disparity d (for the prior-only pixels).
int countRays(const View* views, int K, const float* base, float d) {
  int n = 0;
  Ray r;
  for (int k = 0; k < K; ++k) n += staticRay(views[k], base + 3 * k, d, r) ? 1 : 0;
  return n;
}

class CpuMatcher {
 public:
  CpuMatcher(const ArrayGeometry& geometry, const std::vector<DescriptorImage>& descriptors,
             const std::vector<cv::Mat>& static_masks, const DisparityPrior& prior,
             const DepthOptions& options)
      : prior_(prior),
        o_(options),
        K_(geometry.viewCount()),
        ref_(geometry.referenceView()),
        labels_(options.labelCount()),
        radius_(candidateRadius(options)),
        table_(priorEnergyTable(options)) {
    for (int k = 0; k < K_; ++k) {
      View& w = views_[k];
      const cv::Mat& desc = descriptors[static_cast<size_t>(k)];
      const cv::Mat& mask = static_masks[static_cast<size_t>(k)];
      w.desc = desc.empty() ? nullptr : desc.ptr();
      w.desc_step = desc.empty() ? 0 : desc.step[0];
      w.mask = mask.ptr();
      w.mask_step = mask.step[0];
      w.width = mask.cols;
      w.height = mask.rows;
      w.max_x = static_cast<float>(w.width - 1);
      w.max_y = static_cast<float>(w.height - 1);
      warps_[k] = geometry.warp(k, ref_);
      w.c = warps_[k].c;
    }
  }

  void run(DenseDisparity& out) const {
    const View& ref = views_[ref_];
    out.disparity.create(ref.height, ref.width, CV_32FC1);
    out.rays.create(ref.height, ref.width, CV_8UC1);
    switch (o_.cost) {
      case MatchCost::kVariance:
        o_.sampling == Sampling::kNearest ? rows<MatchCost::kVariance, Sampling::kNearest>(out)
                                          : rows<MatchCost::kVariance, Sampling::kBilinear>(out);
        break;
      case MatchCost::kMedian:
        o_.sampling == Sampling::kNearest ? rows<MatchCost::kMedian, Sampling::kNearest>(out)
                                          : rows<MatchCost::kMedian, Sampling::kBilinear>(out);
        break;
    }
  }

 private:
  // The energies evaluated at the current pixel, by label (stamp = pixel id), so that the
  // sub-pixel step reuses a neighbour's when it was a candidate.
  struct Scratch {
    std::vector<float> energy;
    std::vector<int> rays;
    std::vector<int> stamp;
    explicit Scratch(int labels)
        : energy(static_cast<size_t>(labels)),
          rays(static_cast<size_t>(labels)),
          stamp(static_cast<size_t>(labels), -1) {}
  };

  template <MatchCost kCost, Sampling kSampling>
  void rows(DenseDisparity& out) const {
    cv::parallel_for_(cv::Range(0, views_[ref_].height), [&](const cv::Range& range) {
      Scratch scratch(labels_);
      for (int v = range.start; v < range.end; ++v) row<kCost, kSampling>(v, scratch, out);
    });
  }

  template <MatchCost kCost, Sampling kSampling>
  void row(int v, Scratch& s, DenseDisparity& out) const {
    const View& ref = views_[ref_];
    const int width = ref.width;
    const float* mean = prior_.mean.ptr<float>(v);
    const uchar* ref_mask = ref.mask + static_cast<size_t>(v) * ref.mask_step;
    float* disparity = out.disparity.ptr<float>(v);
    uchar* rays = out.rays.ptr<uchar>(v);
    const int grid_cols = prior_.grid_cols;
    const int cell_row =
        prior_.grid_rows > 0 ? std::min(v / o_.grid_size, prior_.grid_rows - 1) : 0;
    const float fv = static_cast<float>(v);
    float base[3 * kMaxDenseViews];

    for (int u = 0; u < width; ++u) {
      const int id = v * width + u;
      if (ref_mask[u] == kStatic) {
        const uchar* f = descriptorAt(ref, u, v);
        int texture = 0;
        for (int b = 0; b < kBytes; ++b) texture += std::abs(f[b] - 128);
        if (texture < o_.match_texture) {
          disparity[u] = kInvalidDisparity;
          rays[u] = 0;
          continue;
        }
      }
      const float fu = static_cast<float>(u);
      for (int k = 0; k < K_; ++k) {
        const cv::Matx33f& A = warps_[k].A;
        base[3 * k + 0] = A(0, 0) * fu + A(0, 1) * fv + A(0, 2);
        base[3 * k + 1] = A(1, 0) * fu + A(1, 1) * fv + A(1, 2);
        base[3 * k + 2] = A(2, 0) * fu + A(2, 1) * fv + A(2, 2);
      }
      const float mu = mean[u];
      const bool has_mu = std::isfinite(mu);

      // Energy of label l (cached for this pixel); false when it has no data term.
      auto energy = [&](int l, float& e, int& n) {
        const size_t i = static_cast<size_t>(l);
        if (s.stamp[i] != id) {
          const float d = o_.disp_min + static_cast<float>(l) * o_.disp_step;
          int count = 0;
          float value = dataTerm<kCost, kSampling>(views_, K_, base, d, count);
          if (count >= 2 && has_mu)
            value += table_[static_cast<size_t>(priorIndex(d - mu, tableSize()))];
          s.stamp[i] = id;
          s.energy[i] = value;
          s.rays[i] = count;
        }
        e = s.energy[i];
        n = s.rays[i];
        return n >= 2;
      };
      int best = -1, best_rays = 0;
      float best_e = std::numeric_limits<float>::infinity();
      auto consider = [&](int l) {
        float e;
        int n;
        if (energy(l, e, n) && (e < best_e || (e == best_e && l < best))) {
          best = l;
          best_e = e;
          best_rays = n;
        }
      };
      int lo, hi;
      windowLabels(mu, radius_, o_, labels_, lo, hi);
      for (int l = lo; l <= hi; ++l) consider(l);
      if (grid_cols > 0) {
        const int cell = cell_row * grid_cols + std::min(u / o_.grid_size, grid_cols - 1);
        const short* g = prior_.grid.ptr<short>(cell);
        const int count = std::clamp<int>(g[0], 0, kMaxGridCandidates);
        for (int i = 1; i <= count; ++i) {
          const int l = g[i];
          if (l >= 0 && l < labels_ && (l < lo || l > hi)) consider(l);
        }
      }

      if (best < 0) {  // no data term anywhere: the prior alone
        disparity[u] = has_mu ? mu : kInvalidDisparity;
        rays[u] = static_cast<uchar>(has_mu ? countRays(views_, K_, base, mu) : 0);
        continue;
      }
      float offset = 0;
      if (o_.subpixel && best > 0 && best + 1 < labels_) {
        float em, ep;
        int nm, np;
        if (energy(best - 1, em, nm) && energy(best + 1, ep, np)) {
          const float curvature = em - 2.0f * best_e + ep;
          if (curvature > 0.0f) offset = std::clamp((em - ep) / (2.0f * curvature), -0.5f, 0.5f);
        }
      }
      disparity[u] = o_.disp_min + (static_cast<float>(best) + offset) * o_.disp_step;
      rays[u] = static_cast<uchar>(best_rays);
    }
  }

  int tableSize() const { return static_cast<int>(table_.size()); }

  const DisparityPrior& prior_;
  const DepthOptions& o_;
  int K_, ref_, labels_;
  float radius_;
  std::vector<float> table_;
  View views_[kMaxDenseViews];
  ViewWarp warps_[kMaxDenseViews];
};

void checkCl(cl_int err) {
  if (err != CL_SUCCESS) throw ComputeError("clEnqueueWriteBuffer failed: " + clErrorName(err));
}

// Calls queue.finish() when leaving scope, so that no non-blocking write outlives its host data.
struct FinishOnExit {
  cl::CommandQueue& queue;
  ~FinishOnExit() { queue.finish(); }
};

}  // namespace

std::vector<float> priorEnergyTable(const DepthOptions& options) {
  constexpr double kMaxEntries = 1 << 20;
  const double entries =
      std::min(std::ceil(8.0 * options.sigma * kPriorTableStepsPerPx) + 1.0, kMaxEntries);
  std::vector<float> table(static_cast<size_t>(std::max(entries, 2.0)));
  const double gamma = options.gamma, beta = options.beta;
  const double two_sigma2 = 2.0 * double(options.sigma) * double(options.sigma);
  for (size_t i = 0; i < table.size(); ++i) {
    const double delta = static_cast<double>(i) / kPriorTableStepsPerPx;
    table[i] = static_cast<float>(
        (std::log(gamma) - std::log(gamma + std::exp(-delta * delta / two_sigma2))) / beta);
  }
  return table;
}

DenseDisparity matchDenseCpu(const ArrayGeometry& geometry,
                             const std::vector<DescriptorImage>& descriptors,
                             const std::vector<cv::Mat>& static_masks, const DisparityPrior& prior,
                             const DepthOptions& options) {
  checkInputs(geometry, descriptors, static_masks, prior, options);
  DenseDisparity out;
  CpuMatcher(geometry, descriptors, static_masks, prior, options).run(out);
  return out;
}

DenseMatchKernel::DenseMatchKernel(ComputeContext& context) : context_(context) {}

cl::Buffer& DenseMatchKernel::reserve(DeviceBuffer& b, size_t bytes) {
  bytes = std::max<size_t>(bytes, 1);
  if (b.bytes < bytes) {
    b.buffer = context_.allocate(bytes);
    b.bytes = bytes;
  }
  return b.buffer;
}

cl::Kernel& DenseMatchKernel::kernelFor(int views, MatchCost cost, Sampling sampling) {
  const auto key = std::make_tuple(views, static_cast<int>(cost), static_cast<int>(sampling));
  if (auto it = kernels_.find(key); it != kernels_.end()) return it->second;
  std::string build = "-DVIEWS=" + std::to_string(views) +
                      " -DCOST_MEDIAN=" + std::to_string(cost == MatchCost::kMedian ? 1 : 0) +
                      " -DBILINEAR=" + std::to_string(sampling == Sampling::kBilinear ? 1 : 0);
  // Division as on the CPU (without it OpenCL allows 2.5 ulp); devices lacking it still work,
  // only not bit for bit.
  const cl_device_fp_config fp = context_.device().getInfo<CL_DEVICE_SINGLE_FP_CONFIG>();
  if (fp & CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT) build += " -cl-fp32-correctly-rounded-divide-sqrt";
  const cl::Program program = context_.program("dense_matcher.cl", kernels::kDenseMatcherCl, build);
  return kernels_.emplace(key, context_.kernel(program, "match_dense")).first->second;
}

DenseDisparity DenseMatchKernel::match(const ArrayGeometry& geometry,
                                       const std::vector<DescriptorImage>& descriptors,
                                       const std::vector<cv::Mat>& static_masks,
                                       const DisparityPrior& prior, const DepthOptions& options) {
  checkInputs(geometry, descriptors, static_masks, prior, options);
  const int K = geometry.viewCount(), ref = geometry.referenceView();
  cl::Kernel& kernel = kernelFor(K, options.cost, options.sampling);
  cl::CommandQueue& queue = context_.queue();
  const FinishOnExit finish{queue};

  // Pack the views: pixel offsets, sizes; descriptors and masks into one buffer each.
  std::vector<cl_int4> info(static_cast<size_t>(K));
  size_t pixels = 0;
  for (int k = 0; k < K; ++k) {
    const cv::Size size = geometry.size(k);
    info[static_cast<size_t>(k)] = {{static_cast<cl_int>(pixels), size.width, size.height, 0}};
    pixels += static_cast<size_t>(size.area());
  }
  if (pixels > static_cast<size_t>(std::numeric_limits<cl_int>::max()) / kBytes) {
    throw std::invalid_argument("dense matching: the views hold too many pixels for the kernel");
  }
  cl::Buffer& desc_buf = reserve(descriptors_, pixels * kBytes);
  cl::Buffer& mask_buf = reserve(masks_, pixels);
  std::vector<cv::Mat> keep;  // continuous copies, alive until the queue has read them
  auto write = [&](cl::Buffer& buffer, size_t offset, const cv::Mat& mat) {
    const cv::Mat& m = mat.isContinuous() ? mat : keep.emplace_back(mat.clone());
    if (m.empty()) return;
    checkCl(queue.enqueueWriteBuffer(buffer, CL_FALSE, offset, m.total() * m.elemSize(), m.ptr()));
  };
  for (int k = 0; k < K; ++k) {
    const size_t offset = static_cast<size_t>(info[static_cast<size_t>(k)].s[0]);
    write(desc_buf, offset * kBytes, descriptors[static_cast<size_t>(k)]);
    write(mask_buf, offset, static_masks[static_cast<size_t>(k)]);
  }
  std::vector<float> warps(static_cast<size_t>(K) * 12);
  for (int k = 0; k < K; ++k) {
    const ViewWarp& w = geometry.warp(k, ref);
    float* dst = warps.data() + 12 * k;
    for (int i = 0; i < 9; ++i) dst[i] = w.A.val[i];
    for (int i = 0; i < 3; ++i) dst[9 + i] = w.c[i];
  }
  cl::Buffer& info_buf = reserve(views_, info.size() * sizeof(cl_int4));
  checkCl(
      queue.enqueueWriteBuffer(info_buf, CL_FALSE, 0, info.size() * sizeof(cl_int4), info.data()));
  cl::Buffer& warp_buf = reserve(warps_, warps.size() * sizeof(float));
  checkCl(
      queue.enqueueWriteBuffer(warp_buf, CL_FALSE, 0, warps.size() * sizeof(float), warps.data()));

  const cv::Size size = geometry.size(ref);
  const size_t ref_pixels = static_cast<size_t>(size.area());
  cl::Buffer& mean_buf = reserve(mean_, ref_pixels * sizeof(float));
  write(mean_buf, 0, prior.mean);
  cl::Buffer& grid_buf = reserve(grid_, prior.grid.total() * sizeof(short));
  write(grid_buf, 0, prior.grid);
  std::vector<float> table = priorEnergyTable(options);
  cl::Buffer& table_buf = reserve(table_, table.size() * sizeof(float));
  if (table != table_host_) {  // (a larger table also means a new buffer)
    table_host_ = std::move(table);
    checkCl(queue.enqueueWriteBuffer(table_buf, CL_FALSE, 0, table_host_.size() * sizeof(float),
                                     table_host_.data()));
  }
  cl::Buffer& disp_buf = reserve(disparity_, ref_pixels * sizeof(float));
  cl::Buffer& rays_buf = reserve(rays_, ref_pixels);

  setArgs(kernel, desc_buf, mask_buf, info_buf, warp_buf, cl_int(ref), cl_int(size.width),
          cl_int(size.height), mean_buf, grid_buf, cl_int(prior.grid_cols), cl_int(prior.grid_rows),
          cl_int(options.grid_size), cl_float(options.disp_min), cl_float(options.disp_step),
          cl_int(options.labelCount()), cl_float(candidateRadius(options)), table_buf,
          cl_int(table_host_.size()), cl_int(options.match_texture),
          cl_int(options.subpixel ? 1 : 0), disp_buf, rays_buf);
  context_.enqueue(kernel,
                   cl::NDRange(static_cast<size_t>(size.width), static_cast<size_t>(size.height)));
  DenseDisparity out;
  out.disparity.create(size, CV_32FC1);
  out.rays.create(size, CV_8UC1);
  context_.download(disp_buf, out.disparity);
  context_.download(rays_buf, out.rays);
  return out;
}

}  // namespace lfslam
