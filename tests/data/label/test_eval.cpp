#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "data/core/classes.hpp"
#include "data/io/io.hpp"
#include "test_support.hpp"

using namespace terraseg;

namespace {
// The hand case of test_metrics.cpp as two LAS files (ASPRS codes):
//   truth 2 (ground):   8 -> 2, 1 -> 6, 1 -> 1 (unlabelled)
//   truth 6 (building): 2 -> 2, 5 -> 6, 3 -> 5
//   truth 5 (tree):     1 -> 6, 4 -> 4 (4 = medium vegetation, also tree)
//   truth 1 / 9 (ignored): 7 points
void write_case(const test::TempDir& d, bool shift_one = false) {
  std::vector<std::pair<int, int>> pairs;
  auto add = [&](int t, int p, int n) {
    for (int i = 0; i < n; ++i) pairs.emplace_back(t, p);
  };
  add(2, 2, 8);
  add(2, 6, 1);
  add(2, 1, 1);
  add(6, 2, 2);
  add(6, 6, 5);
  add(6, 5, 3);
  add(5, 6, 1);
  add(5, 4, 4);
  add(1, 2, 4);
  add(9, 5, 3);
  PointCloud t, p;
  t.origin = p.origin = Eigen::Vector3d(770500, 6277550, 40);
  for (size_t i = 0; i < pairs.size(); ++i) {
    Eigen::Vector3f xyz(float(i), float(i % 5), 1.5f);
    t.xyz.push_back(xyz);
    p.xyz.push_back(xyz);
    t.classification.push_back(uint8_t(pairs[i].first));
    p.classification.push_back(uint8_t(pairs[i].second));
  }
  if (shift_one) p.xyz[3].x() += 0.5f;
  write_cloud(t, d.file("truth.las"));
  write_cloud(p, d.file("pred.las"));
}
std::string slurp(const std::string& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
}  // namespace

TEST(EvalCli, TableMatchesHandComputation) {
  test::TempDir d;
  write_case(d);
  auto r = test::run_binary("terraseg-eval", {"--truth", d.file("truth.las"), "--pred", d.file("pred.las"), "--json",
                                              d.file("m.json")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // ground P 8/10 R 8/10 IoU 8/12; building P 5/7 R 5/10 F1 10/17 IoU 5/12;
  // tree P 4/7 R 4/5 F1 2/3 IoU 1/2; supports 10, 10, 5.
  EXPECT_NE(r.out.find("| ground | 0.800 | 0.800 | 0.800 | 0.667 | 10 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| building | 0.714 | 0.500 | 0.588 | 0.417 | 10 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| tree | 0.571 | 0.800 | 0.667 | 0.500 | 5 |"), std::string::npos) << r.out;
  // macro: (0.8+0.714286+0.571429)/3 = 0.695; (0.8+0.5+0.8)/3 = 0.700;
  //        (0.8+0.588235+0.666667)/3 = 0.685; (0.666667+0.416667+0.5)/3 = 0.528
  EXPECT_NE(r.out.find("| macro avg | 0.695 | 0.700 | 0.685 | 0.528 | 25 |"), std::string::npos) << r.out;
  // weighted (10,10,5)/25: P (8+7.142857+2.857143)/25 = 0.720; R 17/25 = 0.680;
  //   F1 (8+5.882353+3.333333)/25 = 0.689; IoU (6.666667+4.166667+2.5)/25 = 0.533
  EXPECT_NE(r.out.find("| weighted avg | 0.720 | 0.680 | 0.689 | 0.533 | 25 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| building | 2 | 5 | 3 | 0 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("7 truth points ignored"), std::string::npos) << r.out;
  std::string j = slurp(d.file("m.json"));
  EXPECT_NE(j.find("\"# points\": 25"), std::string::npos) << j;
  EXPECT_NE(j.find("[8, 1, 0, 1]"), std::string::npos) << j;
}

TEST(EvalCli, ClassMapChangesScoring) {
  test::TempDir d;
  write_case(d);
  // Code 4 no longer tree: the 4 tree->4 points become unlabelled predictions.
  std::ofstream(d.file("map.yaml")) << "tree: [3, 5]\n";
  auto r = test::run_binary("terraseg-eval", {"--truth", d.file("truth.las"), "--pred", d.file("pred.las"),
                                              "--classes", d.file("map.yaml")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| tree | 0 | 1 | 0 | 4 |"), std::string::npos) << r.out;
  std::ofstream(d.file("bad.yaml")) << "trees: [3]\n";
  r = test::run_binary("terraseg-eval", {"--truth", d.file("truth.las"), "--pred", d.file("pred.las"), "--classes",
                                         d.file("bad.yaml")});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("unknown option 'trees'"), std::string::npos) << r.err;
}

TEST(EvalCli, MismatchedCoordinatesAreRefused) {
  test::TempDir d;
  write_case(d, true);
  auto r = test::run_binary("terraseg-eval", {"--truth", d.file("truth.las"), "--pred", d.file("pred.las"), "--json",
                                              d.file("m.json")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("point 3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("do not correspond"), std::string::npos) << r.err;
  EXPECT_FALSE(std::ifstream(d.file("m.json")).good());
  r = test::run_binary("terraseg-eval", {"--truth", d.file("truth.las"), "--pred", d.file("missing.las")});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("missing.las"), std::string::npos) << r.err;
}

TEST(EvalCli, GroundErrors) {
  test::TempDir d;
  write_case(d);
  auto r = test::run_binary("terraseg-eval", {"--truth", d.file("truth.las"), "--pred", d.file("pred.las"),
                                              "--ground-errors"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Truth ground 10 (2 rejected), other 22 (2 + 4 accepted): 20 %, 27.27 %, 25 %.
  EXPECT_NE(r.out.find("| 10 | 22 | 20.00 | 27.27 | 25.00 |"), std::string::npos) << r.out;
}

TEST(EvalCli, ShippedClassMapIsTheDefault) {
  ClassMap m = load_class_map(test::source_dir() + "/configs/classes.yaml");
  ClassMap def;
  EXPECT_EQ(m.ground, def.ground);
  EXPECT_EQ(m.building, def.building);
  EXPECT_EQ(m.tree, def.tree);
  EXPECT_EQ(m.out_tree, def.out_tree);
}

TEST(EvalCli, SeveralPairsAreSummed) {
  test::TempDir d;
  write_case(d);
  auto r = test::run_binary("terraseg-eval", {"--truth", d.file("truth.las"), "--pred", d.file("pred.las"), "--truth",
                                              d.file("truth.las"), "--pred", d.file("pred.las")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| ground | 0.800 | 0.800 | 0.800 | 0.667 | 20 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| building | 4 | 10 | 6 | 0 |"), std::string::npos) << r.out;
  r = test::run_binary("terraseg-eval", {"--truth", d.file("truth.las"), "--pred", d.file("pred.las"), "--truth",
                                         d.file("truth.las")});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("pair by order"), std::string::npos) << r.err;
}
