// The YAML schema helper: typed getters, ranges, unknown keys, and one-line errors
// naming FILE:LINE: KEY.PATH.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "delta/config/yaml.hpp"

using delta::config::ConfigError;
using delta::config::Node;
using delta::config::parse_string;
using delta::config::Range;

namespace {

// Runs f, expects a ConfigError, returns it.
template <class F>
ConfigError expect_error(F&& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    return e;
  }
  ADD_FAILURE() << "no ConfigError thrown";
  return ConfigError("", 0, "", "");
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

const char* kBlock =
    "robot:\n"               // 1
    "  geometry:\n"          // 2
    "    l_a: 0.35\n"        // 3
    "    theta_deg: [0, 120, 240]\n"  // 4
    "    name: left\n"       // 5
    "  flags:\n"             // 6
    "    enabled: true\n"    // 7
    "    count: 4\n"         // 8
    "    mode: cst\n"        // 9
    "    quoted: \"0.5\"\n"  // 10
    "    bad: .nan\n"        // 11
    "    empty:\n"           // 12
    "    list:\n"            // 13
    "      - 1\n"            // 14
    "      - 2\n";           // 15

enum class Mode { Csp, Csv, Cst };

}  // namespace

TEST(ConfigYaml, TypedGettersBlockStyle) {
  const Node root = parse_string(kBlock, "t.yaml");
  const Node g = root.map("robot").map("geometry");
  EXPECT_EQ(g.path(), "robot.geometry");
  EXPECT_DOUBLE_EQ(g.get<double>("l_a"), 0.35);
  const auto th = g.get_array<double, 3>("theta_deg");
  EXPECT_DOUBLE_EQ(th[1], 120.0);
  EXPECT_EQ(g.get<std::string>("name"), "left");
  const Node f = root.map("robot").map("flags");
  EXPECT_TRUE(f.get<bool>("enabled"));
  EXPECT_EQ(f.get<int>("count", Range::between(1, 8)), 4);
  EXPECT_EQ(f.get_enum<Mode>("mode", {{"csp", Mode::Csp}, {"csv", Mode::Csv}, {"cst", Mode::Cst}}),
            Mode::Cst);
  EXPECT_EQ(f.get_or<int>("absent", 7), 7);
  EXPECT_EQ(f.get_or<int>("empty", 9), 9);  // an empty value counts as absent
  EXPECT_FALSE(f.get_opt<double>("absent").has_value());
  const auto v = f.at("list").as_vector<int>();
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[1], 2);
}

TEST(ConfigYaml, FlowStyleIsTheSame) {
  const Node root = parse_string(
      "robot: {geometry: {l_a: 0.35, theta_deg: [0, 120, 240]},\n"
      "        gravity: 9.81}\n",
      "f.yaml");
  EXPECT_DOUBLE_EQ(root.map("robot").map("geometry").get<double>("l_a"), 0.35);
  EXPECT_DOUBLE_EQ(root.map("robot").get<double>("gravity"), 9.81);
  EXPECT_EQ(root.map("robot").line_of("gravity"), 2);
  const auto e = expect_error([&] { root.map("robot").map("geometry").get<int>("l_a"); });
  EXPECT_EQ(std::string(e.what()),
            "f.yaml:1: robot.geometry.l_a: got a number 0.35 (expected an integer)");
}

TEST(ConfigYaml, MissingKeyNamesPathAndParentLine) {
  const Node root = parse_string(kBlock, "t.yaml");
  const auto e = expect_error([&] { root.map("robot").map("geometry").get<double>("l_b"); });
  EXPECT_EQ(e.key(), "robot.geometry.l_b");
  EXPECT_EQ(e.line(), 3);  // the mapping starts at its first key
  EXPECT_TRUE(contains(e.what(), "t.yaml:3: robot.geometry.l_b: missing key")) << e.what();
}

TEST(ConfigYaml, EmptyValueIsMissingForRequired) {
  const Node root = parse_string(kBlock, "t.yaml");
  const auto e = expect_error([&] { root.map("robot").map("flags").get<int>("empty"); });
  EXPECT_EQ(std::string(e.what()), "t.yaml:12: robot.flags.empty: empty value");
}

TEST(ConfigYaml, WrongTypesAreNamed) {
  const Node root = parse_string(kBlock, "t.yaml");
  const Node f = root.map("robot").map("flags");
  auto e = expect_error([&] { f.get<double>("quoted"); });
  EXPECT_EQ(std::string(e.what()),
            "t.yaml:10: robot.flags.quoted: got a string '0.5' (expected a number)");
  e = expect_error([&] { f.get<double>("mode"); });
  EXPECT_EQ(e.line(), 9);
  EXPECT_TRUE(contains(e.what(), "got a string 'cst' (expected a number)")) << e.what();
  e = expect_error([&] { f.get<bool>("count"); });
  EXPECT_TRUE(contains(e.what(), "robot.flags.count: got a number 4 (expected true or false)"));
  e = expect_error([&] { f.get<double>("list"); });
  EXPECT_TRUE(contains(e.what(), "got a sequence (expected a number)")) << e.what();
  e = expect_error([&] { root.map("robot").map("geometry").map("l_a"); });
  EXPECT_TRUE(contains(e.what(), "robot.geometry.l_a: got a number 0.35 (expected a mapping)"));
  e = expect_error([&] { f.get_array<int, 3>("list"); });
  EXPECT_TRUE(contains(e.what(), "expected a sequence of 3 values")) << e.what();
}

TEST(ConfigYaml, NonFiniteNumbersRefused) {
  const Node root = parse_string(kBlock, "t.yaml");
  const auto e = expect_error([&] { root.map("robot").map("flags").get<double>("bad"); });
  EXPECT_EQ(std::string(e.what()),
            "t.yaml:11: robot.flags.bad: got a non-finite number .nan (expected a finite number)");
  const Node r2 = parse_string("a: .inf\nb: nan\nc: 1e400\n", "n.yaml");
  EXPECT_THROW(r2.get<double>("a"), ConfigError);
  EXPECT_THROW(r2.get<double>("b"), ConfigError);
  EXPECT_THROW(r2.get<double>("c"), ConfigError);  // overflows to inf
}

TEST(ConfigYaml, RangesAndEnums) {
  const Node root = parse_string("a: -1\nb: 0\nm: cxx\nc: 3000000000\n", "r.yaml");
  auto e = expect_error([&] { root.get<double>("a", Range::positive()); });
  EXPECT_EQ(std::string(e.what()), "r.yaml:1: a: -1 out of range (expected > 0)");
  e = expect_error([&] { root.get<double>("b", Range::positive()); });
  EXPECT_TRUE(contains(e.what(), "expected > 0"));
  EXPECT_DOUBLE_EQ(root.get<double>("b", Range::non_negative()), 0.0);
  e = expect_error([&] { root.get<int>("a", Range::between(0, 3)); });
  EXPECT_TRUE(contains(e.what(), "(expected in [0, 3])")) << e.what();
  e = expect_error([&] { root.get<int>("c"); });
  EXPECT_TRUE(contains(e.what(), "expected a 32-bit integer")) << e.what();
  e = expect_error(
      [&] { root.get_enum<Mode>("m", {{"csp", Mode::Csp}, {"cst", Mode::Cst}}); });
  EXPECT_EQ(std::string(e.what()), "r.yaml:3: m: unknown value 'cxx' (expected one of: csp cst)");
  e = expect_error([&] { root.get_array<double, 2>("a"); });
  EXPECT_TRUE(contains(e.what(), "expected a sequence of 2 values"));
}

TEST(ConfigYaml, ArrayElementErrorsNameIndexAndLine) {
  const Node root = parse_string("v:\n  - 1.0\n  - x\n  - 3\n", "s.yaml");
  const auto e = expect_error([&] { root.get_array<double, 3>("v"); });
  EXPECT_EQ(std::string(e.what()), "s.yaml:3: v[1]: got a string 'x' (expected a number)");
  EXPECT_EQ(root.line_of("v[2]"), 4);
}

TEST(ConfigYaml, UnknownAndDuplicateKeysRefused) {
  const Node root = parse_string("sec:\n  a: 1\n  bb: 2\n  a: 3\n", "u.yaml");
  const Node s = root.map("sec");
  auto e = expect_error([&] { s.only_keys({"a", "b"}); });
  EXPECT_EQ(std::string(e.what()), "u.yaml:3: sec.bb: unknown key (expected one of: a b)");
  e = expect_error([&] { s.only_keys({"a", "bb"}); });
  EXPECT_EQ(std::string(e.what()), "u.yaml:4: sec.a: duplicate key");
  EXPECT_NO_THROW(parse_string("x: {a: 1}\n", "ok.yaml").map("x").only_keys({"a", "b"}));
}

TEST(ConfigYaml, MalformedYamlGivesLineAndColumn) {
  const auto e = expect_error([] { parse_string("a: 1\nb: [1, 2\nc: 3\n", "m.yaml"); });
  const std::string w = e.what();
  EXPECT_EQ(w.rfind("m.yaml:", 0), 0u) << w;
  EXPECT_TRUE(contains(w, "malformed YAML")) << w;
  EXPECT_GT(e.line(), 1);
  // "m.yaml:L:C: ..." with a column
  const auto first = w.find(':'), second = w.find(':', first + 1), third = w.find(':', second + 1);
  ASSERT_NE(third, std::string::npos);
  EXPECT_NO_THROW((void)std::stoi(w.substr(second + 1, third - second - 1))) << w;
}

TEST(ConfigYaml, RootMustBeAMapping) {
  auto e = expect_error([] { parse_string("", "e.yaml"); });
  EXPECT_TRUE(contains(e.what(), "e.yaml:1: (root): empty document")) << e.what();
  e = expect_error([] { parse_string("- 1\n- 2\n", "q.yaml"); });
  EXPECT_TRUE(contains(e.what(), "expected a mapping")) << e.what();
}

TEST(ConfigYaml, FileErrors) {
  auto e = expect_error([] { delta::config::load_file("/nonexistent/dir/x.yaml"); });
  EXPECT_EQ(std::string(e.what()), "/nonexistent/dir/x.yaml: cannot read: No such file or directory");
  const auto dir = std::filesystem::temp_directory_path();
  e = expect_error([&] { delta::config::load_file(dir.string()); });
  EXPECT_TRUE(contains(e.what(), "is a directory"));
  const auto p = dir / ("delta_yaml_test_" + std::to_string(::getpid()) + ".yaml");
  {
    std::ofstream o(p);
    o << "k: {x: 2}\n";
  }
  const Node r = delta::config::load_file(p.string());
  EXPECT_EQ(r.map("k").get<int>("x"), 2);
  EXPECT_EQ(r.file(), p.string());
  std::filesystem::remove(p);
}

TEST(ConfigYaml, LineOfFallsBackToDeepestExisting) {
  const Node root = parse_string(kBlock, "t.yaml");
  EXPECT_EQ(root.line_of("robot.geometry.theta_deg"), 4);
  EXPECT_EQ(root.line_of("robot.geometry.nothing"), 2);
  EXPECT_EQ(root.line_of("robot.flags.count"), 8);
}

TEST(ConfigYaml, FailKeyPointsAtTheChildOrItsParent) {
  const Node root = parse_string(kBlock, "t.yaml");
  const Node geo = root.map("robot").map("geometry");
  const auto present = expect_error([&] { geo.fail_key("l_a", "too long"); });
  EXPECT_EQ(std::string(present.what()), "t.yaml:3: robot.geometry.l_a: too long");
  const auto absent = expect_error([&] { geo.fail_key("l_b", "needed here"); });
  EXPECT_EQ(absent.key(), "robot.geometry.l_b");
  EXPECT_EQ(absent.line(), 3);
}
