# SPDX-License-Identifier: GPL-3.0-or-later
add_subdirectory(sim)

# lfslam_drivers: frames + triggers -> snapshots.
add_library(lfslam_drivers camera_array.cpp synchronizer.cpp frame_id_counter.cpp
  free_run_trigger.cpp)
target_link_libraries(lfslam_drivers PUBLIC lfslam_core)
add_subdirectory(fake)
add_subdirectory(gpio)
add_subdirectory(aravis)
