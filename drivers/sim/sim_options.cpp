// SPDX-License-Identifier: GPL-3.0-or-later
#include "drivers/sim/sim_options.h"

#include <stdexcept>

namespace lfslam::sim {
namespace {

PersonScript cross(double time, double distance, double side, double pause = 0) {
  PersonScript p;
  p.kind = "cross";
  p.time = time;
  p.distance = distance;
  p.side = side;
  p.pause = pause;
  return p;
}

PersonScript lead(double time, double distance, double lateral, double duration) {
  PersonScript p;
  p.kind = "lead";
  p.time = time;
  p.distance = distance;
  p.lateral = lateral;
  p.duration = duration;
  return p;
}

PersonScript stand(double time, double distance, double lateral, double duration) {
  PersonScript p;
  p.kind = "stand";
  p.time = time;
  p.distance = distance;
  p.lateral = lateral;
  p.duration = duration;
  return p;
}

// C's people, close to the array, a group at the end: 50 % and more at the peaks.
std::vector<PersonScript> peopleOfC() {
  return {cross(2.5, 1.5, 1),      lead(6, 1.3, 0.1, 6), cross(8, 3.0, -1),
          stand(14, 2.9, -0.5, 3), cross(19, 1.15, -1),  cross(19.6, 2.0, 1)};
}

// An S-shaped drive of about 9.5 m through the middle of the room, as the paper's A/B/C
// sequences roughly follow one path with growing dynamics. A, B and C drive it there and back
// (the people's scripts repeat on the way back): 61.8 s, the 60 s and more of the evaluation.
const std::vector<cv::Point2d> kOpenPath{
    {1.8, 2.6}, {4.5, 3.0}, {7.0, 4.8}, {9.0, 6.1}, {10.2, 6.5}};
// A rectangle of 6 x 4 m that closes on its start.
// Starts halfway along a side, so that the loop closes on a straight stretch.
const std::vector<cv::Point2d> kLoopPath{{6, 2.5}, {9, 2.5}, {9, 4.5}, {9, 6.5},
                                         {6, 6.5}, {3, 6.5}, {3, 4.5}, {3, 2.5}};

}  // namespace

const std::vector<std::string>& presetNames() {
  static const std::vector<std::string> names{"A", "B", "C", "C_STOP", "CROWD", "LOOP", "STATIC"};
  return names;
}

SimulatorOptions presetOptions(const std::string& name) {
  SimulatorOptions o;
  o.preset = name;
  o.path.waypoints = kOpenPath;
  o.path.shuttle = name != "LOOP" && name != "STATIC";
  if (name == "A") {
    // People at 3.5-5 m: they cover up to about 15 % of the reference view.
    o.people = {cross(4, 4.2, 1), cross(9, 3.8, -1, 2.0), stand(13, 4.6, 1.0, 4),
                cross(19, 3.5, 1)};
  } else if (name == "B") {
    // People at 2-4.5 m, sometimes two at once: about 30 %.
    o.people = {cross(3, 2.2, 1), cross(7, 3.2, -1, 2.5), cross(7.5, 4.5, 1), lead(12, 1.9, 0.4, 5),
                cross(19.5, 1.8, -1)};
  } else if (name == "C") {
    o.people = peopleOfC();
  } else if (name == "C_STOP") {
    // C, and two people who stop in the robot's way while it drives on towards them (from
    // 2.8 m and 2.6 m to about 1.2 m).
    o.people = peopleOfC();
    o.people.push_back(stand(9.5, 2.8, 0.1, 4));
    o.people.push_back(stand(15.5, 2.6, -0.1, 3.5));
  } else if (name == "CROWD") {
    // A group of three walking ahead of the robot at 1-2 m, in its direction (motion that can
    // win a tracker's RANSAC), for 12-14 s: more than 60 % of the reference view for 13 s on
    // end; then one stops in its way (from 2.6 m to 1 m), and two cross at about 1 m.
    o.people = {lead(2, 1.5, -0.4, 14),   lead(2.5, 1.8, 0.4, 14), lead(3, 1.25, 0.05, 12),
                stand(16.5, 2.6, 0.0, 4), cross(21, 1.0, 1),       cross(21.8, 1.1, -1)};
  } else if (name == "LOOP") {
    // People in view at the start of the loop; all of them have left before it closes.
    o.path.waypoints = kLoopPath;
    o.path.closed = true;
    o.people = {stand(0, 3.0, 0.8, 3), lead(0, 2.2, -0.3, 6), cross(4, 3.0, 1, 1.0),
                cross(10, 4.0, -1)};
  } else if (name == "STATIC") {
    o.people.clear();
  } else {
    std::string list;
    for (const auto& n : presetNames()) list += (list.empty() ? "" : ", ") + n;
    throw std::invalid_argument("unknown preset '" + name + "' (one of " + list + ")");
  }
  return o;
}

SimulatorOptions readSimulatorOptions(ConfigReader& cfg) {
  std::string preset = "B";
  cfg.readChoice("preset", preset, presetNames());
  SimulatorOptions o = presetOptions(preset);
  cfg.read("seed", o.seed);
  cfg.read("threads", o.threads, 0, 256);

  ConfigReader room = cfg.child("room");
  room.read("width", o.room.width, 2.0, 100.0);
  room.read("depth", o.room.depth, 2.0, 100.0);
  room.read("height", o.room.height, 2.0, 20.0);
  room.read("furniture", o.room.furniture, 0, 200);
  room.read("texel", o.room.texel, 0.001, 0.05);
  room.read("texture_dir", o.room.texture_dir);
  room.read("ambient", o.room.ambient, 0.0, 1.0);

  ConfigReader array = cfg.child("array");
  array.read("cameras", o.array.cameras, 2, 16);
  array.read("reference", o.array.reference, -1, 15);
  array.read("width", o.array.width, 16, 4096);
  array.read("height", o.array.height, 16, 4096);
  array.read("fx", o.array.fx, 1.0, 1e5);
  array.read("fy", o.array.fy, 1.0, 1e5);
  array.read("cx", o.array.cx, -1.0, 1e5);
  array.read("cy", o.array.cy, -1.0, 1e5);
  array.read("baseline", o.array.baseline, 0.001, 2.0);
  array.readList("distortion", o.array.distortion, 4);
  array.read("intrinsics_jitter", o.array.intrinsics_jitter, 0.0, 0.1);
  array.read("rotation_jitter_deg", o.array.rotation_jitter_deg, 0.0, 10.0);
  array.read("position_jitter", o.array.position_jitter, 0.0, 0.1);
  array.read("noise_sigma", o.array.noise_sigma, 0.0, 50.0);
  array.read("exposure_spread", o.array.exposure_spread, 0.0, 0.5);
  array.read("mount_height", o.array.mount_height, 0.1, 10.0);
  if (o.array.reference >= o.array.cameras) {
    array.fail("reference", "must be below cameras (" + std::to_string(o.array.cameras) + ")");
  }

  ConfigReader path = cfg.child("path");
  std::vector<std::vector<double>> waypoints;
  path.readRows("waypoints", waypoints, 2);
  if (path.has("waypoints")) {
    if (waypoints.size() < 2) path.fail("waypoints", "need at least 2 points");
    o.path.waypoints.clear();
    for (const auto& w : waypoints) o.path.waypoints.emplace_back(w[0], w[1]);
  }
  path.read("closed", o.path.closed);
  path.read("shuttle", o.path.shuttle);
  path.read("turn_rate_deg", o.path.turn_rate_deg, 1.0, 360.0);
  path.read("speed", o.path.speed, 0.01, 5.0);
  path.read("rate_hz", o.path.rate_hz, 0.1, 500.0);
  path.read("snapshots", o.path.snapshots, 0, 10000000);
  path.read("sway_deg", o.path.sway_deg, 0.0, 10.0);
  path.read("start_time_ns", o.path.start_time_ns, int64_t{0}, int64_t{4000000000000000000});

  if (cfg.has("people")) {
    o.people.clear();
    for (ConfigReader& p : cfg.childList("people")) {
      PersonScript s;
      p.readChoice("kind", s.kind, {"cross", "lead", "stand", "path"});
      p.read("time", s.time, -1e6, 1e6);
      p.read("distance", s.distance, 0.3, 100.0);
      p.read("lateral", s.lateral, -100.0, 100.0);
      p.read("side", s.side, -1.0, 1.0);
      p.read("duration", s.duration, 0.0, 1e6);
      p.read("pause", s.pause, 0.0, 1e6);
      p.read("speed", s.speed, 0.1, 5.0);
      p.read("height", s.height, 0.5, 2.5);
      std::vector<std::vector<double>> pts;
      p.readRows("waypoints", pts, 3);
      for (const auto& w : pts) s.waypoints.emplace_back(w[0], w[1], w[2]);
      if (s.kind == "path" && s.waypoints.size() < 2)
        p.fail("waypoints", "kind 'path' needs at least 2 [x, y, t] points");
      for (size_t i = 1; i < s.waypoints.size(); ++i) {
        if (s.waypoints[i].z < s.waypoints[i - 1].z)
          p.fail("waypoints", "times must not decrease (point " + std::to_string(i) + ")");
      }
      if (s.side == 0) p.fail("side", "must be +1 or -1");
      o.people.push_back(s);
    }
  }
  cfg.finish();
  try {
    validate(o);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(cfg.source() + ": " + e.what());
  }
  return o;
}

void validate(const SimulatorOptions& o) {
  auto fail = [](const std::string& key, const std::string& why) {
    throw std::invalid_argument(key + ": " + why);
  };
  if (o.array.reference >= o.array.cameras) fail("array.reference", "must be below array.cameras");
  if (o.array.distortion.size() != 4) fail("array.distortion", "needs 4 radtan coefficients");
  if (o.array.mount_height >= o.room.height - 0.05)
    fail("array.mount_height", "must be below the ceiling");
  const double half_span = o.array.baseline * (o.array.cameras - 1) / 2;
  for (size_t i = 0; i < o.path.waypoints.size(); ++i) {
    const cv::Point2d& p = o.path.waypoints[i];
    if (p.x < half_span || p.y < half_span || p.x > o.room.width - half_span ||
        p.y > o.room.depth - half_span) {
      fail("path.waypoints[" + std::to_string(i) + "]",
           "outside the room (room.width x room.depth)");
    }
    if (i > 0 && cv::norm(p - o.path.waypoints[i - 1]) < 1e-3)
      fail("path.waypoints[" + std::to_string(i) + "]", "repeats the previous point");
  }
  if (o.path.waypoints.size() < 2) fail("path.waypoints", "need at least 2 points");
  if (o.path.shuttle && o.path.closed) fail("path.shuttle", "needs an open path (path.closed)");
  if (!(o.path.turn_rate_deg > 0)) fail("path.turn_rate_deg", "must be positive");
}

}  // namespace lfslam::sim
