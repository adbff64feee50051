#include "data/io/ply_io.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"
#include "data/io/las_io.hpp"

namespace terraseg::ply {
namespace {

enum PType { T_NONE = 0, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_F32, T_F64 };
constexpr int kSize[9] = {0, 1, 1, 2, 2, 4, 4, 4, 8};
const char* kTypeName[9] = {"", "char", "uchar", "short", "ushort", "int", "uint", "float", "double"};
// LAS extra-bytes type of a PLY type.
constexpr uint8_t kLasType[9] = {10, 2, 1, 4, 3, 6, 5, 9, 10};

PType parse_type(const std::string& t) {
  if (t == "char" || t == "int8") return T_I8;
  if (t == "uchar" || t == "uint8") return T_U8;
  if (t == "short" || t == "int16") return T_I16;
  if (t == "ushort" || t == "uint16") return T_U16;
  if (t == "int" || t == "int32") return T_I32;
  if (t == "uint" || t == "uint32") return T_U32;
  if (t == "float" || t == "float32") return T_F32;
  if (t == "double" || t == "float64") return T_F64;
  return T_NONE;
}
PType ply_type_of_las(uint8_t t) {
  switch (t) {
    case 1: return T_U8;
    case 2: return T_I8;
    case 3: return T_U16;
    case 4: return T_I16;
    case 5: return T_U32;
    case 6: return T_I32;
    case 9: return T_F32;
    default: return T_F64;
  }
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

enum Target { X, Y, Z, R, G, B, CLS, INTENS, NIR, RET, NRET, FLAGS, USER, SCAN, PSID, GPS, EXTRA, SKIP };

struct Prop {
  std::string name;
  PType type = T_NONE;
  bool list = false;
  PType count_type = T_NONE;
  Target target = SKIP;
  int extra = -1;
};
struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Prop> props;
  bool fixed() const {
    for (const auto& p : props)
      if (p.list) return false;
    return true;
  }
  uint64_t min_size() const {  // bytes per record at least (binary)
    uint64_t s = 0;
    for (const auto& p : props) s += p.list ? kSize[p.count_type] : kSize[p.type];
    return s;
  }
};

enum Fmt { ASCII, BLE, BBE };

inline bool host_le() {
  const uint16_t one = 1;
  uint8_t b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

// Buffered input over a FILE*.
class In {
 public:
  void reset(std::FILE* f) {
    f_ = f;
    pos_ = end_ = 0;
    buf_.resize(1 << 20);
  }
  bool bytes(void* dst, size_t n) {
    uint8_t* d = static_cast<uint8_t*>(dst);
    while (n) {
      if (pos_ == end_ && !fill()) return false;
      size_t k = std::min(n, end_ - pos_);
      std::memcpy(d, buf_.data() + pos_, k);
      pos_ += k;
      d += k;
      n -= k;
    }
    return true;
  }
  bool skip(uint64_t n) {
    while (n) {
      if (pos_ == end_ && !fill()) return false;
      size_t k = static_cast<size_t>(std::min<uint64_t>(n, end_ - pos_));
      pos_ += k;
      n -= k;
    }
    return true;
  }
  // Next whitespace-separated token; false at end of file.
  bool token(std::string& t) {
    t.clear();
    while (true) {
      if (pos_ == end_ && !fill()) return false;
      if (!std::isspace(buf_[pos_])) break;
      ++pos_;
    }
    while (true) {
      if (pos_ == end_ && !fill()) return true;
      uint8_t c = buf_[pos_];
      if (std::isspace(c)) return true;
      if (t.size() > 256) return true;  // absurdly long token: stop growing
      t.push_back(static_cast<char>(c));
      ++pos_;
    }
  }

 private:
  bool fill() {
    pos_ = 0;
    end_ = std::fread(buf_.data(), 1, buf_.size(), f_);
    return end_ > 0;
  }
  std::FILE* f_ = nullptr;
  std::vector<uint8_t> buf_;
  size_t pos_ = 0, end_ = 0;
};

double load(const uint8_t* p, PType t, bool swap) {
  uint8_t b[8];
  int n = kSize[t];
  if (swap)
    for (int i = 0; i < n; ++i) b[i] = p[n - 1 - i];
  else
    std::memcpy(b, p, n);
  switch (t) {
    case T_I8: return static_cast<int8_t>(b[0]);
    case T_U8: return b[0];
    case T_I16: { int16_t v; std::memcpy(&v, b, 2); return v; }
    case T_U16: { uint16_t v; std::memcpy(&v, b, 2); return v; }
    case T_I32: { int32_t v; std::memcpy(&v, b, 4); return v; }
    case T_U32: { uint32_t v; std::memcpy(&v, b, 4); return v; }
    case T_F32: { float v; std::memcpy(&v, b, 4); return v; }
    case T_F64: { double v; std::memcpy(&v, b, 8); return v; }
    default: return 0;
  }
}

template <class T>
T sat(double v) {
  if (!(v == v)) return 0;
  if (v <= static_cast<double>(std::numeric_limits<T>::lowest())) return std::numeric_limits<T>::lowest();
  if (v >= static_cast<double>(std::numeric_limits<T>::max())) return std::numeric_limits<T>::max();
  return static_cast<T>(std::nearbyint(v));
}

class PlyReader final : public PointReader {
 public:
  PlyReader(const std::string& path, bool scan_bounds) : path_(path) {
    try {
      open();
      if (scan_bounds) scan();
    } catch (...) {
      if (f_) std::fclose(f_);  // the destructor does not run when a constructor throws
      f_ = nullptr;
      throw;
    }
  }
  ~PlyReader() override {
    if (f_) std::fclose(f_);
  }
  const CloudHeader& header() const override { return hdr_; }
  uint64_t count() const { return count_; }
  uint64_t faces() const { return faces_; }

  size_t read(PointCloud& chunk, size_t max_points) override {
    size_t n = static_cast<size_t>(std::min<uint64_t>(max_points, count_ - next_));
    prepare(chunk, n);
    if (n) decode_into(chunk, 0, n);
    return n;
  }
  void rewind() override { seek_vertices(); }

  void prepare(PointCloud& c, size_t n) const {
    const PointCloud& p = hdr_.prototype;
    c.origin = p.origin;
    c.crs = p.crs;
    c.las = p.las;
    c.xyz.resize(n);
    auto col = [&](auto& v, bool present) {
      if (present) v.resize(n); else v.clear();
    };
    col(c.rgb, has_[R] || has_[G] || has_[B]);
    col(c.classification, has_[CLS]);
    col(c.intensity, has_[INTENS]);
    col(c.nir, has_[NIR]);
    col(c.return_number, has_[RET]);
    col(c.number_of_returns, has_[NRET]);
    col(c.flags, has_[FLAGS]);
    col(c.user_data, has_[USER]);
    col(c.scan_angle, has_[SCAN]);
    col(c.point_source_id, has_[PSID]);
    col(c.gps_time, has_[GPS]);
    c.extra.resize(p.extra.size());
    for (size_t k = 0; k < p.extra.size(); ++k) {
      c.extra[k].name = p.extra[k].name;
      c.extra[k].description = p.extra[k].description;
      c.extra[k].las_type = p.extra[k].las_type;
      c.extra[k].scale = 1.0;
      c.extra[k].offset = 0.0;
      c.extra[k].values.resize(n);
    }
  }

  void decode_into(PointCloud& c, size_t at, size_t n) {
    const Element& e = elems_[vidx_];
    std::vector<double> v(e.props.size());
    for (size_t i = 0; i < n; ++i) {
      if (!record(e, v.data())) {
        throw Error(path_, "file is truncated: vertex " + std::to_string(next_) + " of " + std::to_string(count_) +
                               " is missing");
      }
      const size_t j = at + i;
      double w[3] = {0, 0, 0};
      for (size_t k = 0; k < e.props.size(); ++k) {
        const Prop& p = e.props[k];
        const double x = v[k];
        switch (p.target) {
          case X: w[0] = x; break;
          case Y: w[1] = x; break;
          case Z: w[2] = x; break;
          case R: c.rgb[j][0] = rgb_value(p, x); break;
          case G: c.rgb[j][1] = rgb_value(p, x); break;
          case B: c.rgb[j][2] = rgb_value(p, x); break;
          case CLS: c.classification[j] = sat<uint8_t>(x); break;
          case INTENS: c.intensity[j] = sat<uint16_t>(x); break;
          case NIR: c.nir[j] = sat<uint16_t>(x); break;
          case RET: c.return_number[j] = sat<uint8_t>(x); break;
          case NRET: c.number_of_returns[j] = sat<uint8_t>(x); break;
          case FLAGS: c.flags[j] = sat<uint8_t>(x); break;
          case USER: c.user_data[j] = sat<uint8_t>(x); break;
          case SCAN: c.scan_angle[j] = sat<int16_t>(x); break;
          case PSID: c.point_source_id[j] = sat<uint16_t>(x); break;
          case GPS: c.gps_time[j] = x; break;
          case EXTRA: c.extra[p.extra].values[j] = x; break;
          default: break;
        }
      }
      if (!std::isfinite(w[0]) || !std::isfinite(w[1]) || !std::isfinite(w[2]))
        throw Error(path_, "vertex " + std::to_string(next_) + " has a NaN or infinite coordinate");
      const Eigen::Vector3d& o = sub_;  // origin, or 0 when the file stores local coordinates
      c.xyz[j] = Eigen::Vector3f(static_cast<float>(w[0] - o[0]), static_cast<float>(w[1] - o[1]),
                                 static_cast<float>(w[2] - o[2]));
      if (!c.xyz[j].allFinite())
        throw Error(path_, "vertex " + std::to_string(next_) + " lies too far from the others (beyond float range)");
      ++next_;
    }
  }

 private:
  static uint16_t rgb_value(const Prop& p, double x) {
    if (p.type == T_U8 || p.type == T_I8) return static_cast<uint16_t>(sat<uint8_t>(x) * 257);
    return sat<uint16_t>(x);
  }

  // Reads one record of element e; values of scalar properties into v.
  bool record(const Element& e, double* v) {
    if (fmt_ == ASCII) {
      for (size_t k = 0; k < e.props.size(); ++k) {
        const Prop& p = e.props[k];
        if (!in_.token(tok_)) return false;
        if (p.list) {
          double cnt = std::strtod(tok_.c_str(), nullptr);
          if (!(cnt >= 0 && cnt < 1e7)) throw Error(path_, "bad list length in element '" + e.name + "'");
          for (long q = 0; q < static_cast<long>(cnt); ++q)
            if (!in_.token(tok_)) return false;
          v[k] = 0;
          continue;
        }
        char* end = nullptr;
        v[k] = std::strtod(tok_.c_str(), &end);
        if (end == tok_.c_str())
          throw Error(path_, "bad number '" + tok_.substr(0, 32) + "' in element '" + e.name + "'");
      }
      return true;
    }
    const bool swap = (fmt_ == BBE) == host_le();
    uint8_t b[8];
    for (size_t k = 0; k < e.props.size(); ++k) {
      const Prop& p = e.props[k];
      if (p.list) {
        if (!in_.bytes(b, kSize[p.count_type])) return false;
        double cnt = load(b, p.count_type, swap);
        if (!(cnt >= 0)) throw Error(path_, "bad list length in element '" + e.name + "'");
        if (!in_.skip(static_cast<uint64_t>(cnt) * kSize[p.type])) return false;
        v[k] = 0;
        continue;
      }
      if (!in_.bytes(b, kSize[p.type])) return false;
      v[k] = load(b, p.type, swap);
    }
    return true;
  }

  void seek_vertices() {
    if (fseeko(f_, static_cast<off_t>(body_), SEEK_SET) != 0) throw Error(path_, "cannot seek");
    in_.reset(f_);
    next_ = 0;
    for (size_t k = 0; k < vidx_; ++k) {
      const Element& e = elems_[k];
      if (fmt_ != ASCII && e.fixed()) {
        if (!in_.skip(e.count * e.min_size()))
          throw Error(path_, "file is truncated (element '" + e.name + "' runs past the end)");
        continue;
      }
      std::vector<double> v(e.props.size());
      for (uint64_t r = 0; r < e.count; ++r)
        if (!record(e, v.data())) throw Error(path_, "file is truncated (element '" + e.name + "' runs past the end)");
    }
  }

  void open() {
    f_ = std::fopen(path_.c_str(), "rb");
    if (!f_) throw Error(path_, "cannot open: " + std::string(std::strerror(errno)));
    struct stat sb;
    if (fstat(fileno(f_), &sb) != 0) throw Error(path_, "cannot stat");
    if (S_ISDIR(sb.st_mode)) throw Error(path_, "is a folder, not a PLY file");
    const uint64_t fsize = static_cast<uint64_t>(sb.st_size);
    // Header lines.
    std::string line;
    auto getline = [&]() -> bool {
      line.clear();
      int ch;
      while ((ch = std::fgetc(f_)) != EOF) {
        if (ch == '\n') return true;
        if (line.size() > 65536) throw Error(path_, "PLY header line too long");
        line.push_back(static_cast<char>(ch));
      }
      if (!line.empty()) throw Error(path_, "file is truncated (PLY header ends mid-line)");
      return false;
    };
    auto strip = [](std::string& s) {
      while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
    };
    if (!getline()) throw Error(path_, "file is empty or truncated (no PLY header)");
    strip(line);
    if (line != "ply") throw Error(path_, "not a PLY file (wrong signature, expected \"ply\")");
    bool have_format = false, done = false;
    std::string version;
    bool origin_comment = false;
    Eigen::Vector3d origin(0, 0, 0);
    for (int lines = 0; lines < 100000 && getline(); ++lines) {
      strip(line);
      std::vector<std::string> w;
      {
        size_t i = 0;
        while (i < line.size()) {
          while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
          size_t b = i;
          while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
          if (i > b) w.push_back(line.substr(b, i - b));
        }
      }
      if (w.empty()) continue;
      if (w[0] == "end_header") {
        done = true;
        break;
      }
      if (w[0] == "comment" || w[0] == "obj_info") {
        if (w.size() == 5 && w[1] == "terraseg_origin") {
          for (int a = 0; a < 3; ++a) origin[a] = std::strtod(w[2 + a].c_str(), nullptr);
          if (origin.allFinite()) origin_comment = true;
        }
        if (w.size() >= 3 && w[1] == "crs") {
          size_t at = line.find("crs");
          hdr_.prototype.crs = las::crs_from_wkt(line.substr(at + 4));
        }
        continue;
      }
      if (w[0] == "format") {
        if (w.size() < 3) throw Error(path_, "bad PLY format line");
        if (w[1] == "ascii") fmt_ = ASCII;
        else if (w[1] == "binary_little_endian") fmt_ = BLE;
        else if (w[1] == "binary_big_endian") fmt_ = BBE;
        else throw Error(path_, "unknown PLY format '" + w[1].substr(0, 40) + "'");
        version = w[1] + " " + w[2];
        have_format = true;
        continue;
      }
      if (w[0] == "element") {
        if (w.size() < 3) throw Error(path_, "bad PLY element line");
        Element e;
        e.name = w[1];
        char* end = nullptr;
        errno = 0;
        unsigned long long c = std::strtoull(w[2].c_str(), &end, 10);
        if (*end || errno || w[2][0] == '-') throw Error(path_, "bad element count '" + w[2].substr(0, 40) + "'");
        e.count = c;
        elems_.push_back(std::move(e));
        continue;
      }
      if (w[0] == "property") {
        if (elems_.empty()) throw Error(path_, "PLY property before any element");
        Prop p;
        if (w.size() >= 5 && w[1] == "list") {
          p.list = true;
          p.count_type = parse_type(w[2]);
          p.type = parse_type(w[3]);
          p.name = w[4];
          if (p.count_type == T_NONE || p.type == T_NONE || p.count_type == T_F32 || p.count_type == T_F64)
            throw Error(path_, "bad PLY list property '" + p.name.substr(0, 40) + "'");
        } else if (w.size() >= 3) {
          p.type = parse_type(w[1]);
          p.name = w[2];
          if (p.type == T_NONE) throw Error(path_, "unknown PLY property type '" + w[1].substr(0, 40) + "'");
        } else {
          throw Error(path_, "bad PLY property line");
        }
        elems_.back().props.push_back(std::move(p));
        continue;
      }
      throw Error(path_, "unexpected PLY header line '" + line.substr(0, 60) + "'");
    }
    if (!done) throw Error(path_, "file is truncated (PLY header has no end_header)");
    if (!have_format) throw Error(path_, "PLY header has no format line");
    body_ = static_cast<uint64_t>(ftello(f_));

    vidx_ = elems_.size();
    for (size_t k = 0; k < elems_.size(); ++k) {
      if (elems_[k].name == "vertex" && vidx_ == elems_.size()) vidx_ = k;
      if (elems_[k].name == "face") faces_ = elems_[k].count;
    }
    if (vidx_ == elems_.size()) throw Error(path_, "PLY has no vertex element");
    Element& ve = elems_[vidx_];
    count_ = ve.count;

    // Size check: the header's counts against the bytes that follow it.
    {
      const uint64_t avail = fsize - body_;
      __uint128_t need = 0;
      for (size_t k = 0; k <= vidx_; ++k) {
        uint64_t per = fmt_ == ASCII ? 2 * elems_[k].props.size() : elems_[k].min_size();
        need += static_cast<__uint128_t>(elems_[k].count) * per;
      }
      if (fmt_ == ASCII && need > 0) need -= 1;  // last value needs no separator
      if (need > avail)
        throw Error(path_, "header says " + std::to_string(count_) + " vertices, but the file holds only " +
                               std::to_string(avail) + " bytes after the header (truncated file or wrong count)");
    }

    // Property mapping.
    PointCloud& proto = hdr_.prototype;
    bool xyz_double = false;
    for (auto& p : ve.props) {
      const std::string n = lower(p.name);
      if (p.list) continue;
      Target t = EXTRA;
      if (n == "x") t = X;
      else if (n == "y") t = Y;
      else if (n == "z") t = Z;
      else if (n == "red" || n == "r" || n == "diffuse_red") t = R;
      else if (n == "green" || n == "g" || n == "diffuse_green") t = G;
      else if (n == "blue" || n == "b" || n == "diffuse_blue") t = B;
      else if (n == "class" || n == "label" || n == "classification" || n == "scalar_classification") t = CLS;
      else if ((n == "intensity" || n == "scalar_intensity") && kSize[p.type] <= 2 && p.type != T_I8 && p.type != T_I16) t = INTENS;
      else if (n == "nir") t = NIR;
      else if (n == "return_number") t = RET;
      else if (n == "number_of_returns") t = NRET;
      else if (n == "las_flags") t = FLAGS;
      else if (n == "user_data") t = USER;
      else if (n == "scan_angle") t = SCAN;
      else if (n == "point_source_id") t = PSID;
      else if (n == "gps_time") t = GPS;
      if (t != EXTRA && has_[t]) t = EXTRA;  // duplicate name: keep as an extra dim
      if (t == X || t == Y || t == Z) xyz_double = xyz_double || p.type == T_F64;
      if (t == EXTRA) {
        if (proto.find_extra(p.name)) {
          t = SKIP;
        } else {
          p.extra = static_cast<int>(proto.extra.size());
          ExtraDim d;
          d.name = p.name;
          d.las_type = kLasType[p.type];
          proto.extra.push_back(std::move(d));
        }
      }
      p.target = t;
      if (t != EXTRA && t != SKIP) has_[t] = true;
    }
    if (!has_[X] || !has_[Y] || !has_[Z]) throw Error(path_, "PLY vertex element has no x/y/z properties");

    if (origin_comment) {
      proto.origin = origin;
    } else if (xyz_double && count_ > 0) {
      // Double x/y/z: one pass for the bounds. Values that are all exactly
      // floats (a float cloud written as double) keep origin 0 so they read
      // back bit for bit; otherwise the origin is the rounded bounds centre.
      seek_vertices();
      std::vector<double> v(ve.props.size());
      Eigen::Vector3d mn = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), mx = -mn;
      bool float_exact = true;
      for (uint64_t r = 0; r < count_; ++r) {
        if (!record(ve, v.data())) throw Error(path_, "file is truncated: vertex " + std::to_string(r) + " of " + std::to_string(count_) + " is missing");
        for (size_t k = 0; k < ve.props.size(); ++k) {
          const Target t = ve.props[k].target;
          int a = t == X ? 0 : t == Y ? 1 : t == Z ? 2 : -1;
          if (a < 0) continue;
          if (!std::isfinite(v[k])) throw Error(path_, "vertex " + std::to_string(r) + " has a NaN or infinite coordinate");
          mn[a] = std::min(mn[a], v[k]);
          mx[a] = std::max(mx[a], v[k]);
          if (float_exact && static_cast<double>(static_cast<float>(v[k])) != v[k]) float_exact = false;
        }
      }
      if (!float_exact)
        for (int a = 0; a < 3; ++a) proto.origin[a] = std::round(0.5 * (mn[a] + mx[a]));
      hdr_.min = mn;
      hdr_.max = mx;
      hdr_.bounds_valid = true;
    }
    proto.las.valid = false;
    sub_ = origin_comment ? Eigen::Vector3d::Zero() : proto.origin;
    seek_vertices();

    hdr_.crs = proto.crs;
    hdr_.format = FileFormat::ply;
    hdr_.point_count = count_;
    hdr_.version = version;
    hdr_.point_format = -1;
    hdr_.has_rgb = has_[R] || has_[G] || has_[B];
    hdr_.has_nir = has_[NIR];
    hdr_.has_classification = has_[CLS];
    hdr_.has_intensity = has_[INTENS];
    hdr_.has_gps_time = has_[GPS];
    for (const auto& e : proto.extra) hdr_.extra_names.push_back(e.name);
  }

  void scan() {
    if (count_ == 0 || hdr_.bounds_valid) return;
    PointCloud c;
    Eigen::Vector3d mn = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d mx = -mn;
    while (read(c, 1 << 18)) {
      Eigen::Vector3d a, b;
      c.bounds(a, b);
      mn = mn.cwiseMin(a);
      mx = mx.cwiseMax(b);
    }
    hdr_.min = mn;
    hdr_.max = mx;
    hdr_.bounds_valid = true;
    rewind();
  }

  std::string path_;
  std::FILE* f_ = nullptr;
  In in_;
  std::string tok_;
  Fmt fmt_ = ASCII;
  std::vector<Element> elems_;
  size_t vidx_ = 0;
  uint64_t body_ = 0, count_ = 0, next_ = 0, faces_ = 0;
  bool has_[SKIP + 1] = {false};
  Eigen::Vector3d sub_{0, 0, 0};
  CloudHeader hdr_;
};

// ---------------------------------------------------------------- writer
struct OutProp {
  std::string name;
  PType type;
  Target target;
  int extra = -1;
  int scale257 = 0;
};

class PlyWriter final : public PointWriter {
 public:
  PlyWriter(const std::string& path, const PointCloud& proto, const WriteOptions& opt, int64_t known)
      : path_(path), out_(path), binary_(opt.ply_binary), dbl_(opt.ply_double), known_(known) {
    // A zero-point prototype without a LAS header fixes no columns: the first
    // chunk does (colour then as ushort, since later chunks are unknown).
    if (proto.empty() && !proto.las.valid) {
      pending_ = proto.empty_like();
      return;
    }
    init(proto, true);
  }

 private:
  void init(const PointCloud& proto, bool detect_8bit) {
    inited_ = true;
    const std::string& path = path_;
    origin_ = proto.origin;
    PType ct = dbl_ ? T_F64 : T_F32;
    props_.push_back({"x", ct, X});
    props_.push_back({"y", ct, Y});
    props_.push_back({"z", ct, Z});
    // A zero-point prototype read from a LAS header stands for the columns of its point format.
    const bool las_proto = proto.empty() && proto.las.valid;
    const int lf = proto.las.point_format;
    const bool all_las = las_proto;  // formats 0-10 all carry these
    const bool las_rgb = las_proto && (lf == 2 || lf == 3 || lf == 5 || lf == 7 || lf == 8 || lf == 10);
    const bool las_nir = las_proto && (lf == 8 || lf == 10);
    const bool las_gps = las_proto && lf != 0 && lf != 2;
    if (!proto.rgb.empty() || las_rgb) {
      bool eight = !proto.rgb.empty() && detect_8bit;
      for (const auto& c : proto.rgb)
        if (c[0] % 257 || c[1] % 257 || c[2] % 257) {
          eight = false;
          break;
        }
      PType t = eight ? T_U8 : T_U16;
      props_.push_back({"red", t, R, -1, eight});
      props_.push_back({"green", t, G, -1, eight});
      props_.push_back({"blue", t, B, -1, eight});
    }
    if (!proto.classification.empty() || all_las) props_.push_back({"classification", T_U8, CLS});
    if (!proto.intensity.empty() || all_las) props_.push_back({"intensity", T_U16, INTENS});
    if (!proto.nir.empty() || las_nir) props_.push_back({"nir", T_U16, NIR});
    if (!proto.return_number.empty() || all_las) props_.push_back({"return_number", T_U8, RET});
    if (!proto.number_of_returns.empty() || all_las) props_.push_back({"number_of_returns", T_U8, NRET});
    if (!proto.flags.empty() || all_las) props_.push_back({"las_flags", T_U8, FLAGS});
    if (!proto.user_data.empty() || all_las) props_.push_back({"user_data", T_U8, USER});
    if (!proto.scan_angle.empty() || all_las) props_.push_back({"scan_angle", T_I16, SCAN});
    if (!proto.point_source_id.empty() || all_las) props_.push_back({"point_source_id", T_U16, PSID});
    if (!proto.gps_time.empty() || las_gps) props_.push_back({"gps_time", T_F64, GPS});
    for (size_t k = 0; k < proto.extra.size(); ++k) {
      const ExtraDim& e = proto.extra[k];
      std::string n = e.name;
      for (auto& ch : n)
        if (std::isspace(static_cast<unsigned char>(ch))) ch = '_';
      if (n.empty()) n = "extra_" + std::to_string(k);
      bool scaled = e.scale != 1.0 || e.offset != 0.0;
      props_.push_back({n, scaled ? T_F64 : ply_type_of_las(e.las_type), EXTRA, static_cast<int>(k)});
      extra_names_.push_back(e.name);
    }
    rec_ = 0;
    for (const auto& p : props_) rec_ += kSize[p.type];

    f_ = std::fopen(out_.temp_path().c_str(), "wb");
    if (!f_) throw Error(path, "cannot create output: " + std::string(std::strerror(errno)));
    std::setvbuf(f_, nullptr, _IOFBF, 1 << 20);
    std::string h = "ply\nformat ";
    h += binary_ ? "binary_little_endian 1.0\n" : "ascii 1.0\n";
    h += "comment written by terraseg\n";
    if (!dbl_) {
      char b[160];
      std::snprintf(b, sizeof b, "comment terraseg_origin %.17g %.17g %.17g\n", origin_[0], origin_[1], origin_[2]);
      h += b;
    }
    if (!proto.crs.wkt.empty()) {
      std::string w = proto.crs.wkt;
      for (auto& ch : w)
        if (ch == '\n' || ch == '\r') ch = ' ';
      h += "comment crs " + w + "\n";
    }
    h += "element vertex ";
    count_pos_ = h.size();
    if (known_ >= 0)
      h += std::to_string(known_);
    else
      h += std::string(20, '0');
    h += "\n";
    for (const auto& p : props_) h += std::string("property ") + kTypeName[p.type] + " " + p.name + "\n";
    h += "end_header\n";
    try {
      put(h.data(), h.size());
    } catch (...) {
      std::fclose(f_);
      f_ = nullptr;
      throw;
    }
  }

 public:
  ~PlyWriter() override {
    if (f_) std::fclose(f_);
  }

  void write(const PointCloud& c) override {
    if (closed_) throw Error(path_, "write after close");
    const size_t n = c.size();
    if (n == 0) return;
    c.validate(path_);
    if (!inited_) init(las::layout_of_first(pending_, c), false);
    std::vector<const ExtraDim*> ex(extra_names_.size());
    for (size_t k = 0; k < ex.size(); ++k) ex[k] = c.find_extra(extra_names_[k]);
    const Eigen::Vector3d shift = c.origin - origin_;
    char tmp[64];
    std::string line;
    const size_t block = 1 << 16;  // encode in blocks: memory stays small for any chunk size
    for (size_t b0 = 0; b0 < n; b0 += block) {
      const size_t b1 = std::min(n, b0 + block);
      buf_.clear();
      if (binary_) buf_.resize((b1 - b0) * rec_);
      uint8_t* p = buf_.data();
      for (size_t i = b0; i < b1; ++i) {
        line.clear();
        for (const auto& q : props_) {
          double v = 0;
          switch (q.target) {
            case X: case Y: case Z: {
              int a = q.target == X ? 0 : q.target == Y ? 1 : 2;
              v = dbl_ ? c.origin[a] + static_cast<double>(c.xyz[i][a]) : shift[a] + static_cast<double>(c.xyz[i][a]);
              break;
            }
            case R: case G: case B: {
              int a = q.target == R ? 0 : q.target == G ? 1 : 2;
              v = c.rgb.empty() ? 0 : c.rgb[i][a];
              if (q.scale257) v = std::floor(v / 257.0 + 0.5);
              break;
            }
            case CLS: v = c.classification.empty() ? 0 : c.classification[i]; break;
            case INTENS: v = c.intensity.empty() ? 0 : c.intensity[i]; break;
            case NIR: v = c.nir.empty() ? 0 : c.nir[i]; break;
            case RET: v = c.return_number.empty() ? 0 : c.return_number[i]; break;
            case NRET: v = c.number_of_returns.empty() ? 0 : c.number_of_returns[i]; break;
            case FLAGS: v = c.flags.empty() ? 0 : c.flags[i]; break;
            case USER: v = c.user_data.empty() ? 0 : c.user_data[i]; break;
            case SCAN: v = c.scan_angle.empty() ? 0 : c.scan_angle[i]; break;
            case PSID: v = c.point_source_id.empty() ? 0 : c.point_source_id[i]; break;
            case GPS: v = c.gps_time.empty() ? 0 : c.gps_time[i]; break;
            case EXTRA: v = ex[q.extra] ? ex[q.extra]->values[i] : 0; break;
            default: break;
          }
          if (binary_) {
            store(p, q.type, v);
            p += kSize[q.type];
          } else {
            if (q.type == T_F64)
              std::snprintf(tmp, sizeof tmp, "%.17g", v);
            else if (q.type == T_F32)
              std::snprintf(tmp, sizeof tmp, "%.9g", static_cast<double>(static_cast<float>(v)));
            else
              std::snprintf(tmp, sizeof tmp, "%lld", static_cast<long long>(std::llround(v)));
            if (!line.empty()) line += ' ';
            line += tmp;
          }
        }
        if (!binary_) {
          line += '\n';
          put(line.data(), line.size());
        }
      }
      if (binary_) put(buf_.data(), buf_.size());
    }
    count_ += n;
  }

  void close() override {
    if (closed_) return;
    if (!inited_) init(pending_, false);
    if (!f_) throw Error(path_, "writer already failed");
    if (known_ >= 0) {
      if (static_cast<uint64_t>(known_) != count_)
        throw Error(path_, "wrote " + std::to_string(count_) + " points, header announced " + std::to_string(known_));
    } else {
      char b[32];
      std::snprintf(b, sizeof b, "%020llu", static_cast<unsigned long long>(count_));
      if (fseeko(f_, static_cast<off_t>(count_pos_), SEEK_SET) != 0) throw Error(path_, "cannot seek");
      put(b, 20);
    }
    if (std::fflush(f_) != 0 || std::ferror(f_)) throw Error(path_, "write failed: " + std::string(std::strerror(errno)));
    int rc = std::fclose(f_);
    f_ = nullptr;
    if (rc != 0) throw Error(path_, "write failed: " + std::string(std::strerror(errno)));
    out_.commit();
    closed_ = true;
  }

 private:
  static void store(uint8_t* p, PType t, double v) {
    switch (t) {
      case T_I8: { int8_t x = sat<int8_t>(v); std::memcpy(p, &x, 1); break; }
      case T_U8: { uint8_t x = sat<uint8_t>(v); std::memcpy(p, &x, 1); break; }
      case T_I16: { int16_t x = sat<int16_t>(v); std::memcpy(p, &x, 2); break; }
      case T_U16: { uint16_t x = sat<uint16_t>(v); std::memcpy(p, &x, 2); break; }
      case T_I32: { int32_t x = sat<int32_t>(v); std::memcpy(p, &x, 4); break; }
      case T_U32: { uint32_t x = sat<uint32_t>(v); std::memcpy(p, &x, 4); break; }
      case T_F32: { float x = static_cast<float>(v); std::memcpy(p, &x, 4); break; }
      case T_F64: std::memcpy(p, &v, 8); break;
      default: break;
    }
  }
  void put(const void* d, size_t n) {
    if (std::fwrite(d, 1, n, f_) != n) throw Error(path_, "write failed: " + std::string(std::strerror(errno)));
  }

  std::string path_;
  AtomicFile out_;
  PointCloud pending_;
  bool inited_ = false;
  std::FILE* f_ = nullptr;
  bool binary_, dbl_;
  int64_t known_;
  Eigen::Vector3d origin_;
  std::vector<OutProp> props_;
  std::vector<std::string> extra_names_;
  size_t rec_ = 0, count_pos_ = 0;
  uint64_t count_ = 0;
  std::vector<uint8_t> buf_;
  bool closed_ = false;
};

}  // namespace

std::unique_ptr<PointReader> open_ply_reader(const std::string& path, bool scan_bounds) {
  return std::make_unique<PlyReader>(path, scan_bounds);
}

PointCloud read_ply(const std::string& path) {
  PlyReader r(path, false);
  const uint64_t n = r.count();
  if (n == 0) throw Error(path, "file has no points");
  PointCloud c;
  r.prepare(c, static_cast<size_t>(n));
  r.decode_into(c, 0, static_cast<size_t>(n));
  return c;
}

uint64_t ply_face_count(const std::string& path) {
  PlyReader r(path, false);
  return r.faces();
}

std::unique_ptr<PointWriter> open_ply_writer(const std::string& path, const PointCloud& prototype,
                                             const WriteOptions& opt, int64_t known_count) {
  return std::make_unique<PlyWriter>(path, prototype, opt, known_count);
}

bool has_faces(const std::string& path) {
  try {
    return ply_face_count(path) > 0;
  } catch (const Error&) {
    return false;  // not a valid PLY header: the point reader reports why
  }
}

}  // namespace terraseg::ply
