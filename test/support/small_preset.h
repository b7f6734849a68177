// SPDX-License-Identifier: GPL-3.0-or-later
// A simulator preset made small for quick tests: fewer pixels (the focal length scaled with
// them) and coarser textures; everything else is the preset's.
#pragma once

#include <string>

#include "drivers/sim/simulator.h"

namespace lfslam::test_env {

inline sim::SimulatorOptions smallPreset(const std::string& preset, int width, int height,
                                         double fx, double texel) {
  sim::SimulatorOptions o = sim::presetOptions(preset);
  o.array.width = width;
  o.array.height = height;
  o.array.fx = o.array.fy = fx;
  o.room.texel = texel;
  return o;
}

}  // namespace lfslam::test_env
