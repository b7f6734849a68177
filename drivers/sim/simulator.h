// SPDX-License-Identifier: GPL-3.0-or-later
// The light-field scene simulator: a linear camera array driven through a room with people,
// rendered with exact ground truth (depth, masks, poses, the background without people).
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "drivers/sim/people.h"
#include "drivers/sim/scene.h"
#include "drivers/sim/sim_options.h"
#include "drivers/sim/trajectory.h"
#include "pipeline/core/calibration.h"
#include "pipeline/dataset/ground_truth.h"

namespace lfslam::sim {

/// One rendered view.
struct ViewRender {
  cv::Mat image;  ///< CV_8UC3 BGR through the sensor model (gain, noise); empty if not asked.
  cv::Mat depth;  ///< CV_32FC1 z-depth, m, of the nearest surface (people included).
  cv::Mat mask;   ///< CV_8UC1, 255 where a person is nearer than the static scene.
  cv::Mat static_image;  ///< CV_8UC3 static scene only, camera gain, no noise; empty if not asked.
  cv::Mat static_depth;  ///< CV_32FC1 z-depth of the static scene, m.
};

class Simulator {
 public:
  /// Builds the scene (textures, furniture), the array and the people. Throws
  /// std::invalid_argument for inconsistent options.
  explicit Simulator(SimulatorOptions options);

  const SimulatorOptions& options() const { return options_; }
  /// The array's calibration, as the simulator's camchain.yaml holds it.
  const Calibration& calibration() const { return calibration_; }
  int referenceCamera() const { return reference_; }
  int snapshotCount() const { return snapshot_count_; }
  /// Time stamp of snapshot `index`, ns.
  int64_t timestampNs(int index) const;
  /// Time of snapshot `index` since the start, s.
  double timeSeconds(int index) const;
  /// Pose of `camera` at snapshot `index`: maps camera coordinates to world coordinates.
  Eigen::Isometry3d cameraPose(int index, int camera) const;
  /// The people's bodies at snapshot `index`.
  std::vector<Body> bodies(int index) const;
  const StaticScene& scene() const { return scene_; }
  const Trajectory& trajectory() const { return trajectory_; }
  /// The robot's motion along the trajectory over time.
  const Drive& drive() const { return drive_; }
  const std::vector<Person>& people() const { return people_; }

  /// Snapshot `index` with all ground truth. Thread-safe; parallel inside (cv::parallel_for_).
  GroundTruthSnapshot render(int index) const;
  /// One view of snapshot `index`. `with_people` false leaves the people out; `colour` false
  /// skips the images (depth and masks only, for coverage).
  ViewRender renderView(int index, int camera, bool with_people = true, bool colour = true) const;
  /// Fraction of the reference view covered by people at snapshot `index`.
  double coverage(int index) const;

 private:
  void buildArray();
  void buildPeople();
  ViewRender renderWith(int index, int camera, const std::vector<Body>& bodies, bool colour,
                        bool want_static_image) const;

  SimulatorOptions options_;
  Trajectory trajectory_;
  Drive drive_;
  StaticScene scene_;
  Calibration calibration_;
  int reference_ = 0;
  int snapshot_count_ = 0;
  std::vector<Eigen::Isometry3d> T_rig_cam_;  // camera k in the rig frame
  std::vector<double> gain_;                  // per-camera exposure gain
  std::vector<cv::Mat> rays_;                 // per camera: CV_32FC2 normalised ray per pixel
  std::vector<cv::Mat> tile_bounds_;  // per camera: CV_64FC4 (xmin, xmax, ymin, ymax) per tile
  std::vector<Person> people_;
};

}  // namespace lfslam::sim
