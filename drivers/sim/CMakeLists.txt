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
