#include <gtest/gtest.h>

#include "data/core/classes.hpp"
#include "data/core/error.hpp"
#include "data/label/metrics.hpp"

using namespace terraseg;

namespace {
// Hand-made case: truth/pred pairs counted by hand below.
//   truth ground (0):   8 -> ground, 1 -> building, 1 -> unlabelled      (support 10)
//   truth building (1): 2 -> ground, 5 -> building, 3 -> tree            (support 10)
//   truth tree (2):     0 -> ground, 1 -> building, 4 -> tree            (support 5)
//   truth ignored:      7 points (any prediction) -> not scored
ConfusionMatrix hand_case() {
  ConfusionMatrix cm(kNumClasses);
  cm.add(kGround, kGround, 8);
  cm.add(kGround, kBuilding, 1);
  cm.add(kGround, kIgnore, 1);
  cm.add(kBuilding, kGround, 2);
  for (int i = 0; i < 5; ++i) cm.add(kBuilding, kBuilding);
  cm.add(kBuilding, kTree, 3);
  cm.add(kTree, kBuilding, 1);
  cm.add(kTree, kTree, 4);
  cm.add(kIgnore, kGround, 4);
  cm.add(kIgnore, kTree, 3);
  return cm;
}
}  // namespace

TEST(Metrics, MatchesHandComputation) {
  ConfusionMatrix cm = hand_case();
  EXPECT_EQ(cm.total(), 25u);
  EXPECT_EQ(cm.ignored(), 7u);
  EXPECT_EQ(cm.count(kGround, 3), 1u);  // unlabelled column
  Metrics m = compute_metrics(cm);
  ASSERT_EQ(m.per_class.size(), 3u);
  // ground: TP 8, FP 2 (building->ground), FN 2  => P 0.8, R 0.8, F1 0.8, IoU 8/12
  EXPECT_NEAR(m.per_class[0].precision, 0.8, 1e-12);
  EXPECT_NEAR(m.per_class[0].recall, 0.8, 1e-12);
  EXPECT_NEAR(m.per_class[0].f1, 0.8, 1e-12);
  EXPECT_NEAR(m.per_class[0].iou, 8.0 / 12.0, 1e-12);
  EXPECT_EQ(m.per_class[0].support, 10u);
  // building: TP 5, FP 1+1 = 2, FN 5  => P 5/7, R 0.5, F1 = 2*(5/7)(1/2)/((5/7)+(1/2)) = 10/17, IoU 5/12
  EXPECT_NEAR(m.per_class[1].precision, 5.0 / 7.0, 1e-12);
  EXPECT_NEAR(m.per_class[1].recall, 0.5, 1e-12);
  EXPECT_NEAR(m.per_class[1].f1, 10.0 / 17.0, 1e-12);
  EXPECT_NEAR(m.per_class[1].iou, 5.0 / 12.0, 1e-12);
  // tree: TP 4, FP 3, FN 1 => P 4/7, R 0.8, F1 = 2*(4/7)(0.8)/((4/7)+0.8) = 2/3, IoU 0.5
  EXPECT_NEAR(m.per_class[2].precision, 4.0 / 7.0, 1e-12);
  EXPECT_NEAR(m.per_class[2].recall, 0.8, 1e-12);
  EXPECT_NEAR(m.per_class[2].f1, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(m.per_class[2].iou, 0.5, 1e-12);
  EXPECT_EQ(m.per_class[2].support, 5u);
  // macro: plain means
  EXPECT_NEAR(m.macro.precision, (0.8 + 5.0 / 7 + 4.0 / 7) / 3, 1e-12);
  EXPECT_NEAR(m.macro.recall, (0.8 + 0.5 + 0.8) / 3, 1e-12);
  EXPECT_NEAR(m.macro.f1, (0.8 + 10.0 / 17 + 2.0 / 3) / 3, 1e-12);
  EXPECT_NEAR(m.macro.iou, (8.0 / 12 + 5.0 / 12 + 0.5) / 3, 1e-12);
  EXPECT_EQ(m.macro.support, 25u);
  // weighted by support 10, 10, 5
  EXPECT_NEAR(m.weighted.precision, (10 * 0.8 + 10 * 5.0 / 7 + 5 * 4.0 / 7) / 25, 1e-12);
  EXPECT_NEAR(m.weighted.recall, (10 * 0.8 + 10 * 0.5 + 5 * 0.8) / 25, 1e-12);  // = accuracy
  EXPECT_NEAR(m.weighted.f1, (10 * 0.8 + 10 * 10.0 / 17 + 5 * 2.0 / 3) / 25, 1e-12);
  EXPECT_NEAR(m.weighted.iou, (10 * 8.0 / 12 + 10 * 5.0 / 12 + 5 * 0.5) / 25, 1e-12);
  EXPECT_NEAR(m.accuracy, 17.0 / 25.0, 1e-12);
  EXPECT_NEAR(m.weighted.recall, m.accuracy, 1e-12);
}

TEST(Metrics, AbsentClassLeftOutOfMacro) {
  ConfusionMatrix cm(kNumClasses);
  cm.add(kGround, kGround, 9);
  cm.add(kGround, kTree, 1);
  cm.add(kBuilding, kBuilding, 10);
  Metrics m = compute_metrics(cm);
  EXPECT_EQ(m.per_class[2].support, 0u);
  EXPECT_DOUBLE_EQ(m.per_class[2].precision, 0.0);  // 0 TP of 1 predicted
  EXPECT_NEAR(m.macro.recall, (0.9 + 1.0) / 2, 1e-12);
  EXPECT_NEAR(m.macro.precision, (1.0 + 1.0) / 2, 1e-12);
}

TEST(Metrics, MarkdownAndJsonLayout) {
  Metrics m = compute_metrics(hand_case());
  std::string t = markdown_table(m);
  EXPECT_NE(t.find("|  | precision | recall | f1-score | IOU | # points |"), std::string::npos) << t;
  size_t g = t.find("| ground |"), b = t.find("| building |"), tr = t.find("| tree |"), ma = t.find("| macro avg |"),
         w = t.find("| weighted avg |");
  ASSERT_NE(g, std::string::npos);
  EXPECT_LT(g, b);
  EXPECT_LT(b, tr);
  EXPECT_LT(tr, ma);
  EXPECT_LT(ma, w);
  EXPECT_NE(t.find("| ground | 0.800 | 0.800 | 0.800 | 0.667 | 10 |"), std::string::npos) << t;
  EXPECT_NE(t.find("| building | 0.714 | 0.500 | 0.588 | 0.417 | 10 |"), std::string::npos) << t;
  std::string c = confusion_markdown(hand_case());
  EXPECT_NE(c.find("| building | 2 | 5 | 3 | 0 |"), std::string::npos) << c;
  EXPECT_NE(c.find("| ground | 8 | 1 | 0 | 1 |"), std::string::npos) << c;
  ConfusionMatrix cm = hand_case();
  std::string j = to_json(m, &cm);
  EXPECT_NE(j.find("\"macro avg\""), std::string::npos);
  EXPECT_NE(j.find("\"ignored\": 7"), std::string::npos) << j;
  EXPECT_NE(j.find("[8, 1, 0, 1]"), std::string::npos) << j;
}

TEST(Metrics, MergeAddsCounts) {
  ConfusionMatrix a = hand_case(), b = hand_case();
  a.merge(b);
  EXPECT_EQ(a.total(), 50u);
  EXPECT_EQ(a.count(kBuilding, kTree), 6u);
  Metrics m1 = compute_metrics(hand_case()), m2 = compute_metrics(a);
  EXPECT_NEAR(m1.macro.f1, m2.macro.f1, 1e-12);
  ConfusionMatrix c(2);
  EXPECT_THROW(a.merge(c), Error);
}
