#include "data/label/metrics.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "data/core/classes.hpp"
#include "data/core/error.hpp"

namespace terraseg {

ConfusionMatrix::ConfusionMatrix(int n, std::vector<std::string> names) : n_(n), names_(std::move(names)) {
  if (n <= 0) throw Error("metrics", "number of classes must be > 0");
  if (names_.empty())
    for (int c = 0; c < n; ++c) names_.push_back(n == kNumClasses ? class_name(uint8_t(c)) : "class " + std::to_string(c));
  if (int(names_.size()) != n) throw Error("metrics", "class names and class count differ");
  m_.assign(size_t(n) * (n + 1), 0);
}

void ConfusionMatrix::add(int t, int p, uint64_t k) {
  if (t < 0 || t >= n_) {
    ignored_ += k;
    return;
  }
  if (p < 0 || p >= n_) p = n_;
  m_[size_t(t) * (n_ + 1) + p] += k;
}

void ConfusionMatrix::merge(const ConfusionMatrix& o) {
  if (o.n_ != n_) throw Error("metrics", "cannot merge confusion matrices of different sizes");
  for (size_t i = 0; i < m_.size(); ++i) m_[i] += o.m_[i];
  ignored_ += o.ignored_;
}

void ConfusionMatrix::clear() {
  std::fill(m_.begin(), m_.end(), 0);
  ignored_ = 0;
}

uint64_t ConfusionMatrix::total() const {
  uint64_t s = 0;
  for (auto v : m_) s += v;
  return s;
}

uint64_t ConfusionMatrix::support(int c) const {
  uint64_t s = 0;
  for (int p = 0; p <= n_; ++p) s += count(c, p);
  return s;
}

uint64_t ConfusionMatrix::predicted(int c) const {
  uint64_t s = 0;
  for (int t = 0; t < n_; ++t) s += count(t, c);
  return s;
}

namespace {
double ratio(double a, double b) { return b > 0 ? a / b : 0.0; }
}  // namespace

Metrics compute_metrics(const ConfusionMatrix& cm) {
  Metrics m;
  const int n = cm.num_classes();
  m.total = cm.total();
  m.ignored = cm.ignored();
  uint64_t tp_sum = 0;
  for (int c = 0; c < n; ++c) {
    ClassScores s;
    s.name = cm.names()[c];
    double tp = double(cm.count(c, c));
    double fp = double(cm.predicted(c)) - tp;
    double fn = double(cm.support(c)) - tp;
    s.precision = ratio(tp, tp + fp);
    s.recall = ratio(tp, tp + fn);
    s.f1 = ratio(2 * s.precision * s.recall, s.precision + s.recall);
    s.iou = ratio(tp, tp + fp + fn);
    s.support = cm.support(c);
    tp_sum += cm.count(c, c);
    m.per_class.push_back(s);
  }
  m.macro.name = "macro avg";
  m.weighted.name = "weighted avg";
  int present = 0;
  for (const auto& s : m.per_class) {
    if (s.support == 0) continue;
    ++present;
    m.macro.precision += s.precision;
    m.macro.recall += s.recall;
    m.macro.f1 += s.f1;
    m.macro.iou += s.iou;
    m.macro.support += s.support;
    double w = double(s.support);
    m.weighted.precision += w * s.precision;
    m.weighted.recall += w * s.recall;
    m.weighted.f1 += w * s.f1;
    m.weighted.iou += w * s.iou;
    m.weighted.support += s.support;
  }
  if (present) {
    m.macro.precision /= present;
    m.macro.recall /= present;
    m.macro.f1 /= present;
    m.macro.iou /= present;
  }
  if (m.weighted.support) {
    double W = double(m.weighted.support);
    m.weighted.precision /= W;
    m.weighted.recall /= W;
    m.weighted.f1 /= W;
    m.weighted.iou /= W;
  }
  m.accuracy = ratio(double(tp_sum), double(m.total));
  return m;
}

namespace {
std::string fmt(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}
std::string row(const ClassScores& s, int d) {
  return "| " + s.name + " | " + fmt(s.precision, d) + " | " + fmt(s.recall, d) + " | " + fmt(s.f1, d) + " | " +
         fmt(s.iou, d) + " | " + std::to_string(s.support) + " |\n";
}
std::string json_num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}
std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
      continue;
    }
    o += c;
  }
  return o + "\"";
}
std::string json_scores(const ClassScores& s) {
  return "{\"precision\": " + json_num(s.precision) + ", \"recall\": " + json_num(s.recall) +
         ", \"f1-score\": " + json_num(s.f1) + ", \"IOU\": " + json_num(s.iou) +
         ", \"# points\": " + std::to_string(s.support) + "}";
}
}  // namespace

std::string markdown_table(const Metrics& m, int d) {
  std::string s = "|  | precision | recall | f1-score | IOU | # points |\n|---|---|---|---|---|---|\n";
  for (const auto& c : m.per_class) s += row(c, d);
  s += row(m.macro, d);
  s += row(m.weighted, d);
  return s;
}

std::string confusion_markdown(const ConfusionMatrix& cm) {
  const int n = cm.num_classes();
  std::string s = "| truth \\ predicted |";
  for (int c = 0; c < n; ++c) s += " " + cm.names()[c] + " |";
  s += " unlabelled |\n|---|";
  for (int c = 0; c <= n; ++c) s += "---|";
  s += "\n";
  for (int t = 0; t < n; ++t) {
    s += "| " + cm.names()[t] + " |";
    for (int p = 0; p <= n; ++p) s += " " + std::to_string(cm.count(t, p)) + " |";
    s += "\n";
  }
  return s;
}

std::string to_json(const Metrics& m, const ConfusionMatrix* cm) {
  std::ostringstream o;
  o << "{\n  \"classes\": {";
  for (size_t c = 0; c < m.per_class.size(); ++c)
    o << (c ? ",\n" : "\n") << "    " << json_str(m.per_class[c].name) << ": " << json_scores(m.per_class[c]);
  o << "\n  },\n  \"macro avg\": " << json_scores(m.macro) << ",\n  \"weighted avg\": " << json_scores(m.weighted)
    << ",\n  \"accuracy\": " << json_num(m.accuracy) << ",\n  \"points\": " << m.total
    << ",\n  \"ignored\": " << m.ignored;
  if (cm) {
    o << ",\n  \"confusion\": {\"labels\": [";
    for (int c = 0; c < cm->num_classes(); ++c) o << (c ? ", " : "") << json_str(cm->names()[c]);
    o << "], \"columns\": [";
    for (int c = 0; c < cm->num_classes(); ++c) o << json_str(cm->names()[c]) << ", ";
    o << "\"unlabelled\"], \"matrix\": [";
    for (int t = 0; t < cm->num_classes(); ++t) {
      o << (t ? ", " : "") << "[";
      for (int p = 0; p <= cm->num_classes(); ++p) o << (p ? ", " : "") << cm->count(t, p);
      o << "]";
    }
    o << "]}";
  }
  o << "\n}\n";
  return o.str();
}

}  // namespace terraseg
