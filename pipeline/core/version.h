// SPDX-License-Identifier: GPL-3.0-or-later
// What every binary's --version prints, and lfslamd logs and puts in health.
#pragma once

#include <string>

namespace lfslam {

/// The project version (CMake's project(VERSION)).
const char* projectVersion();
/// `git describe --always --dirty --tags` of the build's checkout; "unknown" outside git.
const char* gitDescription();
/// "PROGRAM VERSION (git DESCRIPTION)", the --version line.
std::string versionLine(const std::string& program);

}  // namespace lfslam
