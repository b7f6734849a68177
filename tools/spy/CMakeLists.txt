# SPDX-License-Identifier: GPL-3.0-or-later
# lfslam-spy's lcm-spy plugin (docs/spy.md): lfslam-spy.jar, built against lcm.jar and the
# generated types' jar (lcmtypes/CMakeLists.txt), and its tests.
find_package(Java 11 COMPONENTS Development Runtime REQUIRED)
find_file(LCM_JAR lcm.jar PATHS /usr/share/java REQUIRED)

set(_src ${CMAKE_CURRENT_SOURCE_DIR}/src/lfslam/spy)
set(_plugin_java ${_src}/ImageDecoder.java ${_src}/ImagePlugin.java ${_src}/ImageViewer.java
    ${_src}/Main.java)
set(_test_java ${CMAKE_CURRENT_SOURCE_DIR}/test/lfslam/spy/DecoderCheck.java)
set(_cp ${LCM_JAR}:${LFSLAM_LCMTYPES_JAR})
set(LFSLAM_SPY_JAR ${CMAKE_CURRENT_BINARY_DIR}/lfslam-spy.jar CACHE INTERNAL "lcm-spy image plugin")

add_custom_command(
  OUTPUT ${LFSLAM_SPY_JAR}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${CMAKE_CURRENT_BINARY_DIR}/classes
  COMMAND ${Java_JAVAC_EXECUTABLE} -Xlint:all --release 11 -cp ${_cp}
          -d ${CMAKE_CURRENT_BINARY_DIR}/classes ${_plugin_java}
  COMMAND ${Java_JAR_EXECUTABLE} cf ${LFSLAM_SPY_JAR} -C ${CMAKE_CURRENT_BINARY_DIR}/classes .
  DEPENDS ${_plugin_java} lfslam_lcmtypes_gen ${LFSLAM_LCMTYPES_JAR}
  COMMENT "javac + jar: lfslam-spy.jar (lcm-spy image viewer)"
  VERBATIM)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/lfslam-spy-tests.jar
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${CMAKE_CURRENT_BINARY_DIR}/test-classes
  COMMAND ${Java_JAVAC_EXECUTABLE} -Xlint:all --release 11 -cp ${_cp}:${LFSLAM_SPY_JAR}
          -d ${CMAKE_CURRENT_BINARY_DIR}/test-classes ${_test_java}
  COMMAND ${Java_JAR_EXECUTABLE} cf ${CMAKE_CURRENT_BINARY_DIR}/lfslam-spy-tests.jar
          -C ${CMAKE_CURRENT_BINARY_DIR}/test-classes .
  DEPENDS ${_test_java} ${LFSLAM_SPY_JAR}
  COMMENT "javac + jar: lfslam-spy-tests.jar"
  VERBATIM)
set(_jars ${LFSLAM_SPY_JAR})
if(LFSLAM_BUILD_TESTS)
  list(APPEND _jars ${CMAKE_CURRENT_BINARY_DIR}/lfslam-spy-tests.jar)
endif()
add_custom_target(lfslam_spy ALL DEPENDS ${_jars})

# The tests are registered in test/CMakeLists.txt (add_test here would come before enable_testing).
set(LFSLAM_SPY_TEST_CLASSPATH ${CMAKE_CURRENT_BINARY_DIR}/lfslam-spy-tests.jar:${LFSLAM_SPY_JAR}:${_cp}
    CACHE INTERNAL "")
