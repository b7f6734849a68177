// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/core/command_line.h"

#include <cmath>
#include <iostream>

#include "pipeline/core/version.h"

namespace lfslam {

std::unique_ptr<CLI::App> makeCommandLine(const std::string& program,
                                          const std::string& description,
                                          const std::string& exit_codes) {
  auto app = std::make_unique<CLI::App>(description, program);
  app->set_version_flag("--version", versionLine(program), "print the version and exit");
  app->footer("Exit status:\n" + exit_codes);
  return app;
}

int parseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return -1;
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::cout << app.help("", CLI::AppFormatMode::All);
    return 0;
  } catch (const CLI::CallForVersion&) {
    std::cout << versionLine(app.get_name()) << "\n";
    return 0;
  } catch (const CLI::ParseError& e) {
    // An unknown option explains a missing required one ("--outt x"): it is named first.
    const std::vector<std::string> unknown = app.remaining(true);
    const std::string why =
        unknown.empty() || dynamic_cast<const CLI::ExtrasError*>(&e) != nullptr
            ? e.what()
            : (unknown.size() == 1 ? "The following argument was not expected: "
                                   : "The following arguments were not expected: ") +
                  CLI::detail::join(unknown, " ");
    std::cerr << app.get_name() << ": " << why << "\nRun " << app.get_name()
              << " --help for the options.\n";
    return kExitUsage;
  }
}

namespace {

// The number `text` holds, whole (no trailing text); false when it is not one.
bool parseNumber(const std::string& text, double& v) {
  size_t used = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    return false;
  }
  return used == text.size() && std::isfinite(v);
}

}  // namespace

namespace {

// A number that `accept` takes, whole numbers only when `integer`; else "expected <what>".
CLI::Validator numberCheck(const std::string& what, const std::string& name, bool integer,
                           bool (*accept)(double)) {
  return CLI::Validator(
      [what, integer, accept](std::string& text) -> std::string {
        double v = 0;
        if (parseNumber(text, v) && accept(v) && (!integer || (v == std::floor(v) && v < 9.2e18)))
          return "";
        return "expected " + what + ", got '" + text + "'";
      },
      name);
}

bool atLeastZero(double v) { return v >= 0; }
bool aboveZero(double v) { return v > 0; }

}  // namespace

CLI::Validator nonNegativeNumber() {
  return numberCheck("a number >= 0", "NUMBER>=0", false, atLeastZero);
}
CLI::Validator nonNegativeInteger() {
  return numberCheck("a whole number >= 0", "INT>=0", true, atLeastZero);
}
CLI::Validator positiveInteger() {
  return numberCheck("a whole number > 0", "INT>0", true, aboveZero);
}
CLI::Validator positiveNumber() {
  return numberCheck("a number > 0", "NUMBER>0", false, aboveZero);
}

CLI::Validator oneOf(const std::vector<std::string>& choices) {
  std::string list;
  for (size_t i = 0; i < choices.size(); ++i)
    list += (i == 0 ? "" : i + 1 == choices.size() ? " or " : ", ") + choices[i];
  return CLI::Validator(
      [choices, list](std::string& text) -> std::string {
        for (const std::string& c : choices)
          if (text == c) return "";
        return "expected " + list + ", got '" + text + "'";
      },
      "{" + CLI::detail::join(choices, ",") + "}");
}

}  // namespace lfslam
