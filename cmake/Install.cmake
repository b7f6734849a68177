# SPDX-License-Identifier: GPL-3.0-or-later
# Install rules (GNUInstallDirs) and the Debian package (CPack DEB); docs/deploy.md.
# The daemon's default model directory ${CMAKE_INSTALL_FULL_DATADIR}/lfslam/models is compiled
# in (pipeline/segmentation/dnn), so a tree installs and packages only with the prefix it was
# configured with: the package is configured with CMAKE_INSTALL_PREFIX=/usr (tools/package).
include(GNUInstallDirs)
include(${CMAKE_CURRENT_LIST_DIR}/ManPages.cmake)  # man pages from --help (help2man)

# Where python3 looks on Debian: /usr/lib/python3/dist-packages for packages (any 3.x), and
# /usr/local/lib/python3.X/dist-packages for a local install. -DLFSLAM_INSTALL_PYTHONDIR= overrides.
if(NOT DEFINED LFSLAM_INSTALL_PYTHONDIR)
  if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
    set(LFSLAM_INSTALL_PYTHONDIR lib/python3/dist-packages)
  else()
    find_package(Python3 COMPONENTS Interpreter REQUIRED)
    set(LFSLAM_INSTALL_PYTHONDIR
        lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages)
  endif()
endif()

install(TARGETS lfslamd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(TARGET lfslam-refocus)
  install(TARGETS lfslam-refocus RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
# Camera bring-up on the robot (docs/bringup.md).
install(TARGETS lfslam-cameras RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The person-segmentation models: not in git, tools/setup fetches them into models/. Named one
# by one so that a missing model fails the install instead of making a package without it.
install(FILES ${PROJECT_SOURCE_DIR}/models/selfie_segmentation.onnx
              ${PROJECT_SOURCE_DIR}/models/selfie_segmentation_landscape.onnx
              ${PROJECT_SOURCE_DIR}/models/SOURCE.txt
        DESTINATION ${CMAKE_INSTALL_DATADIR}/lfslam/models)
# Their licence (Apache-2.0) and where they come from, beside them.
install(FILES ${PROJECT_SOURCE_DIR}/tools/model/LICENSE.models
        DESTINATION ${CMAKE_INSTALL_DATADIR}/lfslam/models RENAME LICENSE)
install(FILES ${PROJECT_SOURCE_DIR}/tools/model/NOTICE.models
        DESTINATION ${CMAKE_INSTALL_DATADIR}/lfslam/models RENAME NOTICE)

# The generated LCM types (lcmtypes/CMakeLists.txt): C++ headers under their own include
# directory (bot_core/ would clash with libbot's) with a pkg-config file, the jar for lcm-spy
# where Debian keeps jars, and the Python modules.
get_filename_component(_lcm_gen_dir ${LFSLAM_LCMTYPES_JAR} DIRECTORY)
install(DIRECTORY ${_lcm_gen_dir}/cpp/
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/lfslam-lcmtypes FILES_MATCHING PATTERN "*.hpp")
file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/lfslam-lcmtypes.pc @ONLY CONTENT
"prefix=@CMAKE_INSTALL_PREFIX@
includedir=\${prefix}/@CMAKE_INSTALL_INCLUDEDIR@/lfslam-lcmtypes

Name: lfslam-lcmtypes
Description: lfslam's LCM message types (header-only C++ from lcm-gen)
Version: @PROJECT_VERSION@
Requires: lcm
Cflags: -I\${includedir}
")
install(FILES ${PROJECT_BINARY_DIR}/lfslam-lcmtypes.pc
        DESTINATION ${CMAKE_INSTALL_DATADIR}/pkgconfig)
install(FILES ${LFSLAM_LCMTYPES_JAR} DESTINATION ${CMAKE_INSTALL_DATADIR}/java)
# lfslam-spy: lcm-spy with those types and the image viewer plugin (tools/spy, docs/spy.md); the
# script finds the jars in ../share/java beside itself.
install(FILES ${LFSLAM_SPY_JAR} DESTINATION ${CMAKE_INSTALL_DATADIR}/java)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/lfslam-spy DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/docs/spy.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${LFSLAM_LCMTYPES_PYTHON}/
        DESTINATION ${LFSLAM_INSTALL_PYTHONDIR} FILES_MATCHING PATTERN "*.py")
# lfslam-report (docs/report.md): it finds tools/lcmlog.py in ../share/lfslam/python beside
# itself, as lfslam-spy finds its jars; not in dist-packages, where a module named lcmlog would
# claim a name that is not ours. The types it imports are the ones above.
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/lfslam-report DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/tools/lcmlog.py DESTINATION ${CMAKE_INSTALL_DATADIR}/lfslam/python)
install(FILES ${PROJECT_SOURCE_DIR}/docs/report.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

# The service. deploy/lfslamd.service names the package's paths; another prefix gets its own.
# lib/, not CMAKE_INSTALL_LIBDIR: systemd and udev never look in a multiarch directory.
set(_deploy ${PROJECT_SOURCE_DIR}/deploy)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_deploy}/lfslamd.service)
file(READ ${_deploy}/lfslamd.service _unit)
string(REPLACE "/usr/bin/" "${CMAKE_INSTALL_FULL_BINDIR}/" _unit "${_unit}")
string(REPLACE "/etc/lfslam/" "${CMAKE_INSTALL_FULL_SYSCONFDIR}/lfslam/" _unit "${_unit}")
string(REPLACE "/usr/share/doc/lfslam/" "${CMAKE_INSTALL_FULL_DOCDIR}/" _unit "${_unit}")
file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/deploy/lfslamd.service CONTENT "${_unit}" @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/deploy/lfslamd.service DESTINATION lib/systemd/system)
install(FILES ${_deploy}/sysusers.d/lfslam.conf DESTINATION lib/sysusers.d)
install(FILES ${_deploy}/udev/70-lfslam.rules DESTINATION lib/udev/rules.d)
# FULL_SYSCONFDIR is /etc for the prefix /usr (GNUInstallDirs), where ConfigurationDirectory= is.
install(FILES ${_deploy}/lfslamd.yaml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/lfslam)
install(FILES ${PROJECT_SOURCE_DIR}/docs/deploy.md ${PROJECT_SOURCE_DIR}/docs/daemon.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
# The licences, as Debian keeps them (a DEP-5 copyright file; the texts are Debian's own).
install(FILES ${_deploy}/copyright DESTINATION ${CMAKE_INSTALL_DOCDIR})

# The Debian package: cpack -G DEB in a build configured with the prefix /usr (tools/package).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME lfslam)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "lfslam maintainers <lfslam@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "light-field SLAM front-end for a synchronized camera array (lfslamd)")
# Lines of at most 80 characters (Debian policy 5.6.13).
string(CONCAT CPACK_DEBIAN_PACKAGE_DESCRIPTION
  "lfslamd segments the people in every view of a linear camera array,\n"
  "estimates the depth of the static background from all views at once and\n"
  "publishes the see-through image, the static depth and the robot's pose on\n"
  "LCM, as a systemd service. Also lfslam-cameras, lfslam-refocus,\n"
  "lfslam-report, lfslam-spy and the LCM types (C++, Java, Python).")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
# What CPack installs must be what the binaries were compiled for (CPack's DEB default is /usr
# whatever the build's prefix is, which would leave the daemon without its models).
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_STRIP_FILES ON)
# The shared libraries' packages, from dpkg-shlibdeps (dpkg-dev, which build-essential brings).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# An OpenCL driver is opened at run time, so shlibdeps cannot see it (PoCL, or the GPU's own);
# systemd-sysusers creates the user in postinst.
set(CPACK_DEBIAN_PACKAGE_DEPENDS
    "pocl-opencl-icd | opencl-icd, systemd | systemd-standalone-sysusers | systemd-sysusers")
# lfslam-report draws with Debian's matplotlib (and /usr/bin/python3). A recommendation, not a
# dependency: the daemon runs without it, and a robot image built with --no-install-recommends
# need not carry numpy and a plotting stack; apt's default installs it.
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "udev, liblcm-bin, python3-matplotlib")
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "liblcm-dev, liblcm-java, python3")
# lfslam-spy, for watching from a desktop: a JRE with AWT (not -headless) and lcm-spy's charts.
string(APPEND CPACK_DEBIAN_PACKAGE_SUGGESTS ", default-jre, libjchart2d-java")
file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/deploy/debian/conffiles @ONLY
     CONTENT "@CMAKE_INSTALL_FULL_SYSCONFDIR@/lfslam/lfslamd.yaml\n")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${PROJECT_BINARY_DIR}/deploy/debian/conffiles ${_deploy}/debian/postinst
    ${_deploy}/debian/prerm ${_deploy}/debian/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/CPackProjectConfig.cmake @ONLY CONTENT [[
if(NOT CPACK_PACKAGING_INSTALL_PREFIX STREQUAL "/usr")
  message(WARNING "lfslam: packaging for the prefix ${CPACK_PACKAGING_INSTALL_PREFIX}, not /usr: "
                  "the robot's package comes from tools/package")
endif()
]])
set(CPACK_PROJECT_CONFIG_FILE ${PROJECT_BINARY_DIR}/CPackProjectConfig.cmake)
include(CPack)
