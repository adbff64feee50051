#include "data/synth/render.hpp"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"
#include "data/io/io.hpp"

namespace terraseg {

namespace {
constexpr double kPi = 3.14159265358979323846;
const std::array<uint8_t, 3> kGroundC{176, 138, 92}, kBuildingC{214, 62, 48}, kTreeC{52, 150, 58},
    kOtherC{150, 150, 160}, kBackground{250, 250, 250};

std::array<uint8_t, 3> class_colour(uint8_t cls) {
  switch (cls) {
    case kGround: return kGroundC;
    case kBuilding: return kBuildingC;
    case kTree: return kTreeC;
    default: return kOtherC;
  }
}
std::array<uint8_t, 3> toward_white(const std::array<uint8_t, 3>& c, double t) {
  return {uint8_t(c[0] + (255 - c[0]) * t), uint8_t(c[1] + (255 - c[1]) * t), uint8_t(c[2] + (255 - c[2]) * t)};
}
// Turbo-like ramp (blue -> cyan -> green -> yellow -> red).
std::array<uint8_t, 3> ramp(double t) {
  t = std::clamp(t, 0.0, 1.0);
  static const double k[6][3] = {{48, 18, 59}, {40, 120, 240}, {30, 210, 180}, {150, 240, 60}, {250, 180, 40},
                                 {180, 20, 10}};
  double f = t * 5;
  int i = std::min(4, int(f));
  double a = f - i;
  return {uint8_t(k[i][0] + (k[i + 1][0] - k[i][0]) * a), uint8_t(k[i][1] + (k[i + 1][1] - k[i][1]) * a),
          uint8_t(k[i][2] + (k[i + 1][2] - k[i][2]) * a)};
}

struct Scan {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
  Eigen::Vector3d max = Eigen::Vector3d::Constant(std::numeric_limits<double>::lowest());
  int64_t n = 0;
  uint16_t rgb_max = 0;
  std::vector<float> zs;  // a sample of z (metres) for the height ramp
  double mx = 1, mz = 1;
  void add(const PointCloud& c) {
    mx = c.xy_metres_per_unit(), mz = c.z_metres_per_unit();
    for (size_t i = 0; i < c.size(); ++i) {
      Eigen::Vector3d w = c.world(i);
      w.x() *= mx, w.y() *= mx, w.z() *= mz;
      min = min.cwiseMin(w), max = max.cwiseMax(w);
      if (((n + int64_t(i)) & 63) == 0) zs.push_back(float(w.z()));
    }
    if (c.has_rgb())
      for (const auto& q : c.rgb) rgb_max = std::max({rgb_max, q[0], q[1], q[2]});
    n += int64_t(c.size());
  }
};

class Raster {
 public:
  Raster(const Scan& s, const RenderConfig& cfg) : cfg_(cfg), mx_(s.mx), mz_(s.mz) {
    if (s.n == 0) throw Error("render", "no points");
    lut_ = cfg.classes.make_lut();
    rgb_div_ = s.rgb_max <= 255 ? 1.0 : 257.0;
    std::vector<float> zs = s.zs;
    std::sort(zs.begin(), zs.end());
    z_lo_ = zs.empty() ? s.min.z() : zs[size_t(0.01 * (zs.size() - 1))];
    z_hi_ = zs.empty() ? s.max.z() : zs[size_t(0.99 * (zs.size() - 1))];
    if (z_hi_ <= z_lo_) z_hi_ = z_lo_ + 1;
    centre_ = 0.5 * (s.min + s.max);
    top_ = cfg.view == "top";
    double a = cfg.azimuth * kPi / 180, e = cfg.elevation * kPi / 180;
    right_ = Eigen::Vector2d(std::cos(a), -std::sin(a));
    fwd_ = Eigen::Vector2d(std::sin(a), std::cos(a));
    ce_ = std::cos(e), se_ = std::sin(e);
    // projected extent
    double u0 = 1e300, u1 = -1e300, v0 = 1e300, v1 = -1e300;
    for (int k = 0; k < 8; ++k) {
      Eigen::Vector3d p((k & 1) ? s.max.x() : s.min.x(), (k & 2) ? s.max.y() : s.min.y(),
                        (k & 4) ? s.max.z() : s.min.z());
      double u, v, d;
      project(p - centre_, u, v, d);
      u0 = std::min(u0, u), u1 = std::max(u1, u), v0 = std::min(v0, v), v1 = std::max(v1, v);
    }
    double span_u = std::max(u1 - u0, 1e-3), span_v = std::max(v1 - v0, 1e-3);
    W_ = cfg.width;
    pix_ = span_u / (W_ - 1);
    H_ = std::clamp(int(std::ceil(span_v / pix_)) + 1, 8, 16384);
    u0_ = u0, v1_ = v1;
    depth_.assign(size_t(W_) * H_, std::numeric_limits<float>::max());
    col_.assign(size_t(W_) * H_ * 3, 0);
    // splat radius: ~points per pixel of footprint
    double area_px = (s.max.x() - s.min.x()) * (s.max.y() - s.min.y()) / (pix_ * pix_);
    double ppp = double(s.n) / std::max(1.0, area_px);
    radius_ = cfg.point_radius > 0 ? int(std::lround(cfg.point_radius))
                                   : std::clamp(int(std::lround(0.75 / std::sqrt(std::max(ppp, 1e-6)) - 0.3)), 0, 8);
    // oblique views see walls at grazing angles, where points are sparser on screen
    if (!top_ && cfg.point_radius <= 0) radius_ = std::max(radius_ + (ppp < 4 ? 1 : 0), 1);
  }

  void project(const Eigen::Vector3d& p, double& u, double& v, double& depth) const {
    if (top_) {
      u = p.x(), v = p.y(), depth = -p.z();
      return;
    }
    double f = p.x() * fwd_.x() + p.y() * fwd_.y();
    u = p.x() * right_.x() + p.y() * right_.y();
    v = p.z() * ce_ + f * se_;
    depth = f * ce_ - p.z() * se_;
  }

  void add(const PointCloud& c, const PointCloud* truth, RenderStats& st) {
    const bool has_cls = c.has_classification();
    const bool has_rgb = c.rgb_nonzero();
    for (size_t i = 0; i < c.size(); ++i) {
      Eigen::Vector3d w = c.world(i);
      w.x() *= mx_, w.y() *= mx_, w.z() *= mz_;
      std::array<uint8_t, 3> col;
      uint8_t pred = has_cls ? lut_[c.classification[i]] : uint8_t(kIgnore);
      if (cfg_.color == "class") {
        col = class_colour(pred);
      } else if (cfg_.color == "rgb") {
        if (has_rgb)
          col = {uint8_t(std::min(255.0, c.rgb[i][0] / rgb_div_)), uint8_t(std::min(255.0, c.rgb[i][1] / rgb_div_)),
                 uint8_t(std::min(255.0, c.rgb[i][2] / rgb_div_))};
        else
          col = ramp((w.z() - z_lo_) / (z_hi_ - z_lo_));
      } else if (cfg_.color == "height") {
        col = ramp((w.z() - z_lo_) / (z_hi_ - z_lo_));
      } else {  // error
        uint8_t t = truth && truth->has_classification() ? lut_[truth->classification[i]] : uint8_t(kIgnore);
        if (t == kIgnore) {
          col = {232, 232, 236};
        } else {
          st.compared++;
          if (pred == t) {
            col = toward_white(class_colour(t), 0.72);
          } else {
            st.errors++;
            col = pred == kIgnore ? std::array<uint8_t, 3>{20, 20, 20} : class_colour(pred);
          }
        }
      }
      double u, v, d;
      project(w - centre_, u, v, d);
      double px = (u - u0_) / pix_, py = (v1_ - v) / pix_;
      int cx = int(std::lround(px)), cy = int(std::lround(py));
      for (int dy = -radius_; dy <= radius_; ++dy)
        for (int dx = -radius_; dx <= radius_; ++dx) {
          if (dx * dx + dy * dy > radius_ * radius_ + radius_) continue;
          int x = cx + dx, y = cy + dy;
          if (x < 0 || y < 0 || x >= W_ || y >= H_) continue;
          size_t k = size_t(y) * W_ + x;
          if (float(d) < depth_[k]) {
            depth_[k] = float(d);
            col_[3 * k] = col[0], col_[3 * k + 1] = col[1], col_[3 * k + 2] = col[2];
          }
        }
    }
    st.points += int64_t(c.size());
  }

  // Fills isolated empty pixels (sparse clouds) from their nearest filled neighbour.
  void fill_holes() {
    const float empty = std::numeric_limits<float>::max();
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<float> nd = depth_;
      std::vector<uint8_t> nc = col_;
      for (int y = 1; y + 1 < H_; ++y)
        for (int x = 1; x + 1 < W_; ++x) {
          size_t k = size_t(y) * W_ + x;
          if (depth_[k] != empty) continue;
          int filled = 0;
          size_t best = 0;
          float bd = empty;
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              size_t kk = size_t(y + dy) * W_ + x + dx;
              if (depth_[kk] == empty) continue;
              ++filled;
              if (depth_[kk] < bd) bd = depth_[kk], best = kk;
            }
          if (filled >= 5) {
            nd[k] = bd;
            for (int c = 0; c < 3; ++c) nc[3 * k + c] = col_[3 * best + c];
          }
        }
      depth_.swap(nd);
      col_.swap(nc);
    }
  }

  Image finish() {
    fill_holes();
    Image img;
    img.width = W_, img.height = H_;
    img.rgb.assign(size_t(W_) * H_ * 3, 0);
    const float empty = std::numeric_limits<float>::max();
    // Eye-dome lighting: darken pixels that are farther than their neighbours.
    const int offs[8][2] = {{2, 0}, {-2, 0}, {0, 2}, {0, -2}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1}};
    const double scale = 1.0 / std::max(pix_, 1e-6);
    for (int y = 0; y < H_; ++y)
      for (int x = 0; x < W_; ++x) {
        size_t k = size_t(y) * W_ + x;
        if (depth_[k] == empty) {
          img.set(x, y, kBackground);
          continue;
        }
        double shade = 1.0;
        if (cfg_.shade) {
          double resp = 0;
          for (const auto& o : offs) {
            int xx = x + o[0], yy = y + o[1];
            if (xx < 0 || yy < 0 || xx >= W_ || yy >= H_) continue;
            float dn = depth_[size_t(yy) * W_ + xx];
            if (dn == empty) continue;
            resp += std::max(0.0, double(depth_[k] - dn) * scale);
          }
          shade = std::exp(-0.35 * resp / 8.0 * 4.0);
          shade = 0.35 + 0.65 * shade;
        }
        img.set(x, y, {uint8_t(col_[3 * k] * shade), uint8_t(col_[3 * k + 1] * shade), uint8_t(col_[3 * k + 2] * shade)});
      }
    return img;
  }

 private:
  const RenderConfig& cfg_;
  double mx_, mz_;
  std::array<uint8_t, 256> lut_{};
  double rgb_div_ = 257;
  double z_lo_ = 0, z_hi_ = 1;
  Eigen::Vector3d centre_;
  bool top_ = true;
  Eigen::Vector2d right_, fwd_;
  double ce_ = 1, se_ = 0;
  int W_ = 0, H_ = 0, radius_ = 0;
  double pix_ = 1, u0_ = 0, v1_ = 0;
  std::vector<float> depth_;
  std::vector<uint8_t> col_;
};

void check_truth(const PointCloud& pred, const PointCloud& truth, size_t offset, const std::string& where) {
  if (truth.size() != pred.size()) throw Error(where, "truth has a different number of points");
  for (size_t i = 0; i < pred.size(); i += 97) {
    Eigen::Vector3d d = pred.world(i) - truth.world(i);
    if (d.cwiseAbs().maxCoeff() > 0.01)
      throw Error(where, "truth point " + std::to_string(offset + i) +
                             " is not at the same place as the input's (points must correspond by order)");
  }
}
}  // namespace

void write_png(const Image& img, const std::string& path) {
  if (img.width <= 0 || img.height <= 0 || img.rgb.size() != size_t(img.width) * img.height * 3)
    throw Error(path, "bad image buffer");
  AtomicFile out(path);
  FILE* f = std::fopen(out.temp_path().c_str(), "wb");
  if (!f) throw Error(path, "cannot create file");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    std::fclose(f);
    throw Error(path, "libpng init failed");
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(f);
    throw Error(path, "PNG write failed");
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, png_uint_32(img.width), png_uint_32(img.height), 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < img.height; ++y)
    png_write_row(png, const_cast<png_bytep>(img.rgb.data() + size_t(y) * img.width * 3));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  if (std::fclose(f) != 0) throw Error(path, "write failed");
  out.commit();
}

Image read_png(const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw Error(path, "cannot open file");
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info) {
    std::fclose(f);
    throw Error(path, "libpng init failed");
  }
  Image img;
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    std::fclose(f);
    throw Error(path, "not a readable PNG");
  }
  png_init_io(png, f);
  png_read_info(png, info);
  png_set_strip_16(png);
  png_set_strip_alpha(png);
  png_set_palette_to_rgb(png);
  png_set_gray_to_rgb(png);
  png_read_update_info(png, info);
  img.width = int(png_get_image_width(png, info));
  img.height = int(png_get_image_height(png, info));
  img.rgb.resize(size_t(img.width) * img.height * 3);
  for (int y = 0; y < img.height; ++y) png_read_row(png, img.rgb.data() + size_t(y) * img.width * 3, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  std::fclose(f);
  return img;
}

Image render_cloud(const PointCloud& cloud, const RenderConfig& cfg, const PointCloud* truth, RenderStats* stats) {
  if (cfg.color == "error" && !truth) throw Error("render", "color 'error' needs a truth cloud");
  if (truth) check_truth(cloud, *truth, 0, "render truth");
  Scan s;
  s.add(cloud);
  Raster r(s, cfg);
  RenderStats st;
  r.add(cloud, truth, st);
  if (stats) *stats = st;
  return r.finish();
}

RenderStats render_file(const std::string& input, const std::string& output_png, const RenderConfig& cfg,
                        const std::string& truth) {
  if (cfg.color == "error" && truth.empty()) throw Error(input, "--color error needs --truth");
  const size_t chunk_n = 1000000;
  Scan s;
  {
    auto rd = open_reader(input);
    PointCloud c;
    while (rd->read(c, chunk_n)) s.add(c);
  }
  Raster r(s, cfg);
  RenderStats st;
  auto rd = open_reader(input);
  std::unique_ptr<PointReader> tr;
  if (!truth.empty()) tr = open_reader(truth);
  PointCloud c, t;
  size_t offset = 0;
  while (size_t n = rd->read(c, chunk_n)) {
    if (tr) {
      size_t m = tr->read(t, n);
      if (m != n) throw Error(truth, "truth has fewer points than " + input);
      check_truth(c, t, offset, truth);
    }
    r.add(c, tr ? &t : nullptr, st);
    offset += n;
  }
  if (tr && tr->read(t, 1) != 0) throw Error(truth, "truth has more points than " + input);
  write_png(r.finish(), output_png);
  return st;
}

}  // namespace terraseg
