#include <gtest/gtest.h>

#include <fstream>

#include "data/core/config.hpp"
#include "test_support.hpp"

using namespace terraseg;

namespace {
struct Inner {
  int count = 60;
  template <class V>
  void visit(V& v) {
    v("count", count, "neighbour count", config::positive<int>());
  }
};
struct Outer {
  double radius = 3.0;
  std::string mode = "fast";
  bool flag = false;
  std::vector<double> weights{1.0, 2.0};
  Inner inner;
  template <class V>
  void visit(V& v) {
    v("radius", radius, "radius in metres", config::positive<double>());
    v("mode", mode, "fast or exact", config::one_of({"fast", "exact"}));
    v("flag", flag, "a switch");
    v("weights", weights, "class weights", config::each(config::non_negative<double>()));
    v.section("inner", inner, "inner step");
  }
};
std::string write(const test::TempDir& d, const std::string& text) {
  std::string p = d.file("c.yaml");
  std::ofstream(p) << text;
  return p;
}
}  // namespace

TEST(Config, DefaultsAndOverrides) {
  test::TempDir d;
  Outer c = config::load<Outer>(write(d, "radius: 2.5\ninner:\n  count: 20\nweights: [0.5, 1]\n"));
  EXPECT_DOUBLE_EQ(c.radius, 2.5);
  EXPECT_EQ(c.inner.count, 20);
  EXPECT_EQ(c.mode, "fast");
  ASSERT_EQ(c.weights.size(), 2u);
  config::apply(c, config::override_node("inner.count=7"), "--set");
  EXPECT_EQ(c.inner.count, 7);
}

TEST(Config, RejectsBadValues) {
  test::TempDir d;
  auto expect_error = [&](const std::string& yaml, const std::string& needle) {
    try {
      config::load<Outer>(write(d, yaml));
      FAIL() << "no error for " << yaml;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("c.yaml"), std::string::npos) << e.what();
    }
  };
  expect_error("radius: -1\n", "must be > 0");
  expect_error("radius: abc\n", "must be a number");
  expect_error("bogus: 1\n", "unknown option 'bogus'");
  expect_error("inner:\n  cnt: 1\n", "unknown option 'inner.cnt'");
  expect_error("mode: slow\n", "must be one of");
  expect_error("weights: [1, -2]\n", "every entry must be >= 0");
  expect_error("radius: [1\n", "invalid YAML");
}

TEST(Config, DumpRoundTrips) {
  Outer c;
  c.radius = 4.25;
  c.inner.count = 9;
  std::string y = config::to_yaml(c);
  EXPECT_NE(y.find("# radius in metres"), std::string::npos);
  Outer back;
  config::apply(back, YAML::Load(y), "dump");
  EXPECT_DOUBLE_EQ(back.radius, 4.25);
  EXPECT_EQ(back.inner.count, 9);
}
