# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_fake: hardware-free trigger and camera array (virtual or real clock, injected faults).
find_package(Threads REQUIRED)
add_library(lfslam_fake
  fake_trigger.cpp
  simulated_array.cpp
)
target_link_libraries(lfslam_fake PUBLIC lfslam_drivers lfslam_sim Threads::Threads)
