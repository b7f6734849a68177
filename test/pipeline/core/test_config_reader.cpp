// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/core/config_reader.h"

#include <gtest/gtest.h>

namespace lfslam {
namespace {

// Expects `f` to throw ConfigError whose message contains every one of `parts`.
template <typename F>
void expectConfigError(F f, std::initializer_list<const char*> parts) {
  try {
    f();
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    for (const char* p : parts)
      EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

TEST(ConfigReader, ReadsTypedValuesAndKeepsDefaults) {
  ConfigReader cfg = ConfigReader::parse("a: 3\nb: 2.5\nc: yes\nd: text\nsub: {x: 7}\n", "t.yaml");
  int a = 0, missing = 42, x = 0;
  double b = 0;
  bool c = false;
  std::string d;
  cfg.read("a", a);
  cfg.read("b", b);
  cfg.read("c", c);
  cfg.read("d", d);
  cfg.read("missing", missing);
  cfg.child("sub").read("x", x);
  cfg.finish();
  EXPECT_EQ(a, 3);
  EXPECT_EQ(b, 2.5);
  EXPECT_TRUE(c);
  EXPECT_EQ(d, "text");
  EXPECT_EQ(missing, 42);
  EXPECT_EQ(x, 7);
}

TEST(ConfigReader, SetOverridesAndCreatesKeys) {
  ConfigReader cfg = ConfigReader::parse("a: 3\nsub: {x: 7, y: 1}\nlist: [1]\n", "t.yaml");
  cfg.set("a", "4");
  cfg.set("sub.x", "8");
  cfg.set("new.deep.key", "text");
  int a = 0, x = 0, y = 0;
  std::string text;
  std::vector<double> list;
  cfg.read("a", a);
  cfg.child("sub").read("x", x);
  cfg.child("sub").read("y", y);
  cfg.child("new").child("deep").read("key", text);
  cfg.readList("list", list);
  cfg.finish();
  EXPECT_EQ(a, 4);
  EXPECT_EQ(x, 8);
  EXPECT_EQ(y, 1) << "siblings are kept";
  EXPECT_EQ(text, "text");
  // A typo in an override is an unknown key like any other.
  ConfigReader typo = ConfigReader::parse("a: 3\n", "t.yaml");
  typo.set("b", "1");
  typo.read("a", a);
  expectConfigError([&] { typo.finish(); }, {"t.yaml", "b", "unknown key"});
  expectConfigError([&] { cfg.set("a.b", "1"); }, {"t.yaml", "--set a.b", "not a mapping"});
  expectConfigError([&] { cfg.set("a..b", "1"); }, {"empty key"});
  expectConfigError([&] { cfg.set("a", "[1, 2"); }, {"--set a", "not valid YAML"});
}

TEST(ConfigReader, RejectsUnknownKeysWithTheirPath) {
  ConfigReader cfg = ConfigReader::parse("a: 1\nsub:\n  x: 1\n  typo: 2\n", "t.yaml");
  int a = 0, x = 0;
  cfg.read("a", a);
  cfg.child("sub").read("x", x);
  expectConfigError([&] { cfg.finish(); }, {"t.yaml", "sub.typo", "unknown key"});
}

TEST(ConfigReader, RejectsUnknownKeysInListItems) {
  ConfigReader cfg = ConfigReader::parse("items:\n  - {v: 1}\n  - {v: 2, w: 3}\n", "t.yaml");
  for (ConfigReader& item : cfg.childList("items")) {
    int v = 0;
    item.read("v", v);
  }
  expectConfigError([&] { cfg.finish(); }, {"items[1].w", "unknown key"});
}

TEST(ConfigReader, RejectsAComplexKeyNamingTheLine) {
  ConfigReader cfg = ConfigReader::parse("a: 1\n? {x: 1}\n: 2\n", "t.yaml");
  int a = 0;
  cfg.read("a", a);
  expectConfigError([&] { cfg.finish(); },
                    {"t.yaml", "top level", "line 2", "a key must be a plain name"});
}

TEST(ConfigReader, RejectsWrongTypesAndRanges) {
  ConfigReader cfg =
      ConfigReader::parse("n: abc\nr: 12\nf: .nan\nlist: [1, 2]\nm: {k: 1}\n", "t.yaml");
  int n = 0, r = 0;
  double f = 0;
  std::vector<double> list;
  expectConfigError([&] { cfg.read("n", n); }, {"t.yaml: n", "expected an integer", "abc"});
  expectConfigError([&] { cfg.read("r", r, 0, 10); }, {"t.yaml: r", "[0, 10]", "12"});
  expectConfigError([&] { cfg.read("f", f); }, {"f", "finite"});
  expectConfigError([&] { cfg.readList("list", list, 3); }, {"list", "expected 3 numbers, got 2"});
  expectConfigError([&] { cfg.read("m", n); }, {"m", "expected an integer"});
  std::string choice = "x";
  ConfigReader c2 = ConfigReader::parse("mode: fast\n", "c.yaml");
  expectConfigError(
      [&] {
        c2.readChoice("mode", choice, {"slow", "exact"});
      },
      {"c.yaml: mode", "one of slow, exact", "fast"});
}

TEST(ConfigReader, RejectsBadDocuments) {
  expectConfigError([] { ConfigReader::parse("a: [1, 2\n", "bad.yaml"); },
                    {"bad.yaml", "not valid YAML"});
  expectConfigError([] { ConfigReader::parse("- 1\n- 2\n", "list.yaml"); },
                    {"list.yaml", "mapping"});
  expectConfigError([] { ConfigReader::loadFile("/nonexistent/x.yaml"); },
                    {"/nonexistent/x.yaml", "cannot open"});
  // An empty document is an empty mapping: every default applies.
  EXPECT_NO_THROW(ConfigReader::parse("", "empty.yaml").finish());
}

TEST(ConfigReader, ReadsRows) {
  ConfigReader cfg = ConfigReader::parse(
      "pts: [[1, 2], [3, 4]]\nbad: [[1, 2], [3]]\nlong: [[1, 2], [3, 4, 5]]\n", "t.yaml");
  std::vector<std::vector<double>> pts;
  cfg.readRows("pts", pts, 2);
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_EQ(pts[1][0], 3);
  expectConfigError([&] { cfg.readRows("bad", pts, 2); },
                    {"bad[1]", "expected a list of 2 numbers"});
  expectConfigError([&] { cfg.readRows("long", pts, 2); },  // a third number is not ignored
                    {"long[1]", "expected a list of 2 numbers"});
}

}  // namespace
}  // namespace lfslam
