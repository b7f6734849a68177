# SPDX-License-Identifier: GPL-3.0-or-later
# Command-line tools over the libraries.
add_executable(lfslam-sim lfslam_sim.cpp)
target_link_libraries(lfslam-sim PRIVATE lfslam_command_line lfslam_sim lfslam_dataset)
# lfslam-eval: an estimated trajectory against ground truth (docs/evaluation.md).
add_executable(lfslam-eval lfslam_eval.cpp)
target_link_libraries(lfslam-eval PRIVATE lfslam_command_line lfslam_evaluation opencv_imgproc opencv_imgcodecs
  nlohmann_json::nlohmann_json)

# Benchmarks: programs that print figures (see docs/benchmarks.md); not tests.
add_executable(bench_simulator bench/bench_simulator.cpp)
target_link_libraries(bench_simulator PRIVATE lfslam_command_line lfslam_sim)
add_executable(lfslam-track lfslam_track.cpp)
target_link_libraries(lfslam-track PRIVATE lfslam_command_line lfslam_tracking lfslam_rgbd_peer lfslam_frontend
                      lfslam_dataset lfslam_segmentation_dnn lfslam_snapshot_pipeline
                      lfslam_evaluation opencv_imgcodecs)
add_executable(bench_tracker bench/bench_tracker.cpp)
target_link_libraries(bench_tracker PRIVATE lfslam_command_line lfslam_tracking lfslam_frontend lfslam_sim)
add_executable(bench_segmentation bench/bench_segmentation.cpp)
target_link_libraries(bench_segmentation PRIVATE lfslam_command_line lfslam_segmentation_dnn lfslam_sim
                      opencv_imgcodecs)
add_executable(bench_frontend bench/bench_frontend.cpp)
target_link_libraries(bench_frontend PRIVATE lfslam_command_line lfslam_snapshot_pipeline lfslam_sim opencv_calib3d
  opencv_photo opencv_imgcodecs)

# lfslam-refocus (the front-end on files) and the HCI real-light-field benchmark.
if(TARGET lfslam_frontend)
  add_executable(lfslam-refocus lfslam_refocus.cpp)
  target_link_libraries(lfslam-refocus PRIVATE lfslam_command_line lfslam_frontend lfslam_segmentation_dnn
                        opencv_imgcodecs)
  add_executable(bench_hci bench/bench_hci.cpp)
  target_link_libraries(bench_hci PRIVATE lfslam_command_line lfslam_frontend opencv_imgcodecs opencv_calib3d
                        opencv_photo)
  target_compile_definitions(bench_hci PRIVATE LFSLAM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
add_executable(bench_refocus bench/bench_refocus.cpp)
target_link_libraries(bench_refocus PRIVATE lfslam_command_line lfslam_refocus)
add_executable(bench_dense_matcher bench/bench_dense_matcher.cpp)
target_link_libraries(bench_dense_matcher PRIVATE lfslam_command_line lfslam_depth)
add_executable(bench_support_points bench/bench_support_points.cpp)
target_link_libraries(bench_support_points PRIVATE lfslam_command_line lfslam_depth lfslam_sim opencv_imgproc)
add_subdirectory(spy)  # lfslam-spy: lcm-spy image viewer plugin (docs/spy.md)
# lfslam-cameras: camera bring-up (list, features, set, profile, grab; docs/bringup.md).
add_executable(lfslam-cameras lfslam_cameras.cpp)
target_link_libraries(lfslam-cameras PRIVATE lfslam_command_line lfslam_daemon PkgConfig::ARAVIS)
