# SPDX-License-Identifier: GPL-3.0-or-later
# Install rules (GNUInstallDirs); the Debian package is debian/ (tools/package); docs/deploy.md.
# The daemon's default model directory ${CMAKE_INSTALL_FULL_DATADIR}/lfslam/models is compiled
# in (pipeline/segmentation/dnn), so a tree installs only with the prefix it was configured
# with: the package's is /usr (debhelper's).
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
# Debian's Java policy: NAME-VERSION.jar, and NAME.jar a link to it (what the users name).
function(lfslam_install_jar jar)
  get_filename_component(_name ${jar} NAME_WE)
  install(FILES ${jar} DESTINATION ${CMAKE_INSTALL_DATADIR}/java
          RENAME ${_name}-${PROJECT_VERSION}.jar)
  file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/jar-links)
  file(CREATE_LINK ${_name}-${PROJECT_VERSION}.jar ${PROJECT_BINARY_DIR}/jar-links/${_name}.jar
       SYMBOLIC)
  install(FILES ${PROJECT_BINARY_DIR}/jar-links/${_name}.jar DESTINATION ${CMAKE_INSTALL_DATADIR}/java)
endfunction()
lfslam_install_jar(${LFSLAM_LCMTYPES_JAR})
# lfslam-spy: lcm-spy with those types and the image viewer plugin (tools/spy, docs/spy.md); the
# script finds the jars in ../share/java beside itself.
lfslam_install_jar(${LFSLAM_SPY_JAR})
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/lfslam-spy DESTINATION ${CMAKE_INSTALL_BINDIR})
# The Debian package puts the tools in a package of their own, lfslam-tools, with their docs.
set(LFSLAM_TOOLS_DOCDIR ${CMAKE_INSTALL_DOCDIR} CACHE STRING "where the tools' docs go")
install(FILES ${PROJECT_SOURCE_DIR}/docs/spy.md DESTINATION ${LFSLAM_TOOLS_DOCDIR})
install(DIRECTORY ${LFSLAM_LCMTYPES_PYTHON}/
        DESTINATION ${LFSLAM_INSTALL_PYTHONDIR} FILES_MATCHING PATTERN "*.py")
# lfslam-report (docs/report.md): it finds tools/lcmlog.py in ../share/lfslam/python beside
# itself, as lfslam-spy finds its jars; not in dist-packages, where a module named lcmlog would
# claim a name that is not ours. The types it imports are the ones above.
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/lfslam-report DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/tools/lcmlog.py DESTINATION ${CMAKE_INSTALL_DATADIR}/lfslam/python)
install(FILES ${PROJECT_SOURCE_DIR}/docs/report.md DESTINATION ${LFSLAM_TOOLS_DOCDIR})

# The service. deploy/lfslamd.service names the package's paths; another prefix gets its own.
# lib/, not CMAKE_INSTALL_LIBDIR: systemd and udev never look in a multiarch directory.
set(_deploy ${PROJECT_SOURCE_DIR}/deploy)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_deploy}/lfslamd.service)
file(READ ${_deploy}/lfslamd.service _unit)
string(REPLACE "/usr/bin/" "${CMAKE_INSTALL_FULL_BINDIR}/" _unit "${_unit}")
string(REPLACE "/etc/lfslam/" "${CMAKE_INSTALL_FULL_SYSCONFDIR}/lfslam/" _unit "${_unit}")
string(REPLACE "/usr/share/doc/lfslam/" "${CMAKE_INSTALL_FULL_DOCDIR}/" _unit "${_unit}")
file(CONFIGURE OUTPUT ${PROJECT_BINARY_DIR}/deploy/lfslamd.service CONTENT "${_unit}" @ONLY)
# The Debian package (debian/, tools/package) has debhelper install the unit, the user, the udev
# rules and the copyright with the maintainer-script snippets they need; a plain install gets
# the files.
option(LFSLAM_DEBHELPER "debian/rules builds: leave unit, sysusers, udev, copyright to debhelper" OFF)
if(NOT LFSLAM_DEBHELPER)
  install(FILES ${PROJECT_BINARY_DIR}/deploy/lfslamd.service DESTINATION lib/systemd/system)
  install(FILES ${_deploy}/sysusers.d/lfslam.conf DESTINATION lib/sysusers.d)
  install(FILES ${_deploy}/udev/70-lfslam.rules DESTINATION lib/udev/rules.d)
endif()
# FULL_SYSCONFDIR is /etc for the prefix /usr (GNUInstallDirs), where ConfigurationDirectory= is.
install(FILES ${_deploy}/lfslamd.yaml DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/lfslam)
install(FILES ${PROJECT_SOURCE_DIR}/docs/deploy.md ${PROJECT_SOURCE_DIR}/docs/daemon.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
# The licences, as Debian keeps them (a DEP-5 copyright file; the texts are Debian's own).
if(NOT LFSLAM_DEBHELPER)
  install(FILES ${PROJECT_SOURCE_DIR}/debian/copyright DESTINATION ${CMAKE_INSTALL_DOCDIR})
endif()
