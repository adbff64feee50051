#include "data/synth/synth.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "data/core/log.hpp"
#include "data/synth/synth_mesh.hpp"

namespace terraseg {

namespace {
constexpr double kPi = 3.14159265358979323846;

inline uint64_t mix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Small, portable RNG (std distributions differ between standard libraries).
struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(mix64(seed ^ 0x5851f42d4c957f2dULL)) {}
  uint64_t next() { return s = mix64(s); }
  double u() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
  double range(double a, double b) { return a + (b - a) * u(); }
  int irange(int a, int b) { return a + int(u() * (b - a + 1)) % (b - a + 1); }
  double normal() {
    double u1 = std::max(1e-300, u()), u2 = u();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * kPi * u2);
  }
};

inline double hash01(int64_t a, int64_t b, uint64_t salt) {
  return double(mix64(uint64_t(a) * 0x9e3779b97f4a7c15ULL ^ mix64(uint64_t(b) ^ salt)) >> 11) *
         (1.0 / 9007199254740992.0);
}

inline uint8_t c8(double v) { return uint8_t(std::clamp(v, 0.0, 255.0) + 0.5); }
std::array<uint8_t, 3> jitter(const std::array<uint8_t, 3>& c, double amount, Rng& r) {
  double common = r.normal() * amount;
  return {c8(c[0] + common + r.normal() * amount * 0.4), c8(c[1] + common + r.normal() * amount * 0.4),
          c8(c[2] + common + r.normal() * amount * 0.4)};
}

struct Rect {  // oriented rectangle
  double cx, cy, hx, hy, c, s;
  void local(double x, double y, double& u, double& v) const {
    double dx = x - cx, dy = y - cy;
    u = c * dx + s * dy;
    v = -s * dx + c * dy;
  }
  bool contains(double x, double y, double pad = 0) const {
    double u, v;
    local(x, y, u, v);
    return std::fabs(u) <= hx + pad && std::fabs(v) <= hy + pad;
  }
  void corner(int k, double& x, double& y) const {  // k = 0..3 counter-clockwise
    static const int su[4] = {-1, 1, 1, -1}, sv[4] = {-1, -1, 1, 1};
    double u = su[k] * hx, v = sv[k] * hy;
    x = cx + c * u - s * v;
    y = cy + s * u + c * v;
  }
  void bbox(double& x0, double& y0, double& x1, double& y1) const {
    x0 = y0 = 1e300, x1 = y1 = -1e300;
    for (int k = 0; k < 4; ++k) {
      double x, y;
      corner(k, x, y);
      x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
    }
  }
};

enum Roof { kFlat, kGable, kHip };

struct Building {
  std::vector<Rect> parts;
  double base = 0, eave = 0, pitch = 0;  // base: world z of the ground floor; eave: height above base
  Roof roof = kFlat;
  std::array<uint8_t, 3> roof_rgb{}, wall_rgb{};
  int home_cell = 0;
  double x0, y0, x1, y1;  // bbox
  // Roof z above base at (x, y) for part p (x, y inside it).
  double roof_z(const Rect& p, double x, double y) const {
    double u, v;
    p.local(x, y, u, v);
    // ridge along the longer axis
    double along = p.hx >= p.hy ? std::fabs(u) : std::fabs(v), across = p.hx >= p.hy ? std::fabs(v) : std::fabs(u);
    double ha = std::max(p.hx, p.hy), hb = std::min(p.hx, p.hy);
    switch (roof) {
      case kGable: return eave + pitch * std::max(0.0, hb - across);
      case kHip: return eave + pitch * std::max(0.0, std::min(hb - across, ha - along));
      default: return eave;
    }
  }
};

struct Tree {
  double cx, cy, r, bottom, top;  // bottom/top: heights above ground of the crown
  double ground;                  // ground z at the trunk
  double lump_a, lump_p, lump_b, lump_q;
  std::array<uint8_t, 3> rgb{};
  int home_cell = 0;
  double r_at(double ang) const {
    return r * (1.0 + lump_a * std::sin(3 * ang + lump_p) + lump_b * std::sin(5 * ang + lump_q));
  }
  double rmax() const { return r * (1.0 + lump_a + lump_b); }
  // Crown top/bottom z at (x, y); false outside the crown.
  bool crown(double x, double y, double& ztop, double& zbot) const {
    double dx = x - cx, dy = y - cy, d2 = dx * dx + dy * dy;
    double rm = rmax();
    if (d2 > rm * rm) return false;
    double re = r_at(std::atan2(dy, dx));
    double t = d2 / (re * re);
    if (t >= 1) return false;
    double hz = 0.5 * (top - bottom), zc = ground + 0.5 * (top + bottom);
    double k = std::sqrt(1 - t);
    ztop = zc + hz * k;
    zbot = zc - hz * k;
    return true;
  }
};

const char* kLambert93 =
    "PROJCS[\"RGF93 v1 / Lambert-93\",GEOGCS[\"RGF93 v1\",DATUM[\"Reseau_Geodesique_Francais_1993_v1\","
    "SPHEROID[\"GRS 1980\",6378137,298.257222101,AUTHORITY[\"EPSG\",\"7019\"]],AUTHORITY[\"EPSG\",\"6171\"]],"
    "PRIMEM[\"Greenwich\",0,AUTHORITY[\"EPSG\",\"8901\"]],UNIT[\"degree\",0.0174532925199433,AUTHORITY[\"EPSG\","
    "\"9122\"]],AUTHORITY[\"EPSG\",\"4171\"]],PROJECTION[\"Lambert_Conformal_Conic_2SP\"],"
    "PARAMETER[\"latitude_of_origin\",46.5],PARAMETER[\"central_meridian\",3],PARAMETER[\"standard_parallel_1\",49],"
    "PARAMETER[\"standard_parallel_2\",44],PARAMETER[\"false_easting\",700000],PARAMETER[\"false_northing\",6600000],"
    "UNIT[\"metre\",1,AUTHORITY[\"EPSG\",\"9001\"]],AXIS[\"Easting\",EAST],AXIS[\"Northing\",NORTH],"
    "AUTHORITY[\"EPSG\",\"2154\"]]";

// Collects a streaming cell's points: photogrammetric noise, clipping to the
// scene square, class counts.
struct Emitter {
  PointCloud& chunk;
  SynthStats& st;
  double sigma, W;
  void operator()(double x, double y, double z, uint8_t cls, const std::array<uint8_t, 3>& rgb, Rng& r) {
    x += r.normal() * sigma * 0.5;
    y += r.normal() * sigma * 0.5;
    if (x < 0 || y < 0 || x > W || y > W) return;  // the scene is clipped to its square
    z += r.normal() * sigma;
    chunk.xyz.emplace_back(float(x), float(y), float(z));
    chunk.classification.push_back(cls);
    chunk.rgb.push_back({uint16_t(rgb[0] * 257), uint16_t(rgb[1] * 257), uint16_t(rgb[2] * 257)});
    if (cls == 2) st.ground++;
    else if (cls == 6) st.building++;
    else st.tree++;
  }
};
}  // namespace

struct SynthScene::Impl {
  SynthConfig cfg;
  double W = 200;
  // terrain
  double ta[3], tl[3], tp[3], tdir[3];
  static constexpr int kRough = 4;  // ridged short waves of terrain_roughness
  double ra[kRough] = {}, rl[kRough] = {}, rp[kRough] = {}, rdir[kRough] = {};  // all 0: no roughness
  // streets: centre lines and widths (x = const roads, y = const roads)
  std::vector<double> road_x, road_wx, road_y, road_wy;
  std::vector<std::array<double, 4>> plazas;  // x0 y0 x1 y1 (paved)
  std::vector<Building> buildings;
  std::vector<Tree> trees;
  // spatial index
  double icell = 16;
  int in = 1;
  std::vector<std::vector<int>> ib, it;  // per index cell: building / tree ids
  int gn = 1;                             // generation cells per side
  double density = 10;
  double wall_area = 0, trunk_area = 0, skirt_area = 0;

  double terrain(double x, double y) const {
    double z = 0;
    for (int k = 0; k < 3; ++k) {
      double d = std::cos(tdir[k]) * x + std::sin(tdir[k]) * y;
      z += ta[k] * std::sin(2 * kPi * d / tl[k] + tp[k]);
    }
    if (cfg.terrain_roughness > 0)
      for (int k = 0; k < kRough; ++k) {  // creased crests and valleys: steep rock faces
        double d = std::cos(rdir[k]) * x + std::sin(rdir[k]) * y;
        z += ra[k] * (1 - 2 * std::fabs(std::sin(kPi * d / rl[k] + rp[k])));
      }
    return z;
  }
  // distance to nearest road edge: negative inside a road
  double road_dist(double x, double y) const {
    double best = 1e300;
    for (size_t i = 0; i < road_x.size(); ++i) best = std::min(best, std::fabs(x - road_x[i]) - road_wx[i] / 2);
    for (size_t i = 0; i < road_y.size(); ++i) best = std::min(best, std::fabs(y - road_y[i]) - road_wy[i] / 2);
    return best;
  }
  std::array<uint8_t, 3> ground_rgb(double x, double y) const {
    double rd = road_dist(x, y);
    double n = hash01(int64_t(std::floor(x * 0.5)), int64_t(std::floor(y * 0.5)), 77) - 0.5;
    if (rd < 0) {
      // asphalt, a dashed centre marking on x roads
      return {c8(72 + 14 * n), c8(72 + 14 * n), c8(76 + 14 * n)};
    }
    if (rd < 2.5) return {c8(168 + 20 * n), c8(162 + 20 * n), c8(150 + 20 * n)};  // sidewalk
    for (const auto& p : plazas)
      if (x >= p[0] && x <= p[2] && y >= p[1] && y <= p[3]) return {c8(185 + 25 * n), c8(175 + 25 * n), c8(155 + 25 * n)};
    double soil = hash01(int64_t(std::floor(x / 7)), int64_t(std::floor(y / 7)), 91);
    if (soil < 0.12) return {c8(135 + 20 * n), c8(112 + 20 * n), c8(80 + 15 * n)};
    return {c8(88 + 25 * n), c8(124 + 25 * n), c8(50 + 12 * n)};  // grass
  }

  template <class Fn>
  void for_objects(double x, double y, Fn&& fn) const {
    int i = std::clamp(int(x / icell), 0, in - 1), j = std::clamp(int(y / icell), 0, in - 1);
    size_t k = size_t(i) * in + j;
    for (int b : ib[k]) fn(true, b);
    for (int t : it[k]) fn(false, t);
  }

  // Top surface; id: building index / tree index / -1
  SynthSurface top(double x, double y, int* bid = nullptr, int* tid = nullptr) const {
    SynthSurface s;
    s.z = terrain(x, y);
    s.asprs = 2;
    int best_b = -1, best_t = -1;
    for_objects(x, y, [&](bool is_b, int id) {
      if (is_b) {
        const Building& b = buildings[id];
        if (x < b.x0 || x > b.x1 || y < b.y0 || y > b.y1) return;
        for (const Rect& p : b.parts)
          if (p.contains(x, y)) {
            double z = b.base + b.roof_z(p, x, y);
            if (z > s.z) s.z = z, s.asprs = 6, best_b = id, best_t = -1;
          }
      } else {
        double zt, zb;
        if (trees[id].crown(x, y, zt, zb) && zt > s.z) s.z = zt, s.asprs = 5, best_t = id, best_b = -1;
      }
    });
    if (s.asprs == 6) s.rgb = buildings[best_b].roof_rgb;
    else if (s.asprs == 5) s.rgb = trees[best_t].rgb;
    else s.rgb = ground_rgb(x, y);
    if (bid) *bid = best_b;
    if (tid) *tid = best_t;
    return s;
  }
  // Low-pass of the top surface (aircraft style): mean over the centre and 8
  // samples on two rings (radius r and r/2), rotated by `phase`.
  double smooth_z(double x, double y, double z0, double phase = 0) const {
    const double r = cfg.blur_aircraft;
    if (r <= 0) return z0;
    double s = 2 * z0;
    double w = 2;
    for (int k = 0; k < 8; ++k) {
      double a = phase + k * kPi / 4, rr = (k & 1) ? r : 0.5 * r;
      s += top(x + rr * std::cos(a), y + rr * std::sin(a)).z;
      w += 1;
    }
    return s / w;
  }

  // The scene, in steps (each draws from the given generator in a fixed order).
  void build(const SynthConfig& c);
  void make_terrain(Rng& rng);
  void make_streets(Rng& rng, std::vector<double>& pos, std::vector<double>& width);
  void add_tree(double x, double y, double r, double h, Rng& rr);
  void street_trees(double x0, double y0, double x1, double y1, Rng& br);
  void park(double x0, double y0, double x1, double y1, Rng& br);
  void plaza(double x0, double y0, double x1, double y1, Rng& br);
  void built_block(double x0, double y0, double x1, double y1, Rng& br);
  void lot(double lx0, double ly0, double lx1, double ly1, Rng& br);
  bool footprint(double lx0, double ly0, double lx1, double ly1, bool tower, Rng& br, Building& b);
  void height_and_roof(bool tower, bool mid, Rng& br, Building& b) const;
  void bounds_and_base(Building& b) const;
  static void colours(Rng& br, Building& b);
  // Points of one streaming cell, by surface.
  void top_points(double x0, double y0, double x1, double y1, int64_t n, Rng& r, Emitter& emit) const;
  void facade_points(const Building& b, Rng& r, Emitter& emit) const;
  void tree_points(const Tree& t, Rng& r, Emitter& emit) const;
  void register_index();
  int home(double x, double y) const {
    int i = std::clamp(int(x / cfg.gen_cell), 0, gn - 1), j = std::clamp(int(y / cfg.gen_cell), 0, gn - 1);
    return j * gn + i;
  }
};

void SynthScene::Impl::make_terrain(Rng& rng) {
  for (int k = 0; k < 3; ++k) {
    ta[k] = cfg.terrain_amplitude * (k == 0 ? 0.6 : 0.25) * rng.range(0.6, 1.0);
    tl[k] = (k == 0 ? rng.range(250, 500) : rng.range(90, 220));
    tp[k] = rng.range(0, 2 * kPi);
    tdir[k] = rng.range(0, kPi);
  }
  if (cfg.terrain_roughness <= 0) return;
  // Its own generator: scenes without roughness keep every draw they had.
  Rng rr(mix64(uint64_t(cfg.seed) ^ 0x7e11a1ULL));
  for (int k = 0; k < kRough; ++k) {
    ra[k] = cfg.terrain_roughness * rr.range(0.5, 1.0) / std::sqrt(double(kRough));
    rl[k] = rr.range(12, 40);
    rp[k] = rr.range(0, 2 * kPi);
    rdir[k] = rr.range(0, kPi);
  }
}

void SynthScene::Impl::make_streets(Rng& rng, std::vector<double>& pos, std::vector<double>& width) {
  double p = rng.range(0.2, 0.8) * cfg.block_min;
  while (p < W + cfg.block_max) {
    pos.push_back(p);
    width.push_back(rng.range(cfg.road_min, std::max(cfg.road_min, cfg.road_max)));
    p += rng.range(cfg.block_min, std::max(cfg.block_min, cfg.block_max));
  }
}

void SynthScene::Impl::add_tree(double x, double y, double r, double h, Rng& rr) {
  if (x < -5 || y < -5 || x > W + 5 || y > W + 5) return;
  Tree t;
  t.cx = x, t.cy = y, t.r = r;
  t.top = h;
  double crown_h = std::min(h - 1.0, std::max(2.0, rr.range(0.7, 1.3) * 1.6 * r));
  t.bottom = std::max(0.8, h - crown_h);
  t.ground = terrain(x, y);
  t.lump_a = rr.range(0.03, 0.12), t.lump_p = rr.range(0, 2 * kPi);
  t.lump_b = rr.range(0.0, 0.06), t.lump_q = rr.range(0, 2 * kPi);
  std::array<uint8_t, 3> g = {c8(rr.range(50, 100)), c8(rr.range(85, 140)), c8(rr.range(22, 52))};
  double m = rr.range(0.3, 0.5);  // drawn in both styles so the layout is the same for a seed
  if (cfg.aircraft()) {
    // aircraft imagery: blurred textures blend crowns with shadow and ground (greyer, bluer)
    g = {c8(g[0] * (1 - m) + 105 * m), c8(g[1] * (1 - m) + 110 * m), c8(g[2] * (1 - m) + 112 * m)};
  }
  t.rgb = g;
  trees.push_back(t);
}

void SynthScene::Impl::street_trees(double x0, double y0, double x1, double y1, Rng& br) {
  for (int side = 0; side < 4; ++side) {
    if (br.u() >= cfg.street_tree_fraction) continue;
    double spacing = br.range(7, 12), r = br.range(2.0, 3.8), h = br.range(7, 14);
    bool horiz = side < 2;
    double a0 = horiz ? x0 : y0, a1 = horiz ? x1 : y1;
    for (double a = a0 + spacing / 2; a < a1; a += spacing) {
      double off = -1.0;  // on the sidewalk edge
      double x = horiz ? a : (side == 2 ? x0 + off : x1 - off);
      double y = horiz ? (side == 0 ? y0 + off : y1 - off) : a;
      add_tree(x, y, r * br.range(0.85, 1.15), h * br.range(0.9, 1.1), br);
    }
  }
}

void SynthScene::Impl::park(double x0, double y0, double x1, double y1, Rng& br) {
  // a forest patch of overlapping trees, or lawn with clumps
  bool forest = br.u() < 0.6;
  double area = (x1 - x0) * (y1 - y0);
  int n = int(area / (forest ? 35.0 : 200.0));
  for (int k = 0; k < n; ++k) {
    double r = forest ? br.range(2.5, 6.0) : br.range(2.0, 5.0);
    add_tree(br.range(x0 + 2, x1 - 2), br.range(y0 + 2, y1 - 2), r, br.range(8, 22) * (r / 4.0 + 0.4) / 1.4, br);
  }
}

void SynthScene::Impl::plaza(double x0, double y0, double x1, double y1, Rng& br) {
  plazas.push_back({x0 - 2.5, y0 - 2.5, x1 + 2.5, y1 + 2.5});
  int n = br.irange(0, 4);
  for (int k = 0; k < n; ++k)
    add_tree(br.range(x0 + 3, x1 - 3), br.range(y0 + 3, y1 - 3), br.range(2, 4), br.range(6, 12), br);
}

// Footprint in the lot: a rectangle (rotated sometimes), an L-shape's wing; false when the lot is too small.
bool SynthScene::Impl::footprint(double lx0, double ly0, double lx1, double ly1, bool tower, Rng& br, Building& b) {
  double lot_w = lx1 - lx0, lot_h = ly1 - ly0;
  double inset = br.range(1.0, 3.5);
  double fw = lot_w - 2 * inset, fh = lot_h - 2 * inset;
  if (fw < 5 || fh < 5) return false;
  if (tower) {
    double s = std::min(fw, fh) * br.range(0.6, 1.0);
    fw = std::min(fw, s * br.range(1.0, 1.4)), fh = std::min(fh, s);
  }
  double cx = 0.5 * (lx0 + lx1) + br.range(-0.5, 0.5) * (lot_w - 2 * inset - fw),
         cy = 0.5 * (ly0 + ly1) + br.range(-0.5, 0.5) * (lot_h - 2 * inset - fh);
  double ang = br.u() < 0.15 ? br.range(-0.35, 0.35) : 0.0;
  Rect main{cx, cy, fw / 2, fh / 2, std::cos(ang), std::sin(ang)};
  if (ang != 0) {  // rotated footprints must stay inside the lot
    main.hx *= 0.8, main.hy *= 0.8;
  }
  b.parts.push_back(main);
  double shape = br.u();
  if (!tower && shape < 0.3 && fw > 12 && fh > 12) {
    // L-shape: shrink the main part and add a wing
    Rect& m = b.parts[0];
    double wing_w = m.hx * br.range(0.6, 1.0), wing_d = m.hy * br.range(0.8, 1.4);
    m.hy *= 0.55;
    m.cy -= m.hy * 0.8;
    Rect wing{m.cx - m.c * (m.hx - wing_w / 2) * (br.u() < 0.5 ? 1 : -1), m.cy + m.hy + wing_d / 2 - 0.5,
              wing_w / 2, wing_d / 2, m.c, m.s};
    if (ang != 0) wing.cx = m.cx, wing.cy = m.cy + (m.hy + wing_d / 2) * m.c;
    b.parts.push_back(wing);
  }
  return true;
}

void SynthScene::Impl::height_and_roof(bool tower, bool mid, Rng& br, Building& b) const {
  if (tower) {
    b.eave = br.range(25, cfg.max_height);
    b.roof = kFlat;
  } else if (mid) {
    b.eave = br.range(10, 25);
    b.roof = br.u() < 0.65 ? kFlat : kHip;
  } else {
    b.eave = br.range(3.5, 10);
    double rr = br.u();
    b.roof = rr < 0.35 ? kFlat : (rr < 0.7 ? kGable : kHip);
  }
  b.pitch = b.roof == kFlat ? 0.0 : br.range(0.35, 0.9);
}

void SynthScene::Impl::bounds_and_base(Building& b) const {
  b.base = 1e300;
  b.x0 = b.y0 = 1e300, b.x1 = b.y1 = -1e300;
  for (const Rect& p : b.parts) {
    double a0, b0, a1, b1;
    p.bbox(a0, b0, a1, b1);
    b.x0 = std::min(b.x0, a0), b.y0 = std::min(b.y0, b0), b.x1 = std::max(b.x1, a1), b.y1 = std::max(b.y1, b1);
    for (int k = 0; k < 4; ++k) {
      double qx, qy;
      p.corner(k, qx, qy);
      b.base = std::min(b.base, terrain(qx, qy));
    }
  }
}

void SynthScene::Impl::colours(Rng& br, Building& b) {
  double rc = br.u();
  if (rc < 0.5) b.roof_rgb = {c8(br.range(150, 195)), c8(br.range(70, 105)), c8(br.range(45, 75))};
  else if (rc < 0.85) {
    double g = br.range(100, 150);
    b.roof_rgb = {c8(g), c8(g + br.range(-4, 4)), c8(g + br.range(0, 10))};
  } else {
    double g = br.range(55, 80);
    b.roof_rgb = {c8(g), c8(g), c8(g + 5)};
  }
  double wc = br.range(165, 225);
  b.wall_rgb = {c8(wc), c8(wc - br.range(5, 20)), c8(wc - br.range(15, 45))};
}

// One lot: a yard with a tree, or a building (footprint, height and roof, colours).
void SynthScene::Impl::lot(double lx0, double ly0, double lx1, double ly1, Rng& br) {
  if (br.u() < 0.12) {  // empty lot / yard with a tree
    add_tree(br.range(lx0 + 2, lx1 - 2), br.range(ly0 + 2, ly1 - 2), br.range(2, 5), br.range(6, 15), br);
    return;
  }
  Building b;
  double hr = br.u();
  bool tower = hr < cfg.tower_fraction;
  bool mid = hr < cfg.tower_fraction + 0.3;
  if (!footprint(lx0, ly0, lx1, ly1, tower, br, b)) return;
  height_and_roof(tower, mid, br, b);
  bounds_and_base(b);
  if (b.x1 < 0 || b.y1 < 0 || b.x0 > W || b.y0 > W) return;
  colours(br, b);
  buildings.push_back(b);
}

// Built block: lots along x, in two rows when the block is deep.
void SynthScene::Impl::built_block(double x0, double y0, double x1, double y1, Rng& br) {
  double x = x0;
  while (x < x1 - 8) {
    double lw = std::min(x1 - x, br.range(14, 34));
    if (x1 - (x + lw) < 8) lw = x1 - x;
    double lx0 = x, lx1 = x + lw;
    x += lw;
    int rows = (y1 - y0) > 40 ? 2 : 1;
    for (int rw = 0; rw < rows; ++rw) lot(lx0, y0 + (y1 - y0) * rw / rows, lx1, y0 + (y1 - y0) * (rw + 1) / rows, br);
  }
}

void SynthScene::Impl::build(const SynthConfig& c) {
  cfg = c;
  W = c.size_m;
  Rng rng(uint64_t(c.seed) * 1315423911ULL + 17);
  make_terrain(rng);
  make_streets(rng, road_x, road_wx);
  make_streets(rng, road_y, road_wy);
  // Blocks between streets (plus the partial ones at the scene border).
  std::vector<double> bx = {-c.block_max}, by = {-c.block_max};
  std::vector<double> bwx = {0}, bwy = {0};
  for (size_t i = 0; i < road_x.size(); ++i) bx.push_back(road_x[i]), bwx.push_back(road_wx[i]);
  for (size_t i = 0; i < road_y.size(); ++i) by.push_back(road_y[i]), bwy.push_back(road_wy[i]);
  for (size_t i = 0; i + 1 < bx.size(); ++i)
    for (size_t j = 0; j + 1 < by.size(); ++j) {
      double x0 = bx[i] + bwx[i] / 2 + 2.5, x1 = bx[i + 1] - bwx[i + 1] / 2 - 2.5;
      double y0 = by[j] + bwy[j] / 2 + 2.5, y1 = by[j + 1] - bwy[j + 1] / 2 - 2.5;
      if (x1 - x0 < 6 || y1 - y0 < 6) continue;
      if (x1 < 0 || y1 < 0 || x0 > W || y0 > W) continue;
      Rng br(uint64_t(c.seed) * 7919 + i * 100003 + j * 17);
      double kind = br.u();
      street_trees(x0, y0, x1, y1, br);
      if (kind < c.park_fraction) park(x0, y0, x1, y1, br);
      else if (kind < c.park_fraction + c.plaza_fraction) plaza(x0, y0, x1, y1, br);
      else built_block(x0, y0, x1, y1, br);
    }
}

void SynthScene::Impl::register_index() {
  in = std::max(1, int(std::ceil(W / icell)));
  ib.assign(size_t(in) * in, {});
  it.assign(size_t(in) * in, {});
  auto reg = [&](std::vector<std::vector<int>>& idx, double x0, double y0, double x1, double y1, int id) {
    int i0 = std::clamp(int(std::floor((x0 - cfg.blur_aircraft) / icell)), 0, in - 1),
        i1 = std::clamp(int(std::floor((x1 + cfg.blur_aircraft) / icell)), 0, in - 1);
    int j0 = std::clamp(int(std::floor((y0 - cfg.blur_aircraft) / icell)), 0, in - 1),
        j1 = std::clamp(int(std::floor((y1 + cfg.blur_aircraft) / icell)), 0, in - 1);
    for (int i = i0; i <= i1; ++i)
      for (int j = j0; j <= j1; ++j) idx[size_t(i) * in + j].push_back(id);
  };
  gn = std::max(1, int(std::ceil(W / cfg.gen_cell)));
  wall_area = trunk_area = skirt_area = 0;
  for (size_t k = 0; k < buildings.size(); ++k) {
    Building& b = buildings[k];
    reg(ib, b.x0, b.y0, b.x1, b.y1, int(k));
    b.home_cell = home(0.5 * (b.x0 + b.x1), 0.5 * (b.y0 + b.y1));
    for (const Rect& p : b.parts) wall_area += 4 * (p.hx + p.hy) * (b.eave + 0.5 * b.pitch * std::min(p.hx, p.hy));
  }
  for (size_t k = 0; k < trees.size(); ++k) {
    Tree& t = trees[k];
    double rm = t.rmax();
    reg(it, t.cx - rm, t.cy - rm, t.cx + rm, t.cy + rm, int(k));
    t.home_cell = home(t.cx, t.cy);
    trunk_area += 2 * kPi * 0.2 * t.bottom;
    skirt_area += 2 * kPi * t.r * (0.5 * (t.top + t.bottom));
  }
}

namespace {
// Relative point densities of the extra surfaces.
constexpr double kWallUav = 0.45, kWallAircraft = 0.12, kTrunkUav = 0.5, kSkirtAircraft = 0.35;
constexpr double kUnderCanopyUav = 0.3;  // fraction of crown samples that see below the top
}  // namespace

// Top-surface points of a streaming cell: n uniform samples of the top, with the
// style's look (aircraft: smoothed, uav: under-canopy returns and rough foliage).
void SynthScene::Impl::top_points(double x0, double y0, double x1, double y1, int64_t n, Rng& r,
                                  Emitter& emit) const {
  const bool air = cfg.aircraft();
  for (int64_t k = 0; k < n; ++k) {
    double x = r.range(x0, x1), y = r.range(y0, y1);
    int bid, tid;
    SynthSurface s = top(x, y, &bid, &tid);
    double z = s.z;
    uint8_t cls = s.asprs;
    std::array<uint8_t, 3> rgb = s.rgb;
    if (air) {
      z = smooth_z(x, y, z, r.u() * kPi);
      rgb = jitter(rgb, 6, r);
    } else if (cls == 5) {
      const Tree& t = trees[tid];
      double u = r.u();
      if (u < kUnderCanopyUav) {
        double zt = z, zb = z;
        t.crown(x, y, zt, zb);
        double v = r.u();
        if (v < 0.45) {  // lower crown surface / inner foliage
          z = zb + r.u() * (zt - zb) * 0.6;
          rgb = jitter(t.rgb, 14, r);
        } else {  // ground below the crown (or a building under it)
          z = terrain(x, y), cls = 2, rgb = jitter(ground_rgb(x, y), 8, r);
        }
      } else {
        z += r.range(-0.5, 0.5);  // rough foliage: leaves and gaps, photogrammetric matching noise
        rgb = jitter(rgb, 14, r);
      }
    } else {
      rgb = jitter(rgb, cls == 6 ? 7 : 9, r);
    }
    emit(x, y, z, cls, rgb, r);
  }
}

// Facade points of one building (uav: window bays recessed and darker).
void SynthScene::Impl::facade_points(const Building& b, Rng& r, Emitter& emit) const {
  const bool air = cfg.aircraft();
  const double wd = density * (air ? kWallAircraft : kWallUav);
  for (size_t pi = 0; pi < b.parts.size(); ++pi) {
    const Rect& p = b.parts[pi];
    for (int e = 0; e < 4; ++e) {
      double ax, ay, bx, by;
      p.corner(e, ax, ay);
      p.corner((e + 1) % 4, bx, by);
      double len = std::hypot(bx - ax, by - ay);
      double nx = (by - ay) / len, ny = -(bx - ax) / len;  // outward normal (ccw corners)
      double hmax = b.eave + b.pitch * std::min(p.hx, p.hy);
      int64_t m = int64_t(wd * len * (hmax + 2.0));
      for (int64_t k = 0; k < m; ++k) {
        double t = r.u();
        double x = ax + t * (bx - ax), y = ay + t * (by - ay);
        // skip wall pieces inside another part of the same building
        bool inner = false;
        for (size_t q = 0; q < b.parts.size(); ++q)
          if (q != pi && b.parts[q].contains(x + nx * 0.05, y + ny * 0.05, -0.01)) inner = true;
        if (inner) continue;
        double g = terrain(x, y);
        double xi = x - nx * 0.05, yi = y - ny * 0.05;
        double top = b.base + b.roof_z(p, xi, yi);
        double z = r.range(std::min(g, top), top);
        if (z > top - 0.05) continue;
        std::array<uint8_t, 3> col = b.wall_rgb;
        double px = x, py = y;
        if (!air) {
          // windows: bays of 2.6 m, floors of 3 m; glass is darker and recessed
          double along = t * len, fz = z - b.base;
          double bay = std::fmod(along, 2.6), fl = std::fmod(fz, 3.0);
          if (fz > 0.8 && bay > 0.6 && bay < 2.0 && fl > 0.9 && fl < 2.3 && z < top - 0.6) {
            col = {58, 66, 80};
            px -= nx * 0.15, py -= ny * 0.15;
          }
        }
        emit(px, py, z, 6, jitter(col, air ? 5 : 10, r), r);
      }
    }
  }
}

// Trunk points (uav) or the vertical crown skirt (aircraft) of one tree.
void SynthScene::Impl::tree_points(const Tree& t, Rng& r, Emitter& emit) const {
  const bool air = cfg.aircraft();
  if (!air) {
    int64_t m = int64_t(density * kTrunkUav * 2 * kPi * 0.2 * t.bottom);
    for (int64_t k = 0; k < m; ++k) {
      double a = r.u() * 2 * kPi;
      double z = t.ground + r.u() * t.bottom;
      emit(t.cx + 0.2 * std::cos(a), t.cy + 0.2 * std::sin(a), z, 5, jitter({92, 72, 52}, 10, r), r);
    }
  } else {
    double zc = t.ground + 0.5 * (t.top + t.bottom);
    int64_t m = int64_t(density * kSkirtAircraft * 2 * kPi * t.r * (zc - t.ground));
    for (int64_t k = 0; k < m; ++k) {
      double a = r.u() * 2 * kPi;
      double re = t.r_at(a) * 0.995;
      double x = t.cx + re * std::cos(a), y = t.cy + re * std::sin(a);
      if (x < 0 || y < 0 || x > W || y > W) continue;
      // only where the crown edge is the visible top (not under a building or another crown)
      SynthSurface s = top(x, y);
      if (s.asprs != 5) continue;
      double g = terrain(x, y);
      double z = g + r.u() * (s.z - g);
      emit(x, y, z, 5, jitter(t.rgb, 6, r), r);
    }
  }
}

SynthScene::SynthScene(const SynthConfig& cfg) : impl_(std::make_unique<Impl>()) {
  if (cfg.block_max < cfg.block_min) throw Error("synth config", "block_max must be >= block_min");
  if (cfg.road_max < cfg.road_min) throw Error("synth config", "road_max must be >= road_min");
  impl_->build(cfg);
  impl_->register_index();
  Impl& I = *impl_;
  double base = cfg.aircraft() ? cfg.density_aircraft : cfg.density_uav;
  if (cfg.points > 0) {
    double area = I.W * I.W + (cfg.aircraft() ? kWallAircraft * I.wall_area + kSkirtAircraft * I.skirt_area
                                              : kWallUav * I.wall_area + kTrunkUav * I.trunk_area);
    base = double(cfg.points) / area;
  }
  I.density = base;
}
SynthScene::~SynthScene() = default;
const SynthConfig& SynthScene::config() const { return impl_->cfg; }
double SynthScene::density() const { return impl_->density; }
int64_t SynthScene::num_buildings() const { return int64_t(impl_->buildings.size()); }
int64_t SynthScene::num_trees() const { return int64_t(impl_->trees.size()); }
SynthSurface SynthScene::top(double x, double y) const { return impl_->top(x, y); }
double SynthScene::ground_z(double x, double y) const { return impl_->terrain(x, y); }
double SynthScene::surface_z(double x, double y) const {
  const double z = impl_->top(x, y).z;
  return impl_->cfg.aircraft() ? impl_->smooth_z(x, y, z) : z;
}
double SynthScene::road_distance(double x, double y) const { return impl_->road_dist(x, y); }

PointCloud SynthScene::prototype() const {
  const SynthConfig& c = impl_->cfg;
  PointCloud p;
  p.origin = Eigen::Vector3d(c.origin_x, c.origin_y, c.origin_z);
  p.rgb.clear();
  p.classification.clear();
  if (c.lambert93) {
    p.crs.wkt = kLambert93;
    p.crs.epsg = 2154;
    p.crs.name = "RGF93 v1 / Lambert-93";
  }
  p.las.scale = Eigen::Vector3d(0.001, 0.001, 0.001);
  p.las.offset = p.origin;
  p.las.point_format = 7;
  p.las.version_minor = 4;
  p.las.valid = true;
  p.las.system_identifier = "terraseg-synth";
  p.las.generating_software = "terraseg-synth";
  return p;
}

SynthStats SynthScene::generate(const std::function<void(const PointCloud&)>& sink) const {
  const Impl& I = *impl_;
  const SynthConfig& c = I.cfg;
  const bool air = c.aircraft();
  const double d = I.density, sigma = air ? c.noise_aircraft : c.noise_uav;
  SynthStats st;
  st.density = d;
  st.buildings = int64_t(I.buildings.size());
  st.trees = int64_t(I.trees.size());
  // objects by home cell
  std::vector<std::vector<int>> bhome(size_t(I.gn) * I.gn), thome(size_t(I.gn) * I.gn);
  for (size_t k = 0; k < I.buildings.size(); ++k) bhome[I.buildings[k].home_cell].push_back(int(k));
  for (size_t k = 0; k < I.trees.size(); ++k) thome[I.trees[k].home_cell].push_back(int(k));

  PointCloud chunk = prototype();
  log::Progress progress("synth", uint64_t(I.gn) * I.gn);
  Emitter emit{chunk, st, sigma, I.W};
  for (int gj = 0; gj < I.gn; ++gj)
    for (int gi = 0; gi < I.gn; ++gi) {
      const int cell = gj * I.gn + gi;
      Rng r(mix64(uint64_t(c.seed) ^ (uint64_t(cell) << 20) ^ 0xabcdefULL));
      chunk.xyz.clear(), chunk.rgb.clear(), chunk.classification.clear();
      const double x0 = gi * c.gen_cell, y0 = gj * c.gen_cell;
      const double x1 = std::min(I.W, x0 + c.gen_cell), y1 = std::min(I.W, y0 + c.gen_cell);
      double expect = d * (x1 - x0) * (y1 - y0);
      int64_t n = int64_t(expect);
      if (r.u() < expect - double(n)) ++n;
      I.top_points(x0, y0, x1, y1, n, r, emit);
      // facades of the buildings homed here
      for (int id : bhome[cell]) I.facade_points(I.buildings[id], r, emit);
      // trunks (uav) or vertical crown skirts (aircraft) of the trees homed here
      for (int id : thome[cell]) I.tree_points(I.trees[id], r, emit);
      st.points += int64_t(chunk.size());
      if (!chunk.empty()) sink(chunk);
      progress.add(1);
    }
  progress.finish();
  return st;
}

PointCloud synthesize_cloud(const SynthConfig& cfg, SynthStats* stats) {
  SynthScene scene(cfg);
  PointCloud all = scene.prototype();
  auto t0 = std::chrono::steady_clock::now();
  SynthStats st = scene.generate([&](const PointCloud& chunk) {
    all.xyz.insert(all.xyz.end(), chunk.xyz.begin(), chunk.xyz.end());
    all.rgb.insert(all.rgb.end(), chunk.rgb.begin(), chunk.rgb.end());
    all.classification.insert(all.classification.end(), chunk.classification.begin(), chunk.classification.end());
  });
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (stats) *stats = st;
  return all;
}

SynthStats synthesize_to_file(const SynthConfig& cfg, const std::string& output, const std::string& mesh_path) {
  auto t0 = std::chrono::steady_clock::now();
  SynthScene scene(cfg);
  log::info("synth: " + cfg.style + " scene " + std::to_string(int(cfg.size_m)) + " m, " +
            std::to_string(scene.num_buildings()) + " buildings, " + std::to_string(scene.num_trees()) + " trees");
  SynthStats st;
  {
    // The first chunk is the prototype: writers take the columns present from it.
    std::unique_ptr<PointWriter> writer;
    st = scene.generate([&](const PointCloud& chunk) {
      if (!writer) writer = open_writer(output, chunk);
      writer->write(chunk);
    });
    if (!writer) throw Error(output, "the scene has no points");
    writer->close();
  }
  if (!mesh_path.empty()) write_synth_mesh(scene, mesh_path);
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

}  // namespace terraseg
