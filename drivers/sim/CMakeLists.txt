# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_sim: the light-field scene simulator (static room, people, robot path, array, sensors).
add_library(lfslam_sim
  people.cpp
  scene.cpp
  sim_options.cpp
  simulator.cpp
  texture.cpp
  trajectory.cpp
)
target_link_libraries(lfslam_sim PUBLIC lfslam_core lfslam_dataset)
# The per-pixel ray tests are the simulator's hot loop: let the compiler inline and unroll them
# (-std=c++20 without GNU extensions keeps FP contraction off, so results stay reproducible).
target_compile_options(lfslam_sim PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3>)
