# SPDX-License-Identifier: GPL-3.0-or-later
# LCM message types: lcm-gen makes header-only C++ (target lfslam_lcmtypes), a jar for lcm-spy
# (lfslam-lcmtypes.jar) and Python modules (build/lcmtypes/python), all from the .lcm files here.
# The Python modules live under one top-level package of ours, lfslam_lcmtypes (lfslam_lcmtypes.
# bot_core.image_t): a top-level bot_core would clash with libbot's own. The prefix does not
# enter the fingerprints (test_lcmtypes.py checks them against libbot's).
find_program(LCM_GEN lcm-gen REQUIRED)
find_package(Java 11 COMPONENTS Development REQUIRED)
find_file(LCM_JAR lcm.jar PATHS /usr/share/java REQUIRED)

file(GLOB LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(gen ${CMAKE_CURRENT_BINARY_DIR})
set(cpp_out "")
set(java_out "")
set(py_out "")
foreach(f ${LCM_FILES})
  # bot_core_image_t.lcm -> package bot_core, type image_t
  get_filename_component(stem ${f} NAME_WE)
  string(REGEX MATCH "^(bot_core|lfslam)_(.*)$" _ ${stem})
  list(APPEND cpp_out ${gen}/cpp/${CMAKE_MATCH_1}/${CMAKE_MATCH_2}.hpp)
  list(APPEND java_out ${gen}/java/${CMAKE_MATCH_1}/${CMAKE_MATCH_2}.java)
  list(APPEND py_out ${gen}/python/lfslam_lcmtypes/${CMAKE_MATCH_1}/${CMAKE_MATCH_2}.py)
endforeach()

add_custom_command(
  OUTPUT ${cpp_out} ${java_out} ${py_out}
  COMMAND ${LCM_GEN} -x --cpp-hpath ${gen}/cpp ${LCM_FILES}
  COMMAND ${LCM_GEN} -j --jpath ${gen}/java ${LCM_FILES}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${gen}/python
  COMMAND ${LCM_GEN} -p --package-prefix lfslam_lcmtypes --ppath ${gen}/python ${LCM_FILES}
  DEPENDS ${LCM_FILES}
  COMMENT "lcm-gen: C++, Java and Python LCM types"
  VERBATIM)

add_custom_command(
  OUTPUT ${gen}/lfslam-lcmtypes.jar
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${gen}/classes
  COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -source 11 -target 11 -cp ${LCM_JAR} -d ${gen}/classes ${java_out}
  COMMAND ${Java_JAR_EXECUTABLE} cf ${gen}/lfslam-lcmtypes.jar -C ${gen}/classes .
  DEPENDS ${java_out}
  COMMENT "javac + jar: lfslam-lcmtypes.jar for lcm-spy"
  VERBATIM)

add_custom_target(lfslam_lcmtypes_gen ALL DEPENDS ${cpp_out} ${py_out} ${gen}/lfslam-lcmtypes.jar)

add_library(lfslam_lcmtypes INTERFACE)
add_dependencies(lfslam_lcmtypes lfslam_lcmtypes_gen)
# SYSTEM: lcm-gen 1.3.1 output trips -Wpedantic, and it is not ours to fix.
target_include_directories(lfslam_lcmtypes SYSTEM INTERFACE ${gen}/cpp)
target_link_libraries(lfslam_lcmtypes INTERFACE PkgConfig::LCM)

set(LFSLAM_LCMTYPES_PYTHON ${gen}/python CACHE INTERNAL "Generated Python LCM modules")
set(LFSLAM_LCMTYPES_JAR ${gen}/lfslam-lcmtypes.jar CACHE INTERNAL "Generated Java LCM types")
