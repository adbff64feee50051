#include "data/geom/crop.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>
#include <sstream>

#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "data/core/log.hpp"

namespace terraseg {

namespace {

bool parse_number(const std::string& tok, double& out) {
  if (tok.empty()) return false;
  char* end = nullptr;
  out = std::strtod(tok.c_str(), &end);
  return *end == '\0' && std::isfinite(out);
}

std::vector<std::string> split_tokens(const std::string& s, const char* seps) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (std::strchr(seps, c)) {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

// ---- a minimal JSON reader (objects, arrays, strings, numbers, literals) ----
struct JValue {
  enum Kind { null, boolean, number, string, array, object } kind = null;
  double num = 0;
  std::string str;
  std::vector<JValue> items;                             // array
  std::vector<std::pair<std::string, JValue>> members;  // object
  const JValue* get(const std::string& key) const {
    for (const auto& m : members)
      if (m.first == key) return &m.second;
    return nullptr;
  }
};

class JParser {
 public:
  JParser(const std::string& text, const std::string& where) : s_(text), where_(where) {}
  JValue parse_document() {
    JValue v = value(0);
    ws();
    if (p_ != s_.size()) fail("unexpected text after the JSON value");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    size_t line = 1 + std::count(s_.begin(), s_.begin() + std::min(p_, s_.size()), '\n');
    throw Error(where_, "invalid JSON at line " + std::to_string(line) + ": " + what);
  }
  void ws() {
    while (p_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[p_]))) ++p_;
  }
  bool eat(char c) {
    ws();
    if (p_ < s_.size() && s_[p_] == c) {
      ++p_;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!eat(c)) fail(std::string("expected '") + c + "'");
  }
  std::string string_lit() {
    expect('"');
    std::string out;
    while (true) {
      if (p_ >= s_.size()) fail("unterminated string");
      char c = s_[p_++];
      if (c == '"') break;
      if (c == '\\') {
        if (p_ >= s_.size()) fail("unterminated string");
        char e = s_[p_++];
        switch (e) {
          case 'n': out += '\n'; break;
          case 't': out += '\t'; break;
          case 'r': out += '\r'; break;
          case 'b': out += '\b'; break;
          case 'f': out += '\f'; break;
          case 'u':
            if (p_ + 4 > s_.size()) fail("bad \\u escape");
            p_ += 4;
            out += '?';
            break;
          default: out += e;
        }
      } else {
        out += c;
      }
    }
    return out;
  }
  JValue value(int depth) {
    if (depth > 64) fail("nested too deeply");
    ws();
    if (p_ >= s_.size()) fail("unexpected end of file");
    JValue v;
    char c = s_[p_];
    if (c == '{') {
      ++p_;
      v.kind = JValue::object;
      if (eat('}')) return v;
      do {
        ws();
        std::string k = string_lit();
        expect(':');
        v.members.emplace_back(k, value(depth + 1));
      } while (eat(','));
      expect('}');
    } else if (c == '[') {
      ++p_;
      v.kind = JValue::array;
      if (eat(']')) return v;
      do v.items.push_back(value(depth + 1));
      while (eat(','));
      expect(']');
    } else if (c == '"') {
      v.kind = JValue::string;
      v.str = string_lit();
    } else if (s_.compare(p_, 4, "true") == 0) {
      v.kind = JValue::boolean;
      v.num = 1;
      p_ += 4;
    } else if (s_.compare(p_, 5, "false") == 0) {
      v.kind = JValue::boolean;
      p_ += 5;
    } else if (s_.compare(p_, 4, "null") == 0) {
      p_ += 4;
    } else {
      size_t b = p_;
      while (p_ < s_.size() && (std::isdigit(static_cast<unsigned char>(s_[p_])) || std::strchr("+-.eE", s_[p_])))
        ++p_;
      double d;
      if (!parse_number(s_.substr(b, p_ - b), d)) fail("expected a value");
      v.kind = JValue::number;
      v.num = d;
    }
    return v;
  }
  const std::string& s_;
  std::string where_;
  size_t p_ = 0;
};

void add_ring(const JValue& ring, Polygon& poly, const std::string& where) {
  if (ring.kind != JValue::array) throw Error(where, "a polygon ring must be an array of [x, y] positions");
  std::vector<Eigen::Vector2d> r;
  for (const auto& pos : ring.items) {
    if (pos.kind != JValue::array || pos.items.size() < 2 || pos.items[0].kind != JValue::number ||
        pos.items[1].kind != JValue::number)
      throw Error(where, "a polygon position must be [x, y] (or [x, y, z]) numbers");
    r.emplace_back(pos.items[0].num, pos.items[1].num);
  }
  poly.rings.push_back(std::move(r));
}

// coordinates of a Polygon: [ring, ring...]; MultiPolygon: [[ring...], ...].
void add_coordinates(const JValue& coords, int nesting, Polygon& poly, const std::string& where) {
  if (coords.kind != JValue::array) throw Error(where, "\"coordinates\" must be an array");
  if (nesting == 3) {
    for (const auto& ring : coords.items) add_ring(ring, poly, where);
  } else {
    for (const auto& p : coords.items) add_coordinates(p, 3, poly, where);
  }
}

// Depth of array nesting of the first element: a ring list is 3 ([[[x,y]]]).
int array_depth(const JValue& v) {
  int d = 0;
  const JValue* c = &v;
  while (c->kind == JValue::array && !c->items.empty()) {
    ++d;
    c = &c->items[0];
  }
  return d;
}

void collect_geometry(const JValue& v, Polygon& poly, const std::string& where, int depth) {
  if (depth > 32) return;
  if (v.kind == JValue::array) {
    for (const auto& e : v.items) collect_geometry(e, poly, where, depth + 1);
    return;
  }
  if (v.kind != JValue::object) return;
  const JValue* type = v.get("type");
  const JValue* coords = v.get("coordinates");
  std::string t = (type && type->kind == JValue::string) ? type->str : "";
  if (coords) {
    if (t == "Polygon" || (t.empty() && array_depth(*coords) == 3)) {
      add_coordinates(*coords, 3, poly, where);
    } else if (t == "MultiPolygon" || (t.empty() && array_depth(*coords) == 4)) {
      add_coordinates(*coords, 4, poly, where);
    } else {
      throw Error(where, "geometry type '" + (t.empty() ? std::string("?") : t) +
                             "' is not a Polygon or MultiPolygon");
    }
    return;
  }
  for (const char* key : {"geometry", "features", "geometries"})
    if (const JValue* g = v.get(key)) collect_geometry(*g, poly, where, depth + 1);
}

void check_polygon(Polygon& poly, const std::string& where) {
  if (poly.rings.empty()) throw Error(where, "no polygon ring found");
  for (size_t k = 0; k < poly.rings.size(); ++k) {
    auto& r = poly.rings[k];
    if (r.size() >= 2 && r.front() == r.back()) r.pop_back();  // explicit closing vertex
    if (r.size() < 3)
      throw Error(where, "ring " + std::to_string(k + 1) + " has " + std::to_string(r.size()) +
                             " distinct vertices; a ring needs at least 3");
    for (const auto& p : r)
      if (!p.allFinite()) throw Error(where, "ring " + std::to_string(k + 1) + " has a non-finite coordinate");
  }
}

bool polygon_active(const CropConfig& cfg) { return !cfg.polygon.empty(); }

// Per-point filter for steps 1-3.
struct PointFilter {
  bool has_bbox = false;
  BBox2 bbox;
  std::unique_ptr<Polygon> poly;
  bool drop[256] = {false};
  bool has_drop = false;
  explicit PointFilter(const CropConfig& cfg) {
    if (!cfg.bbox.empty()) {
      has_bbox = true;
      bbox = bbox_from_values(cfg.bbox, "bbox");
    }
    if (polygon_active(cfg)) poly = std::make_unique<Polygon>(read_polygon(cfg.polygon));
    for (int c : cfg.drop_classes) {
      if (c < 0 || c > 255) throw Error("drop_classes", "code " + std::to_string(c) + " is not in 0..255");
      drop[c] = true;
      has_drop = true;
    }
  }
  // Returns the step (0..3) at which point i of chunk is removed, or 3 if kept.
  int stage(const PointCloud& c, size_t i) const {
    Eigen::Vector3d w = c.world(i);
    if (has_bbox && !bbox.contains(w.x(), w.y())) return 0;
    if (poly && !poly->contains(w.x(), w.y())) return 1;
    if (has_drop && c.has_classification() && drop[c.classification[i]]) return 2;
    return 3;
  }
};

struct HalfRule {
  bool active = false;
  char axis = 'x';
  bool low = true;  // keep < s (west/south), else >= s
  bool median = true;  // a quantile of the data (median or pQ) rather than a given value
  double quantile = 0.5;
  double value = 0;
  explicit HalfRule(const CropConfig& cfg) {
    if (cfg.half.empty()) return;
    active = true;
    axis = (cfg.half == "west" || cfg.half == "east") ? 'x' : 'y';
    low = (cfg.half == "west" || cfg.half == "south");
    if (cfg.half != "west" && cfg.half != "east" && cfg.half != "south" && cfg.half != "north")
      throw Error("half", "must be west, east, south or north, got '" + cfg.half + "'");
    if (!parse_split_at(cfg.split_at, &value, &quantile))
      throw Error("split_at", "must be \"median\", \"pQ\" or a number, got '" + cfg.split_at + "'");
    median = quantile > 0;
  }
  double coord(const PointCloud& c, size_t i) const {
    Eigen::Vector3d w = c.world(i);
    return axis == 'x' ? w.x() : w.y();
  }
  bool keep(double v) const { return low ? v < value : v >= value; }
};

void count_stage(CropStats& st, int stage) {
  // Stage s means the point passed steps < s.
  if (stage >= 1) ++st.after_bbox;
  if (stage >= 2) ++st.after_polygon;
  if (stage >= 3) ++st.after_drop;
}

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace

BBox2 bbox_from_values(const std::vector<double>& v, const std::string& where) {
  if (v.size() != 4) throw Error(where, "a bounding box needs 4 numbers xmin,ymin,xmax,ymax");
  for (double d : v)
    if (!std::isfinite(d)) throw Error(where, "bounding box values must be finite");
  BBox2 b{v[0], v[1], v[2], v[3]};
  if (!(b.xmin <= b.xmax && b.ymin <= b.ymax)) throw Error(where, "bounding box needs xmin <= xmax and ymin <= ymax");
  return b;
}

BBox2 parse_bbox(const std::string& text, const std::string& where) {
  std::vector<double> v;
  for (const auto& t : split_tokens(text, ", \t;")) {
    double d;
    if (!parse_number(t, d)) throw Error(where, "'" + t + "' is not a number (expected xmin,ymin,xmax,ymax)");
    v.push_back(d);
  }
  return bbox_from_values(v, where);
}

bool Polygon::contains(double x, double y) const {
  bool inside = false;
  for (const auto& r : rings) {
    const size_t n = r.size();
    for (size_t i = 0, j = n - 1; i < n; j = i++) {
      const Eigen::Vector2d& a = r[i];
      const Eigen::Vector2d& b = r[j];
      if ((a.y() > y) != (b.y() > y)) {
        double xi = a.x() + (y - a.y()) / (b.y() - a.y()) * (b.x() - a.x());
        if (x < xi) inside = !inside;
      }
    }
  }
  return inside;
}

size_t Polygon::vertex_count() const {
  size_t n = 0;
  for (const auto& r : rings) n += r.size();
  return n;
}

Polygon parse_polygon(const std::string& text, const std::string& where) {
  Polygon poly;
  size_t first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) throw Error(where, "polygon file is empty");
  if (text[first] == '{' || text[first] == '[') {
    JParser p(text, where);
    JValue doc = p.parse_document();
    if (doc.kind == JValue::array) {
      // A bare coordinates array: rings ([[[x,y]...]]) or polygons.
      int d = array_depth(doc);
      if (d == 2) {
        add_ring(doc, poly, where);
      } else if (d == 3 || d == 4) {
        add_coordinates(doc, d, poly, where);
      } else {
        throw Error(where, "a bare JSON array must hold rings of [x, y] positions");
      }
    } else {
      collect_geometry(doc, poly, where, 0);
    }
  } else {
    std::istringstream in(text);
    std::string line;
    size_t lineno = 0;
    std::vector<Eigen::Vector2d> ring;
    auto flush = [&]() {
      if (!ring.empty()) poly.rings.push_back(std::move(ring));
      ring.clear();
    };
    while (std::getline(in, line)) {
      ++lineno;
      size_t h = line.find('#');
      if (h != std::string::npos) line.resize(h);
      auto tok = split_tokens(line, " \t,;\r");
      if (tok.empty()) {
        // blank line: new ring (comment-only lines do not split)
        if (h == std::string::npos) flush();
        continue;
      }
      if (tok.size() == 1 && (tok[0] == "ring" || tok[0] == "RING")) {
        flush();
        continue;
      }
      if (tok.size() < 2 || tok.size() > 3)
        throw Error(where, "line " + std::to_string(lineno) + ": expected 'x y' (optionally z), got '" + line + "'");
      double x, y;
      if (!parse_number(tok[0], x) || !parse_number(tok[1], y))
        throw Error(where, "line " + std::to_string(lineno) + ": '" + line + "' is not two numbers");
      ring.emplace_back(x, y);
    }
    flush();
  }
  check_polygon(poly, where);
  return poly;
}

Polygon read_polygon(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path, "cannot open polygon file");
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) throw Error(path, "cannot read polygon file");
  return parse_polygon(ss.str(), path);
}

bool parse_split_at(const std::string& s, double* value, double* quantile) {
  double v = 0, q = -1;
  if (s == "median") {
    q = 0.5;
  } else if (s.size() > 1 && (s[0] == 'p' || s[0] == 'P')) {
    double pct;
    if (!parse_number(s.substr(1), pct) || !(pct > 0 && pct < 100)) return false;
    q = pct / 100.0;
  } else if (!parse_number(s, v)) {
    return false;
  }
  if (value) *value = v;
  if (quantile) *quantile = q;
  return true;
}

double quantile_split(std::vector<double> values, double q) {
  if (values.empty()) throw Error("split", "no point to compute a split coordinate from");
  size_t m = std::min(values.size() - 1, static_cast<size_t>(std::floor(static_cast<double>(values.size()) * q)));
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(m), values.end());
  return values[m];
}

double median_split(std::vector<double> values) {
  if (values.empty()) throw Error("split", "no point to compute a median from");
  size_t m = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(m), values.end());
  return values[m];
}

PointCloud crop_cloud(const PointCloud& cloud, const CropConfig& cfg, CropStats* stats) {
  CropStats st;
  st.input = cloud.size();
  PointFilter filt(cfg);
  HalfRule half(cfg);
  std::vector<size_t> keep;
  keep.reserve(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    int s = filt.stage(cloud, i);
    count_stage(st, s);
    if (s == 3) keep.push_back(i);
  }
  if (half.active) {
    st.split = true;
    st.axis = half.axis;
    if (half.median) {
      if (keep.empty()) throw Error("crop", "no point left before the half split");
      std::vector<double> v(keep.size());
      for (size_t j = 0; j < keep.size(); ++j) v[j] = half.coord(cloud, keep[j]);
      half.value = quantile_split(std::move(v), half.quantile);
    }
    st.split_value = half.value;
    std::vector<size_t> k2;
    k2.reserve(keep.size());
    for (size_t i : keep)
      if (half.keep(half.coord(cloud, i))) k2.push_back(i);
    keep.swap(k2);
  }
  st.after_half = keep.size();
  PointCloud out = cloud.subset(keep);
  if (cfg.remove_outliers) out = remove_outliers(out, cfg.outliers, &st.outliers);
  st.output = out.size();
  if (stats) *stats = st;
  return out;
}

CropStats crop_file(const std::string& input, const std::string& output, const CropConfig& cfg) {
  CropStats st;
  auto fail_empty = [&](const CropStats& s) {
    char b[256];
    std::snprintf(b, sizeof b,
                  "no point left after cropping (%zu in, %zu after bbox, %zu after polygon, %zu after drop_classes, "
                  "%zu after half)",
                  s.input, s.after_bbox, s.after_polygon, s.after_drop, s.after_half);
    throw Error(input, b);
  };
  // In memory when outliers are removed, and for PLY output (the PLY writer
  // picks its properties, and 8- or 16-bit colour, from the values of its
  // prototype, so it gets the whole cropped cloud).
  if (cfg.remove_outliers || detect_format(output) == FileFormat::ply) {
    PointCloud cloud = read_cloud(input);
    PointCloud out;
    try {
      out = crop_cloud(cloud, cfg, &st);
    } catch (const Error& e) {
      if (e.where() == "crop") fail_empty(st);
      throw;
    }
    if (out.empty()) fail_empty(st);
    write_cloud(out, output);
    return st;
  }
  PointFilter filt(cfg);
  HalfRule half(cfg);
  auto reader = open_reader(input);
  const size_t chunk_n = static_cast<size_t>(cfg.chunk_points);
  PointCloud chunk;
  if (half.active) {
    st.split = true;
    st.axis = half.axis;
    if (half.median) {
      std::vector<double> v;
      v.reserve(reader->header().point_count);
      while (reader->read(chunk, chunk_n) > 0)
        for (size_t i = 0; i < chunk.size(); ++i)
          if (filt.stage(chunk, i) == 3) v.push_back(half.coord(chunk, i));
      if (v.empty()) {
        // Count the stages for the message.
        reader->rewind();
        while (reader->read(chunk, chunk_n) > 0) {
          st.input += chunk.size();
          for (size_t i = 0; i < chunk.size(); ++i) count_stage(st, filt.stage(chunk, i));
        }
        fail_empty(st);
      }
      half.value = quantile_split(std::move(v), half.quantile);
      reader->rewind();
    }
    st.split_value = half.value;
  }
  // Opened on the first chunk with kept points, so the prototype has every column.
  std::unique_ptr<PointWriter> writer;
  std::vector<size_t> keep;
  log::Progress prog("crop", reader->header().point_count);
  while (reader->read(chunk, chunk_n) > 0) {
    st.input += chunk.size();
    keep.clear();
    for (size_t i = 0; i < chunk.size(); ++i) {
      int s = filt.stage(chunk, i);
      count_stage(st, s);
      if (s == 3 && (!half.active || half.keep(half.coord(chunk, i)))) keep.push_back(i);
    }
    st.after_half += keep.size();
    if (!keep.empty()) {
      PointCloud part = keep.size() == chunk.size() ? chunk : chunk.subset(keep);
      if (!writer) writer = open_writer(output, part);
      writer->write(part);
    }
    prog.add(chunk.size());
  }
  prog.finish();
  st.output = st.after_half;
  if (st.output == 0) fail_empty(st);  // writer destroyed unclosed: no file appears
  writer->close();
  return st;
}

std::string crop_stats_json(const CropStats& s, const CropConfig& cfg) {
  std::ostringstream o;
  o << "{\n";
  o << "  \"input_points\": " << s.input << ",\n";
  o << "  \"after_bbox\": " << s.after_bbox << ",\n";
  o << "  \"after_polygon\": " << s.after_polygon << ",\n";
  o << "  \"after_drop_classes\": " << s.after_drop << ",\n";
  o << "  \"after_half\": " << s.after_half << ",\n";
  o << "  \"output_points\": " << s.output << ",\n";
  o << "  \"half\": \"" << cfg.half << "\",\n";
  if (s.split) {
    o << "  \"split_axis\": \"" << s.axis << "\",\n";
    o << "  \"split_value\": " << num(s.split_value) << ",\n";
  }
  o << "  \"outliers\": {\"enabled\": " << (cfg.remove_outliers ? "true" : "false")
    << ", \"statistical_removed\": " << s.outliers.statistical_removed
    << ", \"radius_removed\": " << s.outliers.radius_removed << ", \"removed\": " << s.outliers.removed
    << ", \"mean_distance_m\": " << num(s.outliers.mean_distance)
    << ", \"sigma_distance_m\": " << num(s.outliers.sigma_distance)
    << ", \"threshold_m\": " << num(s.outliers.threshold) << "}\n";
  o << "}\n";
  return o.str();
}

}  // namespace terraseg
