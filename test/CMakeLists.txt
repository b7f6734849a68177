# SPDX-License-Identifier: GPL-3.0-or-later
find_package(GTest REQUIRED)
include(GoogleTest)

# Every test has a TIMEOUT (a hang fails instead of holding CI for hours) and labels
# (docs/testing.md): `unit` for the GoogleTest programs, `system` for the end-to-end scripts that
# run the installed binaries, plus `netns` where a private network namespace is needed and
# `pypi` where a package from PyPI is. A GoogleTest case that calls GTEST_SKIP reports Skipped,
# not Passed: gtest_discover_tests gives every case SKIP_REGULAR_EXPRESSION "[  SKIPPED ]"
# (test/system/test_suite.py checks that it still does).

# Layout (docs/testing.md): the GoogleTest programs in the folders of the sources they test
# (pipeline/core/, drivers/aravis/, daemon/, ...), the end-to-end scripts that run the built
# programs in system/ (label system), shared helpers in support/, what they read in data/. The
# programs are built into this build folder's test/, whatever their source folder.

# lfslam_test(DIR/NAME [TIMEOUT SECONDS] LIBS...): one GoogleTest program DIR/NAME.cpp linked with
# LIBS, each of its cases a CTest test with TIMEOUT SECONDS (default 120: the slowest case under
# ASan takes about 55 s on the two-core machine, TSan about as long).
function(lfslam_test path)
  cmake_parse_arguments(PARSE_ARGV 1 ARG "" "TIMEOUT" "")
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  get_filename_component(name ${path} NAME)
  add_executable(${name} ${path}.cpp)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  target_link_libraries(${name} PRIVATE GTest::gtest_main ${ARG_UNPARSED_ARGUMENTS})
  target_compile_definitions(${name} PRIVATE
    LFSLAM_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    LFSLAM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES LABELS unit
    TIMEOUT ${ARG_TIMEOUT})
endfunction()

lfslam_test(pipeline/core/test_config_reader lfslam_core)
# The programs' argv convention (CLI11): --opt=value, --version, exit 2 naming the option.
lfslam_test(pipeline/core/test_command_line lfslam_command_line)
lfslam_test(pipeline/core/test_calibration lfslam_core)

lfslam_test(drivers/sim/test_simulator TIMEOUT 600 lfslam_sim)
lfslam_test(pipeline/dataset/test_dataset lfslam_sim lfslam_dataset)
# Inputs the fuzzers (fuzz/, docs/fuzzing.md) crashed a reader with, replayed after the fix.
lfslam_test(fuzz/test_fuzz_regressions lfslam_daemon lfslam_sim lfslam_dataset lfslam_segmentation_dnn)

# LCM types: C++ round trips and bus providers, and the Python modules against libbot's layouts.
lfslam_test(lcmtypes/test_lcmtypes lfslam_lcmtypes)
# lfslam.raw_snapshot_t (lcm.publish_raw, driver.kind replay): exact round trip, malformed input.
lfslam_test(daemon/test_raw_snapshot lfslam_daemon)
# The daemon's config: accepted values in their fields and units; its camera monitor.
lfslam_test(daemon/test_daemon_options lfslam_daemon)
lfslam_test(daemon/test_camera_monitor lfslam_daemon)
lfslam_test(daemon/test_latency_histogram lfslam_daemon)
lfslam_test(daemon/test_publish_queue lfslam_daemon)
lfslam_test(daemon/test_acquisition_trigger lfslam_daemon_engine)
# The camera drivers by driver.kind, behind CameraArray.
lfslam_test(daemon/test_camera_drivers lfslam_daemon_engine)
add_executable(lcm_sample_writer lcmtypes/lcm_sample_writer.cpp)
target_link_libraries(lcm_sample_writer PRIVATE lfslam_lcmtypes)
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME LcmTypes.PythonDecodesAndFingerprintsMatchLibbot
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_lcmtypes.py
          $<TARGET_FILE:lcm_sample_writer> ${LFSLAM_LCMTYPES_PYTHON})
set_tests_properties(LcmTypes.PythonDecodesAndFingerprintsMatchLibbot PROPERTIES LABELS system
  TIMEOUT 120)
lfslam_test(pipeline/refocus/test_refocus lfslam_refocus lfslam_sim)

# lfslamd end to end (bad configs, a run on the simulated array with the bus in a log file,
# systemd notifications to a socket the test owns, watchdog on stall, SIGTERM).
if(TARGET lfslamd)
  add_test(NAME Daemon.EndToEndOnTheSimulatedArray
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_daemon.py
            $<TARGET_FILE:lfslamd> ${LFSLAM_LCMTYPES_PYTHON})
  set_tests_properties(Daemon.EndToEndOnTheSimulatedArray PROPERTIES LABELS system TIMEOUT 300)
  # Record (lcm.publish_raw) and replay (driver.kind replay): the replay's outputs are the live
  # run's, byte for byte; bad recordings fail with file and reason; truncated logs are counted.
  add_test(NAME Daemon.RecordAndReplay
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_replay.py
            $<TARGET_FILE:lfslamd> $<TARGET_FILE:lfslam-sim> ${LFSLAM_LCMTYPES_PYTHON})
  set_tests_properties(Daemon.RecordAndReplay PROPERTIES LABELS system TIMEOUT 300)
  # tools/lfslam-report on a recorded run with drops: PNG size, figures against an independent
  # count of the log and its last health message, ATE against lfslam-eval's; bad logs exit 2,
  # truncated ones still report.
  add_test(NAME Report.RunReportFromRecording
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_report.py
            $<TARGET_FILE:lfslamd> $<TARGET_FILE:lfslam-eval> ${CMAKE_SOURCE_DIR}/tools
            ${LFSLAM_LCMTYPES_PYTHON})
  set_tests_properties(Report.RunReportFromRecording PROPERTIES LABELS system TIMEOUT 120)
  # lfslamd on five arv-fake-gv-camera-0.8 in a network namespace (tools/run-gige-fakes):
  # software trigger, free-running master, a killed and restarted camera, packet loss.
  add_test(NAME Daemon.GigEFakeCameras
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_daemon_gige.py
            ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR} ${LFSLAM_LCMTYPES_PYTHON})
  set_tests_properties(Daemon.GigEFakeCameras PROPERTIES LABELS "system;netns" TIMEOUT 300
    SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endif()

lfslam_test(pipeline/core/test_ring_buffer lfslam_core)
lfslam_test(drivers/test_synchronizer lfslam_drivers lfslam_fake)
# Frame id unwrapping, shared by the synchronizer and the Aravis driver's statistics.
lfslam_test(drivers/test_frame_id_counter lfslam_drivers)
lfslam_test(drivers/test_free_run_trigger lfslam_drivers)
lfslam_test(drivers/fake/test_fake_drivers lfslam_fake)
# The Aravis array over Aravis' in-process fake cameras (no network), through the synchronizer.
lfslam_test(drivers/aravis/test_aravis_array lfslam_aravis PkgConfig::ARAVIS)
# The GPIO trigger: the pulse scheduler on a virtual clock, the trigger thread over a fake line,
# libgpiod errors; the cases that need a /dev/gpiochip* skip without one.
lfslam_test(drivers/gpio/test_pulse_scheduler lfslam_gpio)
lfslam_test(drivers/gpio/test_gpio_trigger lfslam_gpio)

# OpenCL: the compute layer and the ELAS-style descriptors (CPU reference vs kernel).
lfslam_test(pipeline/compute/test_compute lfslam_compute)
lfslam_test(pipeline/depth/test_descriptors lfslam_depth opencv_imgcodecs)

# The light-field core (issue 4).
lfslam_test(pipeline/depth/test_array_geometry lfslam_depth)
lfslam_test(pipeline/depth/test_support_prior lfslam_depth)
lfslam_test(pipeline/depth/test_dense_matcher TIMEOUT 600 lfslam_depth)
lfslam_test(pipeline/depth/test_postprocess lfslam_depth)
lfslam_test(pipeline/refocus/test_see_through_refocus lfslam_refocus)
lfslam_test(pipeline/refocus/test_hole_fill lfslam_refocus)
lfslam_test(pipeline/frontend/test_frontend lfslam_frontend lfslam_sim)
lfslam_test(pipeline/frontend/test_mask_completion lfslam_frontend)
lfslam_test(pipeline/frontend/test_static_depth_memory lfslam_frontend lfslam_sim)
lfslam_test(pipeline/segmentation/test_fused_segmenter lfslam_segmentation_fused)
lfslam_test(pipeline/snapshot/test_snapshot_pipeline lfslam_snapshot_pipeline lfslam_sim)
lfslam_test(pipeline/tracking/test_tracker TIMEOUT 600 lfslam_tracking lfslam_sim)
# The back-end on synthetic data: pose-graph optimisation of a drifted loop, bundle adjustment.
lfslam_test(pipeline/tracking/test_tracker_backend lfslam_tracking)
# OpenCV contrib's RgbdOdometry, the evaluation's outside peer, on the static scene.
lfslam_test(pipeline/tracking/test_rgbd_odometry_peer lfslam_rgbd_peer lfslam_sim)
if(TARGET lfslam-track)
  add_test(NAME LfslamTrack.SimulatedDatasetToTrajectoryAndEvaluation
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_lfslam_track.py
            $<TARGET_FILE:lfslam-sim> $<TARGET_FILE:lfslam-track> $<TARGET_FILE:lfslam-eval>)
  set_tests_properties(LfslamTrack.SimulatedDatasetToTrajectoryAndEvaluation PROPERTIES
    LABELS system TIMEOUT 600)
endif()
lfslam_test(pipeline/segmentation/test_segmentation lfslam_segmenters)
lfslam_test(pipeline/segmentation/test_mask_file_segmenter lfslam_segmentation_mask_files lfslam_sim)
lfslam_test(pipeline/segmentation/test_dnn_segmenter TIMEOUT 600 lfslam_segmenters lfslam_sim opencv_imgcodecs)
lfslam_test(pipeline/core/test_pfm lfslam_core)

# Trajectory evaluation (docs/evaluation.md): exact cases, then lfslam-eval against evo (PyPI,
# tools/setup-evo; skips with 77 where PyPI cannot be reached).
lfslam_test(pipeline/evaluation/test_evaluation lfslam_evaluation)
add_test(NAME Evaluation.AgreesWithEvo
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_evaluation_evo.py
          $<TARGET_FILE:lfslam-eval> ${CMAKE_CURRENT_SOURCE_DIR}/data/evaluation)
set_tests_properties(Evaluation.AgreesWithEvo PROPERTIES LABELS "system;pypi" SKIP_RETURN_CODE 77
  TIMEOUT 600)

add_test(NAME Version.EveryBinarySaysIt
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_versions.py
          $<TARGET_FILE:lfslamd> $<TARGET_FILE:lfslam-sim> $<TARGET_FILE:lfslam-eval>
          $<TARGET_FILE:lfslam-track> $<TARGET_FILE:lfslam-cameras>
          $<$<TARGET_EXISTS:lfslam-refocus>:$<TARGET_FILE:lfslam-refocus>>
          $<TARGET_FILE:bench_frontend> $<TARGET_FILE:bench_tracker>
          $<TARGET_FILE:bench_segmentation> $<TARGET_FILE:bench_simulator>
          $<TARGET_FILE:bench_support_points> $<TARGET_FILE:bench_dense_matcher>
          $<TARGET_FILE:bench_refocus> $<$<TARGET_EXISTS:bench_hci>:$<TARGET_FILE:bench_hci>>)
set_tests_properties(Version.EveryBinarySaysIt PROPERTIES LABELS system TIMEOUT 60)
# The man pages made from the programs' --help (cmake/ManPages.cmake).
add_test(NAME ManPages.OnePerInstalledProgramFromItsHelp
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/system/test_man_pages.sh ${LFSLAM_MAN_DIR}
          $<TARGET_FILE:lfslamd> $<TARGET_FILE:lfslam-cameras> ${CMAKE_SOURCE_DIR})
set_tests_properties(ManPages.OnePerInstalledProgramFromItsHelp PROPERTIES LABELS system
  TIMEOUT 60 SKIP_RETURN_CODE 77)
add_test(NAME LfslamEval.JsonWhateverThePathsHold
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_lfslam_eval_json.py
          $<TARGET_FILE:lfslam-eval> ${CMAKE_CURRENT_SOURCE_DIR}/data/evaluation)
set_tests_properties(LfslamEval.JsonWhateverThePathsHold PROPERTIES LABELS system TIMEOUT 60)

# lfslam-refocus on the real HCI light field, and its user errors.
if(TARGET lfslam-refocus)
  add_test(NAME LfslamRefocus.RealLightFieldAndUserErrors
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_lfslam_refocus.py
            $<TARGET_FILE:lfslam-refocus> ${CMAKE_CURRENT_SOURCE_DIR}/data/hci_antinous_row4)
  set_tests_properties(LfslamRefocus.RealLightFieldAndUserErrors PROPERTIES LABELS system
    TIMEOUT 300)
endif()

# The ONNX segmentation model against MediaPipe's own runtime on fresh reference masks; needs
# PyPI once for tools/model/setup-reference and skips (77) where it cannot be reached.
if(TARGET test_dnn_segmenter)
  add_test(NAME SegmentationFidelity.MediapipeRuntime
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/system/test_segmentation_fidelity.sh
            $<TARGET_FILE:test_dnn_segmenter>)
  set_tests_properties(SegmentationFidelity.MediapipeRuntime PROPERTIES
    LABELS "system;pypi" SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()

# The install tree of this build (cmake/Install.cmake, docs/deploy.md): contents, unit verify and
# security score; the robot's package as tools/package makes it (debian/); then, a test of its
# own that skips (77) where root may not make a mount namespace, dpkg -i of that .deb into an
# overlay of /. Sanitizer builds do not ship.
if(NOT LFSLAM_SANITIZE AND TARGET lfslamd)
  set(_package_args ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR}
      ${CMAKE_INSTALL_PREFIX} ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_SYSCONFDIR}
      ${CMAKE_INSTALL_FULL_DATADIR} ${CMAKE_INSTALL_FULL_INCLUDEDIR} ${CMAKE_INSTALL_FULL_DOCDIR}
      ${LFSLAM_INSTALL_PYTHONDIR} ${CMAKE_CXX_COMPILER})
  add_test(NAME Package.InstallTreeAndUnit
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/system/test_package.sh tree ${_package_args})
  set_tests_properties(Package.InstallTreeAndUnit PROPERTIES LABELS system TIMEOUT 300)
  # tools/package: a Release build of the packaged programs in its own tree (minutes, on every
  # core), run alone so that it takes no CPU from the tests that time their threads.
  add_test(NAME Package.DebhelperPackage
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/system/test_package.sh deb ${_package_args})
  set_tests_properties(Package.DebhelperPackage PROPERTIES LABELS system TIMEOUT 2400
    FIXTURES_SETUP debian_package RUN_SERIAL TRUE)
  add_test(NAME Package.DpkgInstallIntoAnOverlay
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/system/test_package.sh install ${_package_args})
  set_tests_properties(Package.DpkgInstallIntoAnOverlay PROPERTIES LABELS system TIMEOUT 300
    FIXTURES_REQUIRED debian_package SKIP_RETURN_CODE 77)
endif()

# lfslam-spy (tools/spy, docs/spy.md): the image decoder on every pixel format and malformed
# messages without a display; then tools/lfslam-spy on a virtual screen in a network namespace,
# fed over udpm, its viewers' pixels checked in screenshots (skips, 77, without Xvfb, xwd, xdotool
# or a namespace).
if(TARGET lfslam_spy)
  add_test(NAME Spy.ImageDecoder
    COMMAND ${Java_JAVA_EXECUTABLE} -Djava.awt.headless=true -cp ${LFSLAM_SPY_TEST_CLASSPATH}
            lfslam.spy.DecoderCheck)
  set_tests_properties(Spy.ImageDecoder PROPERTIES LABELS unit TIMEOUT 60)
  # Then lfslamd on the simulated array on the same bus, its frame on screen against a subscriber's.
  set(_spy_lfslamd "")
  if(TARGET lfslamd)
    set(_spy_lfslamd $<TARGET_FILE:lfslamd>)
  endif()
  add_test(NAME Spy.ViewerShowsImagesOnScreen
    COMMAND ${CMAKE_COMMAND} -E env LFSLAM_SANITIZED=${LFSLAM_SANITIZE}
            ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/spy/test_spy.py
            ${CMAKE_SOURCE_DIR}/tools/lfslam-spy ${CMAKE_BINARY_DIR} ${LFSLAM_LCMTYPES_PYTHON}
            ${CMAKE_BINARY_DIR}/tools/spy/lfslam_spy_screen.png ${_spy_lfslamd})
  # Run alone: its count of the depth messages the spy received measures UDP reception, which
  # another test's load on the two cores can starve (a CI run lost 1 of 73 beside the others).
  set_tests_properties(Spy.ViewerShowsImagesOnScreen PROPERTIES LABELS "system;netns" TIMEOUT 300
    SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endif()

# The Aravis array against arv-fake-gv-camera-0.8 (real GVCP/GVSP on loopback), inside a private
# network namespace (test/support/run_in_netns.sh; skips, 77, where none can be made or the fake is
# missing): software trigger, packet loss, a killed camera and reconnect, silence. Each case is
# its own CTest test, run through the namespace wrapper (its CROSSCOMPILING_EMULATOR), so that a
# case that skips (a host that stalled on most triggers) says Skipped while the others pass.
add_executable(test_aravis_gige drivers/aravis/test_aravis_gige.cpp)
target_link_libraries(test_aravis_gige PRIVATE GTest::gtest_main lfslam_aravis PkgConfig::ARAVIS)
set_target_properties(test_aravis_gige PROPERTIES
  CROSSCOMPILING_EMULATOR "bash;${CMAKE_CURRENT_SOURCE_DIR}/support/run_in_netns.sh")
# (One label only: gtest_discover_tests cannot pass a list; netns tests are system tests.)
gtest_discover_tests(test_aravis_gige DISCOVERY_TIMEOUT 120 PROPERTIES LABELS netns TIMEOUT 180
  SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
# lfslam-cameras (list, features, set, profile, grab) against five GV fakes, in the namespace.
if(TARGET lfslam-cameras)
  add_test(NAME LfslamCameras.ListFeaturesSetProfileGrab
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/support/run_in_netns.sh ${Python3_EXECUTABLE}
            ${CMAKE_CURRENT_SOURCE_DIR}/system/test_lfslam_cameras.py $<TARGET_FILE:lfslam-cameras>)
  set_tests_properties(LfslamCameras.ListFeaturesSetProfileGrab PROPERTIES LABELS "system;netns"
    SKIP_RETURN_CODE 77 TIMEOUT 120 RUN_SERIAL TRUE)
endif()

# The suite's own rules (docs/testing.md): a TIMEOUT and a label on every test, GTEST_SKIP seen as
# Skipped; and the mutation list (tools/mutations.yaml) still applies to the sources.
add_test(NAME Suite.EveryTestHasATimeoutALabelAndHonestSkips
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_suite.py ${CMAKE_CTEST_COMMAND}
          ${CMAKE_BINARY_DIR})
set_tests_properties(Suite.EveryTestHasATimeoutALabelAndHonestSkips PROPERTIES LABELS unit
  TIMEOUT 120)
add_test(NAME Suite.IncludesGoDownTheLayers
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/system/test_layers.py ${CMAKE_SOURCE_DIR})
set_tests_properties(Suite.IncludesGoDownTheLayers PROPERTIES LABELS unit TIMEOUT 60)
add_test(NAME Suite.MutationListAppliesToTheSources
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/mutate --check)
set_tests_properties(Suite.MutationListAppliesToTheSources PROPERTIES LABELS unit TIMEOUT 60)
