# SPDX-License-Identifier: GPL-3.0-or-later
# libFuzzer targets for the readers of untrusted input (docs/fuzzing.md; tools/fuzz runs them).
# Clang only. tools/fuzz configures the whole build with -DLFSLAM_SANITIZE=address,undefined and
# CMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link so that the readers' code is instrumented as well.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "LFSLAM_FUZZ needs clang (libFuzzer): configure with CXX=clang++")
endif()
if(NOT CMAKE_CXX_FLAGS MATCHES "fuzzer-no-link")
  message(WARNING "LFSLAM_FUZZ: without CMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link the readers are "
                  "not instrumented and the fuzzers see only their own coverage (use tools/fuzz)")
endif()

# Each target links only its reader's library, so that fuzzing one builds no more than it needs.
set(fuzz_config_libs lfslam_daemon lfslam_sim)
set(fuzz_calibration_libs lfslam_core)
set(fuzz_pfm_libs lfslam_core)
set(fuzz_model_libs lfslam_segmentation_dnn)
set(fuzz_dataset_text_libs lfslam_dataset)
set(fuzz_raw_snapshot_libs lfslam_daemon)
foreach(target config calibration pfm model dataset_text raw_snapshot)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  # fuzz_entry.h (shared by all) includes the raw-snapshot reader and so its generated LCM type.
  target_link_libraries(fuzz_${target} PRIVATE ${fuzz_${target}_libs} lfslam_lcmtypes)
endforeach()
