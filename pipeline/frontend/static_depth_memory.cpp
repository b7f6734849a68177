// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/frontend/static_depth_memory.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/image.h"
#include "pipeline/frontend/light_field_frontend.h"

namespace lfslam {

StaticDepthMemory::StaticDepthMemory(const ArrayGeometry& geometry,
                                     StaticDepthMemoryOptions options)
    : geometry_(geometry), options_(options) {
  if (options_.keyframes < 1)
    throw std::invalid_argument("static depth memory: keyframes must be >= 1, not " +
                                std::to_string(options_.keyframes));
  if (!(options_.keyframe_interval_s >= 0))
    throw std::invalid_argument("static depth memory: keyframe_interval_s must be >= 0");
  if (!(options_.forget_lost_s >= 0))
    throw std::invalid_argument("static depth memory: forget_lost_s must be >= 0");
}

bool StaticDepthMemory::remember(const FrontEndOutput& out, const Eigen::Isometry3d& T_world_ref,
                                 double time_s, const cv::Mat& exclude) {
  if (!options_.enabled || out.disparity.empty()) return false;
  if (!keyframes_.empty() && time_s < keyframes_.back().time_s) keyframes_.clear();
  if (!keyframes_.empty() && time_s - keyframes_.back().time_s < options_.keyframe_interval_s)
    return false;
  const int ref = geometry_.referenceView();
  const CameraModel& m = geometry_.model(ref);
  const cv::Mat& static_mask = out.static_masks.at(static_cast<size_t>(ref));
  // The grey and colour each point is remembered with: the reference's own where it sees the
  // background, the see-through image's behind a person.
  cv::Mat grey, colour;
  if (!out.reference.empty() && !out.refocused.empty() && out.reference.depth() == CV_8U &&
      out.refocused.depth() == CV_8U && out.reference.type() == out.refocused.type()) {
    colour = out.refocused.clone();
    out.reference.copyTo(colour, static_mask);
    // A point stands for its 2x2 pixels (every second one is kept): their mean, not one of
    // them, or a fine texture would alias.
    grey = toGray(colour).clone();
    cv::blur(grey, grey, {2, 2}, {0, 0}, cv::BORDER_REPLICATE);
    cv::blur(colour, colour, {2, 2}, {0, 0}, cv::BORDER_REPLICATE);
    image_type_ = colour.type();
  }
  Keyframe k;
  k.T_world_ref = T_world_ref;
  k.time_s = time_s;
  for (int v = 0; v < out.disparity.rows; v += 2) {
    const float* d = out.disparity.ptr<float>(v);
    const uchar* s = static_mask.ptr<uchar>(v);
    const uchar* r = out.rays.empty() ? nullptr : out.rays.ptr<uchar>(v);
    const uchar* measured = out.measured.empty() ? nullptr : out.measured.ptr<uchar>(v);
    const uchar* g = grey.empty() ? nullptr : grey.ptr<uchar>(v);
    const uchar* x = exclude.empty() ? nullptr : exclude.ptr<uchar>(v);
    for (int u = 0; u < out.disparity.cols; u += 2) {
      if (!(d[u] > 0) || (x && x[u])) continue;
      if (measured ? measured[u] == 0 : s[u] == 0 && (r == nullptr || r[u] < 2)) continue;
      const double z = geometry_.depthOf(d[u]);
      k.points.emplace_back(static_cast<float>((u - m.cx) / m.fx * z),
                            static_cast<float>((v - m.cy) / m.fy * z), static_cast<float>(z));
      if (g) {
        k.grey.push_back(g[u]);
        k.colour.push_back(colour.channels() == 3 ? colour.at<cv::Vec3b>(v, u)
                                                  : cv::Vec3b::all(g[u]));
      }
    }
  }
  keyframes_.push_back(std::move(k));
  while (static_cast<int>(keyframes_.size()) > options_.keyframes) keyframes_.pop_front();
  return true;
}

void StaticDepthMemory::update(const FrontEndOutput& out, const Eigen::Isometry3d& T_world_ref,
                               double time_s, bool lost, const cv::Mat& exclude) {
  previous_pose_ = last_pose_;
  previous_time_s_ = last_time_s_;
  last_pose_ = T_world_ref;
  last_time_s_ = time_s;
  if (!lost) {
    lost_since_s_ = -1;
    ++tracked_in_a_row_;
    remember(out, T_world_ref, time_s, exclude);
    return;
  }
  tracked_in_a_row_ = 0;
  if (lost_since_s_ < 0) lost_since_s_ = time_s;
  if (time_s - lost_since_s_ >= options_.forget_lost_s) clear();
}

cv::Mat StaticDepthMemory::predictAt(double time_s) const {
  Eigen::Isometry3d last, predicted;
  if (keyframes_.empty() || !predictedMotion(time_s, &last, &predicted)) return {};
  return predict(predicted);
}

void StaticDepthMemory::predictInput(const Eigen::Isometry3d& T_world_ref, FrontEndInput& input,
                                     cv::Mat* grey) const {
  cv::Mat own_grey;
  cv::Mat& g = grey ? *grey : own_grey;
  input.remembered_disparity = predict(T_world_ref, &g, &input.remembered_image);
  input.remembered_known = g == g;  // not NaN: the image is remembered there
  const auto present = std::find_if(input.images.begin(), input.images.end(),
                                    [](const cv::Mat& m) { return !m.empty(); });
  if (present == input.images.end() || present->type() != input.remembered_image.type()) {
    input.remembered_image.release();  // remembered from views of another pixel type
    input.remembered_known.release();
  }
}

bool StaticDepthMemory::predictInputAt(double time_s, FrontEndInput& input) const {
  Eigen::Isometry3d last, predicted;
  if (keyframes_.empty() || !predictedMotion(time_s, &last, &predicted)) return false;
  predictInput(predicted, input);
  return true;
}

bool StaticDepthMemory::predictedMotion(double time_s, Eigen::Isometry3d* T_world_last,
                                        Eigen::Isometry3d* T_world_predicted) const {
  // The velocity comes from the last two tracked poses: a lost snapshot's pose is the motion
  // model's guess, and one pose alone has none (a robot moving at 1 m/s is 0.1 m off the last
  // pose at 10 Hz, and the remembered background with it). Until then nothing is predicted;
  // the keyframes wait (up to forget_lost_s).
  if (keyframes_.empty() || tracked_in_a_row_ < 2) return false;
  *T_world_last = last_pose_;
  *T_world_predicted =
      extrapolatePose(previous_pose_, previous_time_s_, last_pose_, last_time_s_, time_s);
  return true;
}

cv::Mat StaticDepthMemory::predict(const Eigen::Isometry3d& T_world_ref, cv::Mat* grey,
                                   cv::Mat* image) const {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  if (grey) grey->release();
  if (image) image->release();
  if (keyframes_.empty()) return {};
  const cv::Size size = geometry_.size(geometry_.referenceView());
  // One z-buffer per keyframe (m, with the nearest point's index), projected in parallel, then
  // merged newest first.
  std::vector<cv::Mat> nearest(keyframes_.size()), nearest_point(keyframes_.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(keyframes_.size())), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i)
      project(keyframes_[static_cast<size_t>(i)], T_world_ref, nearest[static_cast<size_t>(i)],
              nearest_point[static_cast<size_t>(i)]);
  });
  cv::Mat disparity(size, CV_32FC1, cv::Scalar(kNaN));
  if (grey) *grey = cv::Mat(size, CV_32FC1, cv::Scalar(kNaN));
  if (grey && image) *image = cv::Mat::zeros(size, image_type_);
  const float scale = static_cast<float>(geometry_.disparityScale());
  for (size_t i = nearest.size(); i-- > 0;) {
    const Keyframe& k = keyframes_[i];
    const bool with_grey = grey && k.grey.size() == k.points.size();
    const bool with_image = with_grey && image && k.colour.size() == k.points.size();
    for (int v = 0; v < size.height; ++v) {
      const float* zr = nearest[i].ptr<float>(v);
      const int* point = nearest_point[i].ptr<int>(v);
      float* d = disparity.ptr<float>(v);
      for (int u = 0; u < size.width; ++u) {
        if (!std::isnan(d[u]) || !std::isfinite(zr[u])) continue;
        d[u] = scale / zr[u];
        if (!with_grey) continue;
        const size_t n = static_cast<size_t>(point[u]);
        grey->at<float>(v, u) = k.grey[n];
        if (!with_image) continue;
        if (image_type_ == CV_8UC3)
          image->at<cv::Vec3b>(v, u) = k.colour[n];
        else
          image->at<uchar>(v, u) = k.grey[n];
      }
    }
  }
  return disparity;
}

void StaticDepthMemory::project(const Keyframe& k, const Eigen::Isometry3d& T_world_ref, cv::Mat& z,
                                cv::Mat& point) const {
  const int ref = geometry_.referenceView();
  const CameraModel& m = geometry_.model(ref);
  const cv::Size size = geometry_.size(ref);
  const float fx = static_cast<float>(m.fx), fy = static_cast<float>(m.fy);
  const float cx = static_cast<float>(m.cx), cy = static_cast<float>(m.cy);
  constexpr float kNearest = 0.05f;  // m: points closer to the camera are left out
  const Eigen::Isometry3f T = (T_world_ref.inverse() * k.T_world_ref).cast<float>();
  z.create(size, CV_32FC1);
  z.setTo(cv::Scalar(std::numeric_limits<float>::infinity()));
  point = cv::Mat(size, CV_32SC1, cv::Scalar(-1));
  for (size_t n = 0; n < k.points.size(); ++n) {
    const Eigen::Vector3f q = T * k.points[n];
    if (!(q.z() > kNearest)) continue;
    const float x = fx * q.x() / q.z() + cx, y = fy * q.y() / q.z() + cy;
    if (!(x > -1 && y > -1 && x < static_cast<float>(size.width) &&
          y < static_cast<float>(size.height)))
      continue;
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    for (int yy = std::max(y0, 0); yy <= std::min(y0 + 1, size.height - 1); ++yy) {
      float* row = z.ptr<float>(yy);
      int* index = point.ptr<int>(yy);
      for (int xx = std::max(x0, 0); xx <= std::min(x0 + 1, size.width - 1); ++xx) {
        if (!(q.z() < row[xx])) continue;
        row[xx] = q.z();
        index[xx] = static_cast<int>(n);
      }
    }
  }
}

Eigen::Isometry3d extrapolatePose(const Eigen::Isometry3d& T_prev, double t_prev,
                                  const Eigen::Isometry3d& T_last, double t_last, double t_now) {
  if (!(t_last > t_prev)) return T_last;
  const double scale = (t_now - t_last) / (t_last - t_prev);
  const Eigen::Isometry3d step = T_prev.inverse() * T_last;  // in T_prev's frame
  const Eigen::AngleAxisd rotation(step.rotation());
  Eigen::Isometry3d scaled = Eigen::Isometry3d::Identity();
  scaled.linear() = Eigen::AngleAxisd(rotation.angle() * scale, rotation.axis()).toRotationMatrix();
  scaled.translation() = step.translation() * scale;
  return T_last * scaled;
}

}  // namespace lfslam
