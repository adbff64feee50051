// Segmentation metrics: confusion matrix, per-class precision / recall / F1 /
// IoU / number of truth points, macro and weighted averages, in the layout of
// the published tables (rows ground, building, tree, macro avg, weighted avg;
// columns precision, recall, f1-score, IOU, # points), as markdown and JSON.
//
//   ConfusionMatrix cm(kNumClasses);
//   cm.add(truth_cls, pred_cls);           // truth kIgnore (or >= n) is skipped;
//                                          // pred >= n counts as "unlabelled"
//   Metrics m = compute_metrics(cm);
//   std::cout << markdown_table(m) << confusion_markdown(cm);
//   std::string j = to_json(m, &cm);
//
// Definitions, for class c with TP (truth c, pred c), FP (truth other scored
// class, pred c), FN (truth c, pred anything else, "unlabelled" included):
//   precision = TP/(TP+FP), recall = TP/(TP+FN), f1 = 2PR/(P+R),
//   IoU = TP/(TP+FP+FN); a 0/0 ratio is 0 (as scikit-learn's zero_division=0).
//   # points = TP+FN (truth support).
//   macro avg    = unweighted mean of each column over the classes whose
//                  support is > 0 (a class absent from the truth, e.g. tree
//                  where it is not labelled, is left out); # points = their sum.
//   weighted avg = sum_c support_c * metric_c / sum_c support_c.
//   accuracy     = sum TP / scored points.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace terraseg {

class ConfusionMatrix {
 public:
  explicit ConfusionMatrix(int num_classes = 3, std::vector<std::string> names = {});
  int num_classes() const { return n_; }
  const std::vector<std::string>& names() const { return names_; }
  // truth >= n (e.g. kIgnore) is not scored; pred >= n is "unlabelled".
  void add(int truth, int pred, uint64_t count = 1);
  void merge(const ConfusionMatrix& other);
  void clear();
  // count(t, p) for p in [0, n]; p == n is the unlabelled column.
  uint64_t count(int truth, int pred) const { return m_[size_t(truth) * (n_ + 1) + pred]; }
  uint64_t total() const;        // scored points
  uint64_t ignored() const { return ignored_; }  // truth points not scored
  uint64_t support(int c) const; // truth points of c
  uint64_t predicted(int c) const;

 private:
  int n_;
  std::vector<std::string> names_;
  std::vector<uint64_t> m_;  // n rows x (n+1) cols
  uint64_t ignored_ = 0;
};

struct ClassScores {
  std::string name;
  double precision = 0, recall = 0, f1 = 0, iou = 0;
  uint64_t support = 0;
};

struct Metrics {
  std::vector<ClassScores> per_class;
  ClassScores macro;     // name "macro avg"
  ClassScores weighted;  // name "weighted avg"
  double accuracy = 0;
  uint64_t total = 0, ignored = 0;
};

Metrics compute_metrics(const ConfusionMatrix& cm);
// The published table; `digits` decimals.
std::string markdown_table(const Metrics& m, int digits = 3);
// Rows truth, columns predicted (+ unlabelled), counts.
std::string confusion_markdown(const ConfusionMatrix& cm);
// {"classes":{"ground":{...}}, "macro avg":{...}, "weighted avg":{...},
//  "accuracy":..., "points":..., "ignored":..., "confusion":{"labels":[...],"matrix":[[...]]}}
std::string to_json(const Metrics& m, const ConfusionMatrix* cm = nullptr);

}  // namespace terraseg
