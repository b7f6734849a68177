// SPDX-License-Identifier: GPL-3.0-or-later
// SnapshotPipeline's pipeline.backend auto: the first snapshots alternate between OpenCL and
// the CPU, the faster is kept, and nothing a user sees depends on which ran (bit-exact twins).
#include "pipeline/snapshot/snapshot_pipeline.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "drivers/sim/simulator.h"
#include "test/support/opencl_test_env.h"
#include "test/support/small_preset.h"

namespace lfslam {
namespace {

sim::SimulatorOptions smallScene() {
  sim::SimulatorOptions o = test_env::smallPreset("B", 180, 135, 222, 0.02);
  o.path.snapshots = 7;
  return o;
}

SnapshotPipelineOptions options(bool auto_backend, const std::string& device = "auto") {
  SnapshotPipelineOptions o;
  o.frontend.backend = ComputeBackend::kCpu;
  o.frontend.compute.device = device;
  o.frontend.depth.disp_max = 40;
  o.segmentation.kind = "ground_truth";
  o.tracking = false;
  o.memory = false;
  o.auto_backend = auto_backend;
  o.auto_backend_trials = 2;
  return o;
}

Snapshot snapshotOf(const sim::Simulator& simulator, int index) {
  GroundTruthSnapshot truth = simulator.render(index);
  for (size_t k = 0; k < truth.snapshot.frames.size(); ++k)
    truth.snapshot.frames[k].truth_mask = truth.masks[k];
  return truth.snapshot;
}

void expectSameOutput(const FrontEndOutput& a, const FrontEndOutput& b, int index) {
  EXPECT_EQ(cv::norm(a.refocused, b.refocused, cv::NORM_INF), 0) << "snapshot " << index;
  EXPECT_EQ(cv::norm(a.disparity, b.disparity, cv::NORM_INF), 0) << "snapshot " << index;
}

TEST(SnapshotPipelineBackend, AutoTimesBothThenKeepsOneWithTheSameResults) {
  SKIP_WITHOUT_OPENCL();
  const sim::Simulator simulator(smallScene());
  const int reference = simulator.referenceCamera();
  SnapshotPipeline automatic(simulator.calibration(), reference, options(true));
  SnapshotPipeline cpu(simulator.calibration(), reference, options(false));
  EXPECT_TRUE(automatic.backendChoice().empty());
  for (int i = 0; i < 7; ++i) {
    const Snapshot s = snapshotOf(simulator, i);
    const SnapshotResult a = automatic.process(s);
    const SnapshotResult c = cpu.process(s);
    expectSameOutput(a.frontend, c.frontend, i);
    EXPECT_EQ(a.backend_chosen, i == 3) << "snapshot " << i;  // 2 trials each: decided on the 4th
    EXPECT_EQ(automatic.backendChoice().empty(), i < 3) << "snapshot " << i;
  }
  const std::string& choice = automatic.backendChoice();
  EXPECT_TRUE(choice.rfind("opencl: ", 0) == 0 || choice.rfind("cpu: ", 0) == 0) << choice;
  EXPECT_NE(choice.find("median of 2 snapshots"), std::string::npos) << choice;
  EXPECT_EQ(automatic.frontend().backendName() == "cpu", choice.rfind("cpu: ", 0) == 0) << choice;
}

TEST(SnapshotPipelineBackend, AutoWithoutAnOpenClDeviceTakesTheCpuAtOnceAndSaysWhy) {
  const sim::Simulator simulator(smallScene());
  SnapshotPipeline automatic(simulator.calibration(), simulator.referenceCamera(),
                             options(true, "no-such-device"));
  EXPECT_EQ(automatic.backendChoice().rfind("cpu: no OpenCL device to measure (", 0), 0u)
      << automatic.backendChoice();
  EXPECT_EQ(automatic.frontend().backendName(), "cpu");
  const SnapshotResult r = automatic.process(snapshotOf(simulator, 0));
  EXPECT_FALSE(r.backend_chosen);  // chosen before the first snapshot
  EXPECT_FALSE(r.frontend.refocused.empty());
}

}  // namespace
}  // namespace lfslam
