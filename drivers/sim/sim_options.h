// SPDX-License-Identifier: GPL-3.0-or-later
// Typed options of the light-field scene simulator, with presets for the paper's datasets.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "pipeline/core/config_reader.h"

namespace lfslam::sim {

/// The static room: a box with furniture, lit by lights under the ceiling.
struct RoomOptions {
  double width = 12.0;   ///< Extent along world x, m.
  double depth = 9.0;    ///< Extent along world y, m.
  double height = 3.0;   ///< Floor to ceiling, m.
  int furniture = 16;    ///< Boxes (cabinets, shelves, tables, crates, pillars) to place.
  double texel = 0.004;  ///< Texture resolution, m per texel (smaller: sharper and slower start).
  std::string texture_dir;  ///< Folder of PNG/JPEG images used as textures; empty: procedural.
  double ambient = 0.45;    ///< Share of ambient light, 0..1 (the rest comes from point lights).
};

/// The linear camera array and its sensors.
struct ArrayOptions {
  int cameras = 5;          ///< K, cameras along the array.
  int reference = -1;       ///< Reference camera; -1: the centre one.
  int width = 720;          ///< Image width, px.
  int height = 540;         ///< Image height, px.
  double fx = 890;          ///< Focal length x, px.
  double fy = 890;          ///< Focal length y, px.
  double cx = -1;           ///< Principal point x, px; -1: image centre.
  double cy = -1;           ///< Principal point y, px; -1: image centre.
  double baseline = 0.165;  ///< Spacing of adjacent cameras, m (left to right: cam0 leftmost).
  std::vector<double> distortion{-0.12, 0.06, 0.0004, -0.0003};  ///< radtan k1 k2 r1 r2.
  double intrinsics_jitter = 0.004;  ///< Per-camera relative spread of fx, fy, cx, cy (uniform +-).
  double rotation_jitter_deg = 0.3;  ///< Per-camera mounting rotation spread per axis, degrees.
  double position_jitter = 0.002;    ///< Per-camera mounting position spread per axis, m.
  double noise_sigma = 2.0;          ///< Sensor noise standard deviation, grey levels.
  double exposure_spread = 0.06;     ///< Per-camera gain drawn in 1 +- this.
  double mount_height = 1.0;         ///< Height of the array above the floor, m.
};

/// The robot's path: a smooth spline through waypoints, driven at constant speed.
struct PathOptions {
  std::vector<cv::Point2d> waypoints;  ///< Control points on the floor (world x, y), m.
  bool closed = false;                 ///< Close the path into a loop that returns to the start.
  double speed = 0.4;                  ///< Robot speed along the path, m/s.
  double rate_hz = 10;                 ///< Trigger rate, snapshots per second.
  bool shuttle = false;  ///< Open path: drive it there and back, turning on the spot at each end.
  double turn_rate_deg = 25;  ///< Shuttle: turning speed on the spot, deg/s.
  int snapshots = 0;      ///< Snapshots to produce; 0: the whole path (shuttle: there and back).
  double sway_deg = 0.6;  ///< Pitch and roll sway amplitude (uneven floor), degrees.
  int64_t start_time_ns = 1700000000000000000;  ///< Time stamp of snapshot 0, ns since the epoch.
};

/// One person's script, placed relative to the robot's path so that presets stay meaningful
/// whatever the path.
struct PersonScript {
  std::string kind = "cross";  ///< cross | lead | stand | path (see the members below).
  double time = 0;             ///< s; cross: on the robot's line of sight; lead, stand: start.
  double distance = 3;         ///< m ahead of the robot at `time` (cross, lead, stand).
  double lateral = 0;          ///< m to the robot's right at `time` (lead, stand).
  double side = 1;       ///< cross: +1 walks from the robot's left to its right, -1 the other way.
  double duration = 5;   ///< s; lead: walking ahead of the robot; stand: standing still.
  double pause = 0;      ///< s; cross: standing still on the line of sight.
  double speed = 1.2;    ///< Walking speed, m/s.
  double height = 1.75;  ///< Body height, m.
  std::vector<cv::Point3d> waypoints;  ///< path: world (x, y) and time t (s) of each point.
};

/// Everything the simulator needs.
struct SimulatorOptions {
  std::string preset = "B";  ///< presetNames(): the path and people of a dataset.
  uint64_t seed = 1;         ///< Seed of everything random: textures, furniture, cameras, noise.
  int threads = 0;           ///< Render threads; 0: all cores.
  RoomOptions room;          ///< The static scene.
  ArrayOptions array;        ///< The cameras.
  PathOptions path;          ///< The robot's motion.
  std::vector<PersonScript> people;  ///< The dynamic objects.
};

/// The names of the presets.
const std::vector<std::string>& presetNames();
/// The options of a preset: A (people cover up to ~15 % of the reference view), B (~30 %),
/// C (50 % or more, close to the array), C_STOP (C, and people who stop in the robot's way),
/// CROWD (a group walking ahead with the robot: over 60 % for 13 s on end), LOOP (people at the
/// start of a closed loop, gone when it closes), STATIC (no people). Throws
/// std::invalid_argument for an unknown name.
SimulatorOptions presetOptions(const std::string& name);
/// Reads options: `preset` first, then every other key overrides it. A `people` list replaces
/// the preset's people. Throws ConfigError naming the file, key and reason.
SimulatorOptions readSimulatorOptions(ConfigReader& config);
/// Rejects inconsistent options (throws std::invalid_argument with the key and reason).
void validate(const SimulatorOptions& options);

}  // namespace lfslam::sim
