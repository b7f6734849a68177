# SPDX-License-Identifier: GPL-3.0-or-later
# Man pages of the installed programs, made at build time by help2man from each program's own
# --help and --version (one source: the text the program prints), with the sections --help
# does not have (DESCRIPTION, SIGNALS, ENVIRONMENT, FILES, ...) from deploy/man/NAME.h2m.
# Compressed as Debian policy wants them; installed to share/man/man1 and man8.
find_program(HELP2MAN help2man)
if(NOT HELP2MAN)
  message(FATAL_ERROR "help2man not found: the man pages are made with it "
                      "(apt install help2man; tools/setup installs it)")
endif()
find_program(GZIP gzip REQUIRED)
set(LFSLAM_MAN_DIR ${CMAKE_BINARY_DIR}/man)
file(MAKE_DIRECTORY ${LFSLAM_MAN_DIR})
set(_man_pages "")

# lfslam_man_page(NAME SECTION "one-line description" PROGRAM P [VERSION_STRING V] [DEPENDS T...]):
# help2man runs P --help, and P --version unless VERSION_STRING (scripts without one) is given.
function(lfslam_man_page name section summary)
  cmake_parse_arguments(PARSE_ARGV 3 ARG "" "PROGRAM;VERSION_STRING" "DEPENDS")
  set(include ${PROJECT_SOURCE_DIR}/deploy/man/${name}.h2m)
  set(page ${LFSLAM_MAN_DIR}/${name}.${section})
  set(version_args "")
  if(ARG_VERSION_STRING)
    set(version_args --version-string=${ARG_VERSION_STRING})
  endif()
  add_custom_command(OUTPUT ${page}.gz
    COMMAND ${HELP2MAN} --no-info --section=${section} --name=${summary} --include=${include}
            ${version_args} --output=${page} ${ARG_PROGRAM}
    # The programs' --help ends in an "Exit status:" paragraph: it becomes the EXIT STATUS
    # section (the paragraph's end is the page's DESCRIPTION end).
    COMMAND sed -i "s/^\\.SS \"Exit status:\"$/.SH \"EXIT STATUS\"/" ${page}
    COMMAND ${GZIP} -9nf ${page}
    DEPENDS ${include} ${ARG_DEPENDS}
    COMMENT "man page ${name}(${section})" VERBATIM)
  set(_man_pages ${_man_pages} ${page}.gz PARENT_SCOPE)
  install(FILES ${page}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section})
endfunction()

lfslam_man_page(lfslamd 8 "light-field SLAM front-end daemon: see-through images, depth and poses on LCM"
  PROGRAM $<TARGET_FILE:lfslamd> DEPENDS lfslamd)
lfslam_man_page(lfslam-cameras 1 "list, configure and test-grab lfslamd's cameras over Aravis"
  PROGRAM $<TARGET_FILE:lfslam-cameras> DEPENDS lfslam-cameras)
if(TARGET lfslam-refocus)
  lfslam_man_page(lfslam-refocus 1 "depth and see-through refocus of one light-field snapshot"
    PROGRAM $<TARGET_FILE:lfslam-refocus> DEPENDS lfslam-refocus)
endif()
lfslam_man_page(lfslam-report 1 "a run report (PNG, JSON) from an LCM log of lfslamd"
  PROGRAM ${PROJECT_SOURCE_DIR}/tools/lfslam-report VERSION_STRING ${PROJECT_VERSION}
  DEPENDS ${PROJECT_SOURCE_DIR}/tools/lfslam-report)
lfslam_man_page(lfslam-spy 1 "lcm-spy with lfslam's message types and image viewer"
  PROGRAM ${PROJECT_SOURCE_DIR}/tools/lfslam-spy VERSION_STRING ${PROJECT_VERSION}
  DEPENDS ${PROJECT_SOURCE_DIR}/tools/lfslam-spy)
add_custom_target(man_pages ALL DEPENDS ${_man_pages})
