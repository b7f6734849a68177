# SPDX-License-Identifier: GPL-3.0-or-later
# cmake -DINPUT=x.cl -DOUTPUT=x_cl.h -DSYMBOL=kName -P embed_cl.cmake
# Writes a header with the OpenCL source as a raw string literal lfslam::kernels::SYMBOL.
file(READ "${INPUT}" source)
string(FIND "${source}" ")lfslam_cl\"" clash)
if(NOT clash EQUAL -1)
  message(FATAL_ERROR "${INPUT} contains the raw-string delimiter )lfslam_cl\"")
endif()
get_filename_component(name "${INPUT}" NAME)
file(WRITE "${OUTPUT}.tmp"
  "// Generated from ${name} by embed_cl.cmake; edit the .cl file instead.\n"
  "#pragma once\n\nnamespace lfslam::kernels {\n"
  "inline constexpr char ${SYMBOL}[] = R\"lfslam_cl(${source})lfslam_cl\";\n"
  "}  // namespace lfslam::kernels\n")
# Only touch OUTPUT when it changes, so dependants do not rebuild for nothing.
file(COPY_FILE "${OUTPUT}.tmp" "${OUTPUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUTPUT}.tmp")
