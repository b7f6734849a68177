# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam_gpio: the GPIO trigger (libgpiod 1.6 C++ binding) and its hardware-free pulse scheduler.
pkg_check_modules(GPIODCXX REQUIRED IMPORTED_TARGET libgpiodcxx)
pkg_check_modules(GPIOD REQUIRED IMPORTED_TARGET libgpiod)
find_package(Threads REQUIRED)
add_library(lfslam_gpio
  pulse_scheduler.cpp
  gpio_trigger.cpp
)
target_link_libraries(lfslam_gpio PUBLIC lfslam_drivers Threads::Threads
  PRIVATE PkgConfig::GPIODCXX PkgConfig::GPIOD)
