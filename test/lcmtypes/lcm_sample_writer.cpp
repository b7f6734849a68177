// SPDX-License-Identifier: GPL-3.0-or-later
// Writes one message of every lfslam LCM type, with known values, to an LCM log file, for the
// Python decoding test (test_lcmtypes.py).
#include <cstdio>
#include <string>

#include <lcm/lcm-cpp.hpp>

#include "bot_core/image_t.hpp"
#include "bot_core/pose_t.hpp"
#include "lfslam/health_t.hpp"
#include "lfslam/snapshot_status_t.hpp"
#include "lfslam/stage_timings_t.hpp"
#include "lfslam/trigger_t.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: lcm_sample_writer FILE.lcmlog\n");
    return 2;
  }
  lcm::LCM lc("file://" + std::string(argv[1]) + "?mode=w");
  if (!lc.good()) {
    std::fprintf(stderr, "lcm_sample_writer: cannot open %s\n", argv[1]);
    return 1;
  }
  bot_core::image_t img{};
  img.utime = 1700000000123456;
  img.width = 3;
  img.height = 2;
  img.row_stride = 3;
  img.pixelformat = bot_core::image_t::PIXEL_FORMAT_GRAY;
  img.data = {1, 2, 3, 4, 5, 6};
  img.size = 6;
  bot_core::image_metadata_t meta;
  meta.key = "seq";
  meta.value = {'4', '2'};
  meta.n = 2;
  img.metadata = {meta};
  img.nmetadata = 1;
  lc.publish("TEST_IMAGE", &img);

  bot_core::pose_t pose{};
  pose.utime = 42;
  pose.pos[0] = 1.5;
  pose.orientation[0] = 1.0;
  lc.publish("TEST_POSE", &pose);

  lfslam::trigger_t trig{};
  trig.seq = 7;
  trig.time_ns = 123456789;
  lc.publish("TEST_TRIGGER", &trig);

  lfslam::snapshot_status_t status{};
  status.seq = 7;
  status.complete = false;
  status.problems = 1 << lfslam::camera_frame_status_t::PROBLEM_ID_GAP;
  status.ncameras = 2;
  status.cameras.resize(2);
  status.cameras[1].camera = 1;
  status.cameras[1].problem = lfslam::camera_frame_status_t::PROBLEM_ID_GAP;
  lc.publish("TEST_STATUS", &status);

  lfslam::stage_timings_t timings{};
  timings.nstages = 2;
  timings.stage = {"undistort", "refocus"};
  timings.ms = {1.25, 3.5};
  timings.total_ms = 4.75;
  lc.publish("TEST_TIMINGS", &timings);

  lfslam::health_t health{};
  health.state = "running";
  health.snapshots = 100;
  health.ncauses = 1;
  health.cause = {"missing"};
  health.cause_count = {3};
  health.last_error = "";
  lc.publish("TEST_HEALTH", &health);
  return 0;
}
