// SPDX-License-Identifier: GPL-3.0-or-later
// The programs' shared command-line convention (pipeline/core/command_line.h).
#include "pipeline/core/command_line.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "pipeline/core/version.h"

namespace lfslam {
namespace {

enum class Colour { kRed, kGreen };

struct Parsed {
  int status = -1;
  std::string out, err;
};

// A small program: --count N (>= 0), --rate X (> 0), --colour red|green, --name TEXT.
struct Program {
  std::unique_ptr<CLI::App> app =
      makeCommandLine("prog", "A test program.", "  0  done\n  2  usage\n");
  int count = 7;
  double rate = 1;
  Colour colour = Colour::kRed;
  std::string name;
  Program() {
    app->add_option("--count", count)->check(nonNegativeInteger());
    app->add_option("--rate", rate)->check(positiveNumber());
    addChoice(*app, "--colour", colour,
              std::map<std::string, Colour>{{"red", Colour::kRed}, {"green", Colour::kGreen}},
              "a colour");
    app->add_option("--name", name);
  }
  Parsed parse(std::vector<std::string> args) {
    args.insert(args.begin(), "prog");
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    testing::internal::CaptureStdout();
    testing::internal::CaptureStderr();
    Parsed p;
    p.status = parseCommandLine(*app, static_cast<int>(argv.size()), argv.data());
    p.out = testing::internal::GetCapturedStdout();
    p.err = testing::internal::GetCapturedStderr();
    return p;
  }
};

TEST(CommandLine, TakesBothSpellingsOfAValue) {
  Program p;
  const Parsed r = p.parse({"--count=3", "--rate", "2.5", "--colour=green", "--name", "x y"});
  EXPECT_EQ(r.status, -1) << r.err;
  EXPECT_EQ(p.count, 3);
  EXPECT_DOUBLE_EQ(p.rate, 2.5);
  EXPECT_EQ(p.colour, Colour::kGreen);
  EXPECT_EQ(p.name, "x y");
  EXPECT_EQ(r.err, "");
}

TEST(CommandLine, ChoiceNameIsTheInverseOfTheParsing) {
  const std::map<std::string, Colour> colours = {{"red", Colour::kRed}, {"green", Colour::kGreen}};
  for (const auto& [name, colour] : colours) EXPECT_EQ(choiceName(colours, colour), name);
  EXPECT_EQ(choiceName(std::map<std::string, Colour>{{"red", Colour::kRed}}, Colour::kGreen), "?");
}

TEST(CommandLine, VersionAndHelpExitZeroOnStdout) {
  Program version;
  const Parsed v = version.parse({"--version"});
  EXPECT_EQ(v.status, 0);
  EXPECT_EQ(v.out, versionLine("prog") + "\n");
  Program help;
  const Parsed h = help.parse({"--help"});
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("A test program."), std::string::npos);
  EXPECT_NE(h.out.find("Exit status:\n  0  done\n  2  usage"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find("--colour"), std::string::npos);
}

TEST(CommandLine, UsageErrorsExitTwoNamingTheOptionAndTheValue) {
  const std::pair<std::vector<std::string>, std::string> cases[] = {
      {{"--bogus"}, "prog: The following argument was not expected: --bogus"},
      {{"--count", "7x"}, "prog: --count: expected a whole number >= 0, got '7x'"},
      {{"--count=-1"}, "prog: --count: expected a whole number >= 0, got '-1'"},
      {{"--count", "2.5"}, "prog: --count: expected a whole number >= 0, got '2.5'"},
      {{"--rate", "0"}, "prog: --rate: expected a number > 0, got '0'"},
      {{"--rate", "inf"}, "prog: --rate: expected a number > 0, got 'inf'"},
      {{"--colour", "blue"}, "prog: --colour: expected green or red, got 'blue'"},
      {{"--name"}, "prog: --name"},
  };
  for (const auto& [args, message] : cases) {
    Program p;
    const Parsed r = p.parse(args);
    EXPECT_EQ(r.status, kExitUsage) << args[0];
    EXPECT_EQ(r.err.rfind(message, 0), 0u) << r.err;
    EXPECT_NE(r.err.find("prog --help"), std::string::npos) << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_EQ(p.count, 7) << "a refused value is not stored";
  }
}

TEST(CommandLine, AnUnknownOptionIsNamedBeforeAMissingRequiredOne) {
  Program p;
  std::string out;
  p.app->add_option("--out", out)->required();
  const Parsed r = p.parse({"--outt", "x"});
  EXPECT_EQ(r.status, kExitUsage);
  EXPECT_EQ(r.err.rfind("prog: The following arguments were not expected: --outt x", 0), 0u)
      << r.err;
  Program q;
  q.app->add_option("--out", out)->required();
  const Parsed missing = q.parse({});
  EXPECT_EQ(missing.err.rfind("prog: --out is required", 0), 0u) << missing.err;
}

TEST(CommandLine, OneOfListsTheChoices) {
  std::string one = "a", two = "b", three = "x";
  EXPECT_EQ(oneOf({"a"})(one), "");
  EXPECT_EQ(oneOf({"a", "b"})(two), "");
  EXPECT_EQ(oneOf({"a", "b", "c"})(three), "expected a, b or c, got 'x'");
}

TEST(CommandLine, PositiveIntegerRefusesZeroAndFractions) {
  for (std::string bad : {"0", "-3", "1.5", "", "3 ", "1e30"})
    EXPECT_NE(positiveInteger()(bad), "") << bad;
  std::string good = "12";
  EXPECT_EQ(positiveInteger()(good), "");
}

}  // namespace
}  // namespace lfslam
