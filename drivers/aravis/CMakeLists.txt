# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_aravis: the camera array on Aravis 0.8 (GigE Vision, USB3 Vision, in-process fakes).
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET GLOBAL aravis-0.8)
find_package(Threads REQUIRED)
add_library(lfslam_aravis aravis_array.cpp)
target_link_libraries(lfslam_aravis PUBLIC lfslam_drivers Threads::Threads
  PRIVATE PkgConfig::ARAVIS)
