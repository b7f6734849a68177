// SPDX-License-Identifier: GPL-3.0-or-later
// lfslamd's camera drivers by driver.kind (daemon/camera_drivers.h): the table's makers, the
// names health reports, and the refusals that name the config and key.
#include "daemon/camera_drivers.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "pipeline/core/config_reader.h"

namespace lfslam {
namespace {

struct Driver {
  DaemonOptions options;
  std::vector<std::string> log;
  CameraDriverSetup make(const std::string& kind, int cameras) {
    options.driver.kind = kind;
    CameraDriverSetup s;
    s.options = &options;
    s.config_name = "robot.yaml";
    s.cameras = cameras;
    s.period_ns = 100'000'000;
    s.log = [this](const char*, const std::string& text) { log.push_back(text); };
    return s;
  }
};

TEST(CameraDrivers, SimAndReplayGiveTheSimulatedArrayWithItsNames) {
  for (const char* kind : {"sim", "replay"}) {
    Driver s;
    const CameraDriverSetup setup = s.make(kind, 3);  // no simulator: nothing is rendered
    const std::vector<std::string> names = cameraNames(setup);
    ASSERT_EQ(names.size(), 3u) << kind;
    const std::unique_ptr<CameraArray> array = makeCameraArray(setup);
    ASSERT_EQ(array->size(), 3) << kind;
    for (int k = 0; k < 3; ++k) EXPECT_EQ(array->cameraName(k), names[k]) << kind;
    EXPECT_NE(dynamic_cast<SimulatedArray*>(array.get()), nullptr) << kind;
    // Cameras that cannot be lost: no counters, nothing to reconnect or keep in step.
    EXPECT_TRUE(array->stats().empty());
    EXPECT_FALSE(array->countsTransport());
    EXPECT_FALSE(array->lost(1));
    std::string error;
    EXPECT_FALSE(array->reconnect(1, &error));
    EXPECT_NE(error.find(names[1]), std::string::npos) << error;
    EXPECT_TRUE(array->syncExposure(&error));
  }
}

TEST(CameraDrivers, AravisNamesAreTheConfiguredCamerasAndTheirCountMustFit) {
  Driver s;
  s.options.driver.aravis.cameras = {"cam-a", "cam-b"};
  const CameraDriverSetup setup = s.make("aravis", 3);
  EXPECT_EQ(cameraNames(setup), (std::vector<std::string>{"cam-a", "cam-b"}));
  try {
    makeCameraArray(setup);  // refused before any camera is opened
    FAIL() << "two configured cameras made an array of a three-camera calibration";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("robot.yaml: driver.aravis.cameras: 2 cameras, but the "
                                         "calibration has 3"),
              std::string::npos)
        << e.what();
  }
}

TEST(CameraDrivers, TheSimulatedTransferMustFitThePeriod) {
  Driver s;
  s.options.trigger.rate_hz = 200;  // 5 ms: less than the simulated cameras' transfer
  CameraDriverSetup setup = s.make("sim", 5);
  setup.period_ns = 5'000'000;
  try {
    makeCameraArray(setup);
    FAIL() << "a 200 Hz simulated array was made";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("robot.yaml: trigger.rate_hz: 200 Hz"), std::string::npos)
        << e.what();
  }
}

TEST(CameraDrivers, AnUnknownKindOrAMissingLogIsRefused) {
  Driver s;
  CameraDriverSetup setup = s.make("lidar", 5);
  EXPECT_THROW(cameraNames(setup), std::invalid_argument);
  EXPECT_THROW(makeCameraArray(setup), std::invalid_argument);
  setup = s.make("sim", 5);
  setup.log = nullptr;
  EXPECT_THROW(makeCameraArray(setup), std::invalid_argument);
}

}  // namespace
}  // namespace lfslam
