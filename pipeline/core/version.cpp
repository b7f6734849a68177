// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/core/version.h"

#include "lfslam_version.h"  // generated at build time (cmake/GitVersion.cmake)

namespace lfslam {

const char* projectVersion() { return LFSLAM_VERSION; }
const char* gitDescription() { return LFSLAM_GIT_DESCRIBE; }
std::string versionLine(const std::string& program) {
  return program + " " + projectVersion() + " (git " + gitDescription() + ")";
}

}  // namespace lfslam
