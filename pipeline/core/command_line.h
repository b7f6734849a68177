// SPDX-License-Identifier: GPL-3.0-or-later
// One command-line convention for every lfslam program (CLI11): `--opt value` and
// `--opt=value`, `--version` (versionLine()), `--help` ending with the program's exit codes, and
// a usage error printed as "PROGRAM: reason" with exit status 2.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace lfslam {

/// The exit status of a bad command line (and of a bad config, calibration or model).
constexpr int kExitUsage = 2;

/// An App for `program`: its description, --version, and `exit_codes` (lines "  N  meaning")
/// at the end of --help.
std::unique_ptr<CLI::App> makeCommandLine(const std::string& program,
                                          const std::string& description,
                                          const std::string& exit_codes);

/// Parses argv into `app`. Returns -1 to go on; otherwise the program should return the value:
/// 0 after --help or --version (printed), kExitUsage after a usage error (printed on stderr,
/// naming the option, with a pointer to --help).
int parseCommandLine(CLI::App& app, int argc, char** argv);

/// Validators whose messages name what was expected, as "--opt: expected ..., got 'x'".
/// A finite number >= 0.
CLI::Validator nonNegativeNumber();
/// A whole number >= 0.
CLI::Validator nonNegativeInteger();
/// A finite number > 0.
CLI::Validator positiveNumber();
/// A whole number > 0.
CLI::Validator positiveInteger();
/// One of `choices`: "expected a, b or c, got 'x'".
CLI::Validator oneOf(const std::vector<std::string>& choices);

/// An option `name` whose text is one of the keys of `choices`, parsed into `target` once.
template <class T>
CLI::Option* addChoice(CLI::App& app, const std::string& name, T& target,
                       const std::map<std::string, T>& choices, const std::string& description) {
  std::vector<std::string> keys;
  for (const auto& [key, value] : choices) keys.push_back(key);
  return app
      .add_option_function<std::string>(
          name, [&target, choices](const std::string& text) { target = choices.at(text); },
          description)
      ->check(oneOf(keys));
}

/// The key of `choices` whose value is `value` (the inverse of addChoice's parsing), "?" if none.
template <class T>
std::string choiceName(const std::map<std::string, T>& choices, T value) {
  for (const auto& [key, v] : choices)
    if (v == value) return key;
  return "?";
}

}  // namespace lfslam
