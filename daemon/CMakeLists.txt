# SPDX-License-Identifier: GPL-3.0-or-later
# lfslamd: the daemon (config, wiring, threads, LCM publishing, systemd notification).
add_library(lfslam_daemon daemon_options.cpp lcm_publisher.cpp camera_monitor.cpp raw_snapshot.cpp
  replay_source.cpp latency_histogram.cpp publish_queue.cpp)
target_link_libraries(lfslam_daemon PUBLIC lfslam_core lfslam_drivers lfslam_fake lfslam_gpio
  lfslam_aravis lfslam_refocus lfslam_depth lfslam_segmenters lfslam_tracking lfslam_lcmtypes
  lfslam_dataset opencv_imgcodecs)
# The daemon's engine (daemon.h), a library so that its parts can be tested; lfslamd is main().
add_library(lfslam_daemon_engine daemon.cpp camera_drivers.cpp daemon_acquisition.cpp daemon_worker.cpp
  daemon_health.cpp triggers/acquisition_trigger.cpp triggers/simulated_clock_trigger.cpp
  triggers/pulse_line_trigger.cpp triggers/free_run_master_trigger.cpp)
target_link_libraries(lfslam_daemon_engine PUBLIC lfslam_daemon lfslam_snapshot_pipeline lfslam_sim
  lfslam_version
  PkgConfig::SYSTEMD Threads::Threads)
add_executable(lfslamd lfslamd.cpp)
target_link_libraries(lfslamd PRIVATE lfslam_daemon_engine lfslam_command_line)
