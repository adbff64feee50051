// terraseg-bench-repro-pictures: pictures of a fusion benchmark pair at every
// step of the pipeline (used by experiments/reproduce.sh, part "fusion").
//
//   terraseg-bench-repro-pictures --uav U.las --city C.las --out DIR
//       [--truth T.las] [--config fuse.yaml] [--set key=value]... [--width 900] [--gap-scale 1.0]
//
// Runs terraseg-fuse's pipeline (fusion::fuse, same config handling as
// terraseg-fuse) once, then for every recorded stage (before_coarse,
// after_coarse, after_icp_full, after_icp_crop, after_ground, after_nonrigid)
// moves the UAV cloud by that stage's composed transform (+ the vertical field
// for after_nonrigid) and writes
//   DIR/pair_<k>_<stage>.png  the pair: top view (city grey, UAV orange at 55 %
//                             opacity, footprint outline) above a side profile
//                             of a strip through the footprint centre (+-1.5 m,
//                             or +-2 UAV point spacings; city blue, UAV orange;
//                             vertical axis exaggerated, 1st-99th percentile z
//                             range printed in the title)
//   DIR/seam_<k>_<stage>.png  seam-gap heat map: per ground cell, UAV ground z
//                             minus city ground z (blue below, white 0, red
//                             above, saturating at +-gap_scale m; a colour bar
//                             at the bottom), footprint outline black; cells
//                             beyond the border band (interior) 8 % darker
// and prints one table row per stage: this tool's recomputed border-band seam
// gap (all UAV ground points, not downsampled) beside the pipeline's own
// (downsampled ground), and, with --truth, the RMSE of the moved UAV points
// against the truth (same order). The two seam-gap columns are a baseline
// check of how the stage transforms are applied here.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "data/cli/cli_util.hpp"
#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "data/synth/render.hpp"
#include "fusion/ground_border.hpp"
#include "fusion/pipeline.hpp"

using namespace terraseg;
using namespace terraseg::fusion;

namespace {

using RGB = std::array<uint8_t, 3>;

// ---- a 5x7 bitmap font for titles (upper case, digits, a few signs) ----
const uint8_t* glyph(char c) {
  static const uint8_t letters[26][7] = {
      {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}, {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E},
      {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}, {0x1E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1E},
      {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}, {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10},
      {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}, {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11},
      {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}, {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C},
      {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}, {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F},
      {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}, {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11},
      {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}, {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10},
      {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}, {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11},
      {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}, {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04},
      {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}, {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04},
      {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}, {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11},
      {0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04}, {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F}};
  static const uint8_t digits[10][7] = {
      {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}, {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E},
      {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}, {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E},
      {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}, {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E},
      {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}, {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08},
      {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}, {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}};
  static const uint8_t minus[7] = {0, 0, 0, 0x1F, 0, 0, 0}, dot[7] = {0, 0, 0, 0, 0, 0x0C, 0x0C},
                       plus[7] = {0, 0x04, 0x04, 0x1F, 0x04, 0x04, 0}, colon[7] = {0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0},
                       eq[7] = {0, 0, 0x1F, 0, 0x1F, 0, 0}, slash[7] = {0, 0x01, 0x02, 0x04, 0x08, 0x10, 0},
                       lp[7] = {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02},
                       rp[7] = {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08}, us[7] = {0, 0, 0, 0, 0, 0, 0x1F},
                       blank[7] = {0, 0, 0, 0, 0, 0, 0};
  if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  if (c >= 'A' && c <= 'Z') return letters[c - 'A'];
  if (c >= '0' && c <= '9') return digits[c - '0'];
  switch (c) {
    case '-': return minus;
    case '.': return dot;
    case '+': return plus;
    case ':': return colon;
    case '=': return eq;
    case '/': return slash;
    case '(': return lp;
    case ')': return rp;
    case '_': return us;
    default: return blank;
  }
}

void fill_rect(Image& im, int x0, int y0, int x1, int y1, const RGB& c) {
  for (int y = std::max(0, y0); y < std::min(im.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(im.width, x1); ++x) im.set(x, y, c);
}

void text(Image& im, int x, int y, const std::string& s, const RGB& c, int scale = 2) {
  for (char ch : s) {
    const uint8_t* g = glyph(ch);
    for (int r = 0; r < 7; ++r)
      for (int b = 0; b < 5; ++b)
        if (g[r] & (0x10 >> b)) fill_rect(im, x + b * scale, y + r * scale, x + (b + 1) * scale, y + (r + 1) * scale, c);
    x += 6 * scale;
  }
}

void blend(Image& im, int x, int y, const RGB& c, double a) {
  if (x < 0 || y < 0 || x >= im.width || y >= im.height) return;
  RGB o = im.get(x, y);
  RGB n;
  for (int k = 0; k < 3; ++k) n[k] = static_cast<uint8_t>(std::lround((1 - a) * o[k] + a * c[k]));
  im.set(x, y, n);
}

void line(Image& im, double x0, double y0, double x1, double y1, const RGB& c) {
  int n = static_cast<int>(std::ceil(std::max(std::abs(x1 - x0), std::abs(y1 - y0)))) + 1;
  for (int i = 0; i <= n; ++i) {
    double t = double(i) / n;
    int x = static_cast<int>(std::lround(x0 + t * (x1 - x0))), y = static_cast<int>(std::lround(y0 + t * (y1 - y0)));
    fill_rect(im, x, y, x + 2, y + 2, c);
  }
}

RGB shade(const RGB& c, double f) {
  RGB o;
  for (int k = 0; k < 3; ++k) o[k] = static_cast<uint8_t>(std::clamp(c[k] * f, 0.0, 255.0));
  return o;
}

// Diverging blue-white-red for t in [-1, 1].
RGB diverging(double t) {
  t = std::clamp(t, -1.0, 1.0);
  const RGB blue{33, 102, 172}, red{178, 24, 43}, white{247, 247, 247};
  const RGB& e = t < 0 ? blue : red;
  double a = std::abs(t);
  RGB o;
  for (int k = 0; k < 3; ++k) o[k] = static_cast<uint8_t>(std::lround((1 - a) * white[k] + a * e[k]));
  return o;
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

struct View {
  double x0, y0, x1, y1, s;  // world window and pixels per metre
  int w, h;
  double px(double x) const { return (x - x0) * s; }
  double py(double y) const { return (y1 - y) * s; }
};

std::vector<Eigen::Vector3d> world_points(const PointCloud& c) {
  std::vector<Eigen::Vector3d> out(c.size());
  for (size_t i = 0; i < c.size(); ++i) out[i] = c.world(i);
  return out;
}

void draw_hull(Image& im, const View& v, const Footprint& fp, const RGB& c, int yoff = 0) {
  const auto& h = fp.hull();
  for (size_t i = 0; i < h.size(); ++i) {
    const auto& a = h[i];
    const auto& b = h[(i + 1) % h.size()];
    line(im, v.px(a.x()), v.py(a.y()) + yoff, v.px(b.x()), v.py(b.y()) + yoff, c);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"terraseg-bench-repro-pictures: PNG pictures of a fusion pair at every pipeline step"};
  app.name("terraseg-bench-repro-pictures");
  cli::CommonOptions common;
  std::string uav_path, city_path, truth_path, out_dir;
  int width = 900;
  double gap_scale = 1.0;
  app.add_option("--uav", uav_path, "UAV cloud (benchmark uav.las)")->required();
  app.add_option("--city", city_path, "city cloud (benchmark city.las)")->required();
  app.add_option("--truth", truth_path, "truth of the UAV cloud (same order) for the per-stage RMSE");
  app.add_option("--out", out_dir, "output folder for the PNGs")->required();
  app.add_option("--width", width, "picture width in pixels")->check(CLI::Range(200, 4000));
  app.add_option("--gap-scale", gap_scale, "metres at which the heat-map colours saturate")
      ->check(CLI::PositiveNumber);
  cli::add_common(app, common);
  int rc = cli::parse(app, argc, argv);
  if (rc >= 0) return rc;
  return cli::run("terraseg-bench-repro-pictures", [&]() {
    FuseConfig cfg;
    if (!cli::load_config(common, cfg)) return 0;
    std::filesystem::create_directories(out_dir);
    PointCloud uav = read_cloud(uav_path, ReadOptions{true});
    PointCloud city = read_cloud(city_path, ReadOptions{true});
    PointCloud truth;
    if (!truth_path.empty()) {
      truth = read_cloud(truth_path, ReadOptions{true});
      if (truth.size() != uav.size())
        throw Error(truth_path, "has " + std::to_string(truth.size()) + " points, the UAV cloud " +
                                    std::to_string(uav.size()));
    }
    auto t0 = std::chrono::steady_clock::now();
    FusionResult r = fuse(uav, city, cfg, uav_path, city_path);
    const double fuse_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    // Inputs in the target frame.
    std::vector<Eigen::Vector3d> uav_raw = world_points(uav);
    std::vector<Eigen::Vector3d> uav_geo = uav_raw;
    if (r.georef) r.georef->transform(uav_geo);
    for (auto& p : uav_geo) p += r.uav_offset;
    std::vector<Eigen::Vector3d> city_w = world_points(city);  // the city CRS is the target (default config)
    std::array<bool, 256> is_ground{};
    for (int k : cfg.ground.classes) is_ground[size_t(k)] = true;
    std::vector<size_t> ug;
    for (size_t i = 0; i < uav.size(); ++i)
      if (uav.has_classification() && is_ground[uav.classification[i]]) ug.push_back(i);
    std::vector<Eigen::Vector3d> city_ground;
    for (size_t i = 0; i < city.size(); ++i)
      if (city.has_classification() && is_ground[city.classification[i]]) city_ground.push_back(city_w[i] - r.origin);
    if (ug.size() < 10 || city_ground.size() < 10) throw Error(uav_path, "too few ground points for the seam pictures");
    GroundSurface surface(city_ground, cfg.border.neighbours, 0.0);
    surface.set_max_radius(cfg.border.max_radius > 0 ? cfg.border.max_radius : 3.0 * r.cell);

    // The window: final footprint + 15 m.
    const double pad = 15;
    Eigen::Vector2d lo = r.footprint.min(), hi = r.footprint.max();
    View v;
    v.x0 = lo.x() - pad, v.x1 = hi.x() + pad, v.y0 = lo.y() - pad, v.y1 = hi.y() + pad;
    v.s = width / (v.x1 - v.x0);
    v.w = width;
    v.h = static_cast<int>(std::ceil((v.y1 - v.y0) * v.s));
    const double cy = 0.5 * (lo.y() + hi.y());
    // Half-width of the profile strip: 1.5 m, or twice the UAV point spacing for sparse captures.
    const double strip =
        std::max(1.5, 2.0 * std::sqrt(std::max(1.0, r.footprint.area()) / double(std::max<size_t>(1, uav.size()))));
    // Splat radii from the densities.
    auto radius_px = [&](size_t n, double area) {
      double spacing = std::sqrt(area / std::max<size_t>(1, n));
      return std::clamp(static_cast<int>(std::ceil(0.5 * spacing * v.s)), 1, 8);
    };
    size_t city_in = 0;
    for (const auto& p : city_w)
      if (p.x() >= v.x0 && p.x() <= v.x1 && p.y() >= v.y0 && p.y() <= v.y1) ++city_in;
    const int r_city = radius_px(city_in, (v.x1 - v.x0) * (v.y1 - v.y0));
    const int r_uav = radius_px(uav.size(), std::max(1.0, r.footprint.area()));

    std::printf("| stage | seam gap p95 here (m) | seam gap p95 pipeline (m) | seam gap median here (m) | cells here |%s\n",
                truth_path.empty() ? "" : " RMSE vs truth (m) |");
    std::printf("|---|---|---|---|---|%s\n", truth_path.empty() ? "" : "---|");
    for (size_t k = 0; k < r.stages.size(); ++k) {
      const StageRecord& st = r.stages[k];
      const bool raw = st.name == "before_coarse";
      const bool nonrigid = st.name == "after_nonrigid";
      const Eigen::Matrix4d& T = st.total_world;
      std::vector<Eigen::Vector3d> P(uav.size());
      for (size_t i = 0; i < P.size(); ++i) {
        const Eigen::Vector3d& b = raw ? uav_raw[i] : uav_geo[i];
        Eigen::Vector3d p = raw ? b : Eigen::Vector3d(T.block<3, 3>(0, 0) * b + T.block<3, 1>(0, 3));
        if (nonrigid) p.z() += r.field.eval(p.x(), p.y());
        P[i] = p;
      }
      Footprint fp = Footprint::from_points3(P);
      // Seam gap from all UAV ground points.
      std::vector<Eigen::Vector3d> g;
      g.reserve(ug.size());
      for (size_t i : ug) g.push_back(P[i] - r.origin);
      std::vector<Eigen::Vector2d> hull_local;
      for (const auto& h : fp.hull()) hull_local.push_back(h - r.origin.head<2>());
      Footprint fp_local = Footprint::from_polygon(hull_local);
      std::vector<GroundDiff> diffs = ground_differences(g, surface, fp_local, r.cell);
      SeamGapStats sg = seam_gap(diffs, cfg.border.band_width);
      double rmse = -1;
      if (!truth_path.empty()) {
        double s2 = 0;
        for (size_t i = 0; i < P.size(); ++i) s2 += (P[i] - truth.world(i)).squaredNorm();
        rmse = std::sqrt(s2 / double(P.size()));
      }
      std::printf("| %s | %.3f | %.3f | %.3f | %zu |", st.name.c_str(), sg.p95, st.seam.p95, sg.median, sg.cells);
      if (rmse >= 0) std::printf(" %.3f |", rmse);
      std::printf("\n");

      const std::string stem = std::to_string(k) + "_" + st.name;
      std::string title = st.name;
      std::replace(title.begin(), title.end(), '_', ' ');
      // ---- pair picture: top view + profile ----
      const int title_h = 26, prof_h = 260;
      Image im;
      im.width = v.w;
      im.height = title_h + v.h + prof_h + 8;
      im.rgb.assign(size_t(im.width) * im.height * 3, 255);
      // Top view: city grey by height (highest wins), UAV orange over it.
      double zlo = 1e300, zhi = -1e300;
      for (const auto& p : city_w)
        if (p.x() >= v.x0 && p.x() <= v.x1 && p.y() >= v.y0 && p.y() <= v.y1) zlo = std::min(zlo, p.z()), zhi = std::max(zhi, p.z());
      if (!(zhi > zlo)) zlo = 0, zhi = 1;
      std::vector<float> zbuf(size_t(v.w) * v.h, -1e30f);
      for (const auto& p : city_w) {
        int cx = static_cast<int>(v.px(p.x())), cyy = static_cast<int>(v.py(p.y()));
        if (cx < -r_city || cyy < -r_city || cx >= v.w + r_city || cyy >= v.h + r_city) continue;
        double t = std::clamp((p.z() - zlo) / (zhi - zlo), 0.0, 1.0);
        RGB c = shade(RGB{200, 200, 200}, 0.45 + 0.55 * t);
        for (int dy = -r_city + 1; dy < r_city; ++dy)
          for (int dx = -r_city + 1; dx < r_city; ++dx) {
            int x = cx + dx, y = cyy + dy;
            if (x < 0 || y < 0 || x >= v.w || y >= v.h) continue;
            float& zb = zbuf[size_t(y) * v.w + x];
            if (p.z() > zb) {
              zb = static_cast<float>(p.z());
              im.set(x, y + title_h, c);
            }
          }
      }
      std::vector<float> ubuf(size_t(v.w) * v.h, -1e30f);
      std::vector<uint8_t> ucol(size_t(v.w) * v.h * 3, 0);
      for (const auto& p : P) {
        int cx = static_cast<int>(v.px(p.x())), cyy = static_cast<int>(v.py(p.y()));
        double t = std::clamp((p.z() - zlo) / (zhi - zlo), 0.0, 1.0);
        RGB c = shade(RGB{255, 140, 0}, 0.55 + 0.45 * t);
        for (int dy = -r_uav + 1; dy < r_uav; ++dy)
          for (int dx = -r_uav + 1; dx < r_uav; ++dx) {
            int x = cx + dx, y = cyy + dy;
            if (x < 0 || y < 0 || x >= v.w || y >= v.h) continue;
            size_t q = size_t(y) * v.w + x;
            if (p.z() > ubuf[q]) {
              ubuf[q] = static_cast<float>(p.z());
              ucol[q * 3] = c[0], ucol[q * 3 + 1] = c[1], ucol[q * 3 + 2] = c[2];
            }
          }
      }
      for (int y = 0; y < v.h; ++y)
        for (int x = 0; x < v.w; ++x) {
          size_t q = size_t(y) * v.w + x;
          if (ubuf[q] > -1e29f) blend(im, x, y + title_h, RGB{ucol[q * 3], ucol[q * 3 + 1], ucol[q * 3 + 2]}, 0.55);
        }
      draw_hull(im, v, fp, RGB{0, 0, 0}, title_h);
      // Profile strip.
      const int py0 = title_h + v.h + 8;
      fill_rect(im, 0, py0 - 4, v.w, py0 - 2, RGB{0, 0, 0});
      auto in_strip = [&](const Eigen::Vector3d& p) {
        return std::abs(p.y() - cy) <= strip && p.x() >= v.x0 && p.x() <= v.x1;
      };
      // Vertical range: 1st to 99th percentile of the strip's z (isolated high points clipped).
      std::vector<double> zs;
      for (const auto& p : city_w)
        if (in_strip(p)) zs.push_back(p.z());
      for (const auto& p : P)
        if (in_strip(p)) zs.push_back(p.z());
      double plo = 0, phi = 1;
      if (!zs.empty()) {
        std::sort(zs.begin(), zs.end());
        plo = zs[zs.size() / 100];
        phi = zs[std::min(zs.size() - 1, zs.size() * 99 / 100)];
      }
      if (!(phi > plo)) phi = plo + 1;
      plo -= 0.5, phi += 0.5;
      auto pz = [&](double z) { return py0 + (prof_h - 8) * (1.0 - (z - plo) / (phi - plo)); };
      for (const auto& p : city_w)
        if (in_strip(p) && pz(p.z()) >= py0 && pz(p.z()) < py0 + prof_h)
          fill_rect(im, int(v.px(p.x())) - 1, int(pz(p.z())) - 1, int(v.px(p.x())) + 2, int(pz(p.z())) + 2,
                    RGB{30, 90, 200});
      const int ur = uav.size() > 4 * city_in ? 0 : 1;  // dense UAV: single pixels, sparse: 3x3 like the city
      for (const auto& p : P)
        if (in_strip(p) && pz(p.z()) >= py0 && pz(p.z()) < py0 + prof_h)
          for (int dy = -ur; dy <= ur; ++dy)
            for (int dx = -ur; dx <= ur; ++dx)
              blend(im, int(v.px(p.x())) + dx, int(pz(p.z())) + dy, RGB{255, 120, 0}, 0.8);
      char head[200];
      std::snprintf(head, sizeof head, "%s  SEAM P95 %.2f M%s  PROFILE Z %.1f..%.1f M", title.c_str(), sg.p95,
                    rmse >= 0 ? fmt("  RMSE %.2f M", rmse).c_str() : "", plo, phi);
      text(im, 6, 6, head, RGB{0, 0, 0});
      write_png(im, out_dir + "/pair_" + stem + ".png");

      // ---- seam-gap heat map ----
      const int bar_h = 40;
      Image hm;
      hm.width = v.w;
      hm.height = title_h + v.h + bar_h;
      hm.rgb.assign(size_t(hm.width) * hm.height * 3, 255);
      const int cpx = std::max(1, static_cast<int>(std::ceil(r.cell * v.s)));
      for (const auto& d : diffs) {
        double wx = d.x + r.origin.x(), wy = d.y + r.origin.y();
        int x = static_cast<int>(v.px(wx) - 0.5 * cpx), y = static_cast<int>(v.py(wy) - 0.5 * cpx) + title_h;
        RGB c = diverging(d.gap / gap_scale);
        if (d.border_distance > cfg.border.band_width) c = shade(c, 0.92);  // interior: slightly darker
        fill_rect(hm, x, y, x + cpx, y + cpx, c);
      }
      draw_hull(hm, v, fp, RGB{0, 0, 0}, title_h);
      const int by = title_h + v.h + 8;
      for (int x = 20; x < v.w - 20; ++x) {
        double t = -1.0 + 2.0 * (x - 20) / double(v.w - 41);
        fill_rect(hm, x, by, x + 1, by + 12, diverging(t));
      }
      text(hm, 20, by + 16, fmt("-%.1f M", gap_scale), RGB{0, 0, 0});
      text(hm, v.w / 2 - 6, by + 16, "0", RGB{0, 0, 0});
      text(hm, v.w - 20 - 6 * 2 * 6, by + 16, fmt("+%.1f M", gap_scale), RGB{0, 0, 0});
      std::snprintf(head, sizeof head, "%s  UAV-CITY GROUND  BAND P95 %.2f MEDIAN %.2f M", title.c_str(), sg.p95,
                    sg.median);
      text(hm, 6, 6, head, RGB{0, 0, 0});
      write_png(hm, out_dir + "/seam_" + stem + ".png");
    }
    std::printf("\nfuse %.2f s; %zu stages; pictures in %s\n", fuse_s, r.stages.size(), out_dir.c_str());
    return 0;
  });
}
