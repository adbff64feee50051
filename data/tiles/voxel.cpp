#include "data/tiles/voxel.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "data/core/error.hpp"
#include "data/geom/raster.hpp"

namespace terraseg {

namespace {
enum Feat {
  fOcc,
  fCount,
  fZRel,
  fHag,
  fZTile,
  fZInVoxel,
  fLinearity,
  fPlanarity,
  fSphericity,
  fVerticality,
  fRoughness,
  fDepth,
  fR,
  fG,
  fB,
  fHasColour,
  fMultiReturn,
  fNotLast,
  fHasReturns,
  kNumFeat
};

struct Acc {
  uint32_t n = 0;
  float sx = 0, sy = 0, sz = 0;  // sums relative to the voxel corner (metres)
  float sxx = 0, sxy = 0, sxz = 0, syy = 0, syz = 0, szz = 0;
  float r = 0, g = 0, b = 0;
  uint32_t votes[3] = {0, 0, 0};
  uint32_t multi = 0, not_last = 0;  // points that are one of several returns / not the last one
};

void box_1d(std::vector<float>& v, int nx, int ny, int radius, bool along_x) {
  if (radius <= 0) return;
  std::vector<float> out(v.size());
  int len = along_x ? nx : ny;
  for (int a = 0; a < (along_x ? ny : nx); ++a) {
    for (int b = 0; b < len; ++b) {
      double s = 0;
      int lo = std::max(0, b - radius), hi = std::min(len - 1, b + radius);
      for (int c = lo; c <= hi; ++c) s += along_x ? v[size_t(c) * ny + a] : v[size_t(a) * ny + c];
      (along_x ? out[size_t(b) * ny + a] : out[size_t(a) * ny + b]) = float(s / (hi - lo + 1));
    }
  }
  v.swap(out);
}

// Coarse DTM over a square of `ext` metres, cell `cell`: lowest point per
// cell, empty cells filled by repeated neighbour averaging, opening, smoothing.
struct Dtm {
  int n = 0;
  double cell = 1;
  std::vector<float> z;  // n*n, index i*n + j (i along x)
  float at(double x, double y) const {  // bilinear at metres (relative to the extent corner)
    double fx = x / cell - 0.5, fy = y / cell - 0.5;
    int i0 = int(std::floor(fx)), j0 = int(std::floor(fy));
    double tx = fx - i0, ty = fy - j0;
    auto g = [&](int i, int j) {
      i = std::clamp(i, 0, n - 1);
      j = std::clamp(j, 0, n - 1);
      return double(z[size_t(i) * n + j]);
    };
    return float((1 - tx) * (1 - ty) * g(i0, j0) + tx * (1 - ty) * g(i0 + 1, j0) + (1 - tx) * ty * g(i0, j0 + 1) +
                 tx * ty * g(i0 + 1, j0 + 1));
  }
};

Dtm estimate_dtm(const std::vector<float>& px, const std::vector<float>& py, const std::vector<float>& pz,
                 double ext, const VoxelConfig& cfg) {
  Dtm d;
  d.cell = cfg.dtm_cell;
  d.n = std::max(1, int(std::ceil(ext / cfg.dtm_cell - 1e-9)));
  const int n = d.n;
  const float kEmpty = std::numeric_limits<float>::max();
  d.z.assign(size_t(n) * n, kEmpty);
  for (size_t k = 0; k < px.size(); ++k) {
    int i = std::clamp(int(px[k] / d.cell), 0, n - 1), j = std::clamp(int(py[k] / d.cell), 0, n - 1);
    float& c = d.z[size_t(i) * n + j];
    c = std::min(c, pz[k]);
  }
  // Fill empty cells: repeated passes, each empty cell next to filled ones takes their mean.
  std::vector<uint8_t> known(d.z.size());
  size_t filled = 0;
  for (size_t k = 0; k < d.z.size(); ++k) filled += (known[k] = d.z[k] != kEmpty);
  if (filled == 0) {
    std::fill(d.z.begin(), d.z.end(), 0.f);
    return d;
  }
  while (filled < d.z.size()) {
    std::vector<uint8_t> nk = known;
    std::vector<float> nz = d.z;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        size_t k = size_t(i) * n + j;
        if (known[k]) continue;
        double s = 0;
        int c = 0;
        for (int di = -1; di <= 1; ++di)
          for (int dj = -1; dj <= 1; ++dj) {
            int a = i + di, b = j + dj;
            if (a < 0 || b < 0 || a >= n || b >= n) continue;
            size_t kk = size_t(a) * n + b;
            if (known[kk]) s += d.z[kk], ++c;
          }
        if (c) nz[k] = float(s / c), nk[k] = 1, ++filled;
      }
    known.swap(nk);
    d.z.swap(nz);
  }
  int r_open = int(std::lround(cfg.dtm_open / d.cell / 2));
  raster::opening(d.z, n, n, r_open);
  int r_s = int(std::lround(cfg.dtm_smooth / d.cell / 2));
  box_1d(d.z, n, n, r_s, true);
  box_1d(d.z, n, n, r_s, false);
  return d;
}

float percentile(std::vector<float> v, double pct) {
  if (v.empty()) return 0.f;
  size_t k = std::min(v.size() - 1, size_t(pct / 100.0 * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

inline float clampf(float x, float lo, float hi) { return std::min(hi, std::max(lo, x)); }
}  // namespace

const std::vector<std::string>& voxel_feature_names() {
  static const std::vector<std::string> names = {
      "occupancy", "count",      "z_rel",     "hag",        "z_tile",      "z_in_voxel",
      "linearity", "planarity",  "sphericity", "verticality", "roughness",  "depth",
      "r",         "g",          "b",          "has_colour", "multi_return", "not_last_return", "has_returns"};
  return names;
}

int voxel_feature_index(const std::string& name) {
  const auto& n = voxel_feature_names();
  auto it = std::find(n.begin(), n.end(), name);
  if (it == n.end()) throw Error("voxel features", "unknown feature '" + name + "'");
  return int(it - n.begin());
}

Eigen::Vector3d VoxelTile::voxel_centre(size_t v) const {
  const auto& c = coords[v];
  double a = column_anchor.empty() ? 0.0 : column_anchor[size_t(c[0]) * ny + c[1]];
  return origin + Eigen::Vector3d((c[0] + 0.5) * voxel_size, (c[1] + 0.5) * voxel_size, a + (c[2] + 0.5) * voxel_size);
}

void Tiling::tile_of(double x, double y, int& ix, int& iy) const {
  ix = int(std::floor((x - grid_origin.x()) / tile_size));
  iy = int(std::floor((y - grid_origin.y()) / tile_size));
}

Tiling make_tiling(const VoxelConfig& cfg, const Eigen::Vector2d& min_xy, const Eigen::Vector2d& max_xy) {
  Tiling t;
  t.tile_size = cfg.tile_size_m();
  t.halo = cfg.halo_m();
  t.grid_origin = Eigen::Vector2d(std::floor(min_xy.x() / t.tile_size) * t.tile_size,
                                  std::floor(min_xy.y() / t.tile_size) * t.tile_size);
  t.nx_tiles = std::max(1, int(std::floor((max_xy.x() - t.grid_origin.x()) / t.tile_size)) + 1);
  t.ny_tiles = std::max(1, int(std::floor((max_xy.y() - t.grid_origin.y()) / t.tile_size)) + 1);
  return t;
}

namespace {

// The tile's voxel grid: N x N columns of NZ layers of vs metres.
struct Grid {
  int N, NZ;
  float vs, inv, halo_m;
  explicit Grid(const VoxelConfig& cfg)
      : N(cfg.tile_nxy()),
        NZ(cfg.tile_z),
        vs(float(cfg.voxel_size)),
        inv(1.f / float(cfg.voxel_size)),
        halo_m(float(cfg.halo_m())) {}
};

// Step 1: column of every point (-1 outside the extent) and the coordinates,
// relative to the extent corner, of the points inside.
struct Columns {
  std::vector<int32_t> col;
  std::vector<float> ex, ey, ez;
};

Columns columns_of(const TilePoints& pts, const Grid& g) {
  const int N = g.N;
  const float vs = g.vs, inv = g.inv, halo_m = g.halo_m;
  Columns cs;
  std::vector<int32_t>& col = cs.col;
  std::vector<float>&ex = cs.ex, &ey = cs.ey, &ez = cs.ez;
  col.resize(pts.n);
  ex.reserve(pts.n), ey.reserve(pts.n), ez.reserve(pts.n);
  for (size_t i = 0; i < pts.n; ++i) {
    float x = pts.x[i] + halo_m, y = pts.y[i] + halo_m;
    int ix = int(std::floor(x * inv)), iy = int(std::floor(y * inv));
    // float rounding at the extent's border (matters with halo 0): snap back in
    if (ix == -1 && x > -1e-3f) ix = 0;
    if (iy == -1 && y > -1e-3f) iy = 0;
    if (ix == N && x < N * vs + 1e-3f) ix = N - 1;
    if (iy == N && y < N * vs + 1e-3f) iy = N - 1;
    if (ix < 0 || iy < 0 || ix >= N || iy >= N) {
      col[i] = -1;
      continue;
    }
    col[i] = ix * N + iy;
    ex.push_back(x), ey.push_back(y), ez.push_back(pts.z[i]);
  }
  return cs;
}

// Step 2: the tile's low height, its origin z and the anchor of every column
// (the DTM with z_anchor "ground", else 0). Heights relative to z_ref.
struct Anchors {
  float zlow = 0, ref = 0;
  std::vector<float> dtm_col;  // DTM height per column
};

Anchors anchor_columns(const Columns& cs, const VoxelConfig& cfg, const Grid& g, const Eigen::Vector2d& core_min,
                       double z_ref, VoxelTile& t) {
  const int N = g.N;
  const float vs = g.vs, inv = g.inv;
  Anchors an;
  an.zlow = percentile(cs.ez, cfg.tile_min_percentile);
  an.ref = an.zlow - float(cfg.z_margin);  // origin.z relative to z_ref
  an.dtm_col.assign(size_t(N) * N, an.zlow);
  if (cfg.z_anchor == "ground" && !cs.ez.empty()) {
    Dtm d = estimate_dtm(cs.ex, cs.ey, cs.ez, N * cfg.voxel_size, cfg);
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j) an.dtm_col[size_t(i) * N + j] = d.at((i + 0.5) * vs, (j + 0.5) * vs);
    float mn = *std::min_element(an.dtm_col.begin(), an.dtm_col.end());
    an.ref = std::min(an.ref, mn - float(cfg.z_margin));
  }
  t.origin = Eigen::Vector3d(core_min.x() - cfg.halo_m(), core_min.y() - cfg.halo_m(), z_ref + an.ref);
  t.column_anchor.resize(size_t(N) * N);
  for (size_t c = 0; c < t.column_anchor.size(); ++c) {
    float a = cfg.z_anchor == "ground" ? an.dtm_col[c] - float(cfg.z_margin) - an.ref : 0.f;
    t.column_anchor[c] = std::floor(a * inv + 1e-4f) * vs;  // multiple of the voxel size
  }
  return an;
}

// Step 3: per-voxel sums in a dense grid (grid: voxel of each cell or -1;
// pv: voxel of each point or -1).
struct Accumulated {
  std::vector<int32_t> grid;
  std::vector<Acc> acc;
  std::vector<int32_t> pv;
};

Accumulated accumulate(const TilePoints& pts, const std::vector<int32_t>& col, float ref, const VoxelTile& t,
                       const Grid& g, bool returns) {
  const int N = g.N, NZ = g.NZ;
  const float vs = g.vs, inv = g.inv, halo_m = g.halo_m;
  const bool labelled = pts.cls != nullptr, colour = pts.rgb != nullptr;
  Accumulated r;
  r.grid.assign(size_t(N) * N * NZ, -1);
  r.acc.reserve(pts.n / 2 + 16);
  r.pv.assign(pts.n, -1);
  for (size_t i = 0; i < pts.n; ++i) {
    int c = col[i];
    if (c < 0) continue;
    float zr = pts.z[i] - ref - t.column_anchor[c];
    int iz = std::clamp(int(std::floor(zr * inv)), 0, NZ - 1);
    size_t key = size_t(c) * NZ + iz;
    int32_t v = r.grid[key];
    if (v < 0) {
      v = r.grid[key] = int32_t(r.acc.size());
      r.acc.emplace_back();
    }
    r.pv[i] = v;
    Acc& a = r.acc[v];
    int ix = c / N, iy = c % N;
    float lx = pts.x[i] + halo_m - ix * vs, ly = pts.y[i] + halo_m - iy * vs, lz = zr - iz * vs;
    a.n++;
    a.sx += lx, a.sy += ly, a.sz += lz;
    a.sxx += lx * lx, a.sxy += lx * ly, a.sxz += lx * lz, a.syy += ly * ly, a.syz += ly * lz, a.szz += lz * lz;
    if (colour) a.r += pts.rgb[i][0], a.g += pts.rgb[i][1], a.b += pts.rgb[i][2];
    if (labelled && pts.cls[i] < 3) a.votes[pts.cls[i]]++;
    if (returns) {
      a.multi += (pts.returns[i] & kMultiReturn) != 0;
      a.not_last += (pts.returns[i] & kNotLastReturn) != 0;
    }
  }
  return r;
}

// Step 4: deterministic voxel order (x, y, z), independent of the point order;
// fills t.coords.
void order_voxels(Accumulated& r, const Grid& g, VoxelTile& t) {
  const int N = g.N, NZ = g.NZ;
  const size_t V = r.acc.size();
  std::vector<int32_t> remap(V);
  t.coords.resize(V);
  int32_t next = 0;
  for (size_t key = 0; key < r.grid.size(); ++key) {
    int32_t v = r.grid[key];
    if (v < 0) continue;
    remap[v] = next;
    r.grid[key] = next;
    size_t c = key / NZ;
    t.coords[next] = {int16_t(c / N), int16_t(c % N), int16_t(key % NZ)};
    ++next;
  }
  std::vector<Acc> sorted(V);
  for (size_t v = 0; v < V; ++v) sorted[remap[v]] = r.acc[v];
  r.acc.swap(sorted);
  for (auto& p : r.pv)
    if (p >= 0) p = remap[p];
}

// Step 5: per-voxel means (about the voxel corner) and first/second raw
// moments in the tile frame (x, y from the extent corner, z = layer index *
// vs), so a neighbourhood's moments are plain sums; the top layer of each
// column; the mean point count per voxel.
struct Mom {
  double m[9];  // x y z xx xy xz yy yz zz
};
struct Moments {
  std::vector<Eigen::Vector3f> mean;
  std::vector<Mom> mom;
  std::vector<int16_t> top;
  float mean_n = 1.f;
};

Moments voxel_moments(const std::vector<Acc>& acc, const VoxelTile& t, const Grid& g) {
  const int N = g.N;
  const float vs = g.vs;
  const size_t V = acc.size();
  Moments r;
  r.mean.resize(V);
  r.mom.resize(V);
  r.top.assign(size_t(N) * N, -1);
  double total_n = 0;
  for (size_t v = 0; v < V; ++v) {
    const Acc& a = acc[v];
    const double in = 1.0 / a.n;
    r.mean[v] = Eigen::Vector3f(a.sx, a.sy, a.sz) * float(in);
    const auto& cv = t.coords[v];
    // offset of the voxel corner; E[(p+o)(p+o)^T] = E[pp^T] + o E[p]^T + E[p] o^T + o o^T
    const double ox = cv[0] * double(vs), oy = cv[1] * double(vs), oz = cv[2] * double(vs);
    const double mx = a.sx * in, my = a.sy * in, mz = a.sz * in;
    Mom& M = r.mom[v];
    M.m[0] = mx + ox, M.m[1] = my + oy, M.m[2] = mz + oz;
    M.m[3] = a.sxx * in + 2 * ox * mx + ox * ox;
    M.m[4] = a.sxy * in + ox * my + oy * mx + ox * oy;
    M.m[5] = a.sxz * in + ox * mz + oz * mx + ox * oz;
    M.m[6] = a.syy * in + 2 * oy * my + oy * oy;
    M.m[7] = a.syz * in + oy * mz + oz * my + oy * oz;
    M.m[8] = a.szz * in + 2 * oz * mz + oz * oz;
    size_t c = size_t(cv[0]) * N + cv[1];
    r.top[c] = std::max(r.top[c], cv[2]);
    total_n += a.n;
  }
  r.mean_n = V ? float(total_n / V) : 1.f;
  return r;
}

// Summed moments of the occupied voxels within geom_radius of voxel v (each
// voxel weighted equally); m: their count, npts: their points.
void neighbourhood_moments(size_t v, const Accumulated& r, const Moments& mo, const VoxelTile& t, const Grid& g,
                           int R, double S[9], int& m, uint32_t& npts) {
  const int N = g.N, NZ = g.NZ;
  const float vs = g.vs, inv = g.inv;
  const auto& cv = t.coords[v];
  const size_t c = size_t(cv[0]) * N + cv[1];
  for (int dx = -R; dx <= R; ++dx) {
    int x = cv[0] + dx;
    if (x < 0 || x >= N) continue;
    for (int dy = -R; dy <= R; ++dy) {
      int y = cv[1] + dy;
      if (y < 0 || y >= N) continue;
      size_t cc = size_t(x) * N + y;
      // Neighbouring columns can have other anchors: compare in metres.
      float dz_anchor = t.column_anchor[cc] - t.column_anchor[c];
      int zshift = int(std::lround(dz_anchor * inv));
      for (int dz = -R; dz <= R; ++dz) {
        int z = cv[2] + dz - zshift;
        if (z < 0 || z >= NZ) continue;
        int32_t w = r.grid[cc * NZ + z];
        if (w < 0) continue;
        if (zshift == 0) {
          const double* q = mo.mom[w].m;
          for (int k = 0; k < 9; ++k) S[k] += q[k];
        } else {  // the neighbour's layers are shifted: express it in this column's layer frame
          const double* q = mo.mom[w].m;
          const double sz = double(zshift) * vs;  // z_here = z_there + sz
          S[0] += q[0], S[1] += q[1], S[2] += q[2] + sz;
          S[3] += q[3], S[4] += q[4], S[5] += q[5] + sz * q[0];
          S[6] += q[6], S[7] += q[7] + sz * q[1], S[8] += q[8] + 2 * sz * q[2] + sz * sz;
        }
        ++m;
        npts += r.acc[w].n;
      }
    }
  }
}

// Linearity, planarity, sphericity, verticality and roughness of voxel v's
// neighbourhood (left 0 with fewer than 3 points or a degenerate spread).
void shape_features(size_t v, const Accumulated& r, const Moments& mo, const VoxelTile& t, const Grid& g,
                    const VoxelConfig& cfg, float* f) {
  double S[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  int m = 0;
  uint32_t npts = 0;
  neighbourhood_moments(v, r, mo, t, g, cfg.geom_radius, S, m, npts);
  if (npts < 3) return;
  const double im = 1.0 / m;
  const double ux = S[0] * im, uy = S[1] * im, uz = S[2] * im;
  Eigen::Matrix3d C;
  C(0, 0) = S[3] * im - ux * ux;
  C(0, 1) = C(1, 0) = S[4] * im - ux * uy;
  C(0, 2) = C(2, 0) = S[5] * im - ux * uz;
  C(1, 1) = S[6] * im - uy * uy;
  C(1, 2) = C(2, 1) = S[7] * im - uy * uz;
  C(2, 2) = S[8] * im - uz * uz;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(C);
  Eigen::Vector3d ev = es.eigenvalues().cwiseMax(0.0);  // ascending
  double l1 = ev[2], l2 = ev[1], l3 = ev[0];
  if (l1 > 1e-12) {
    f[fLinearity] = float((l1 - l2) / l1);
    f[fPlanarity] = float((l2 - l3) / l1);
    f[fSphericity] = float(l3 / l1);
    f[fVerticality] = float(1.0 - std::fabs(es.eigenvectors().col(0).z()));
    f[fRoughness] = clampf(float(std::sqrt(l3) / cfg.roughness_scale), 0.f, 1.f);
  }
}

// Step 6: the features, point counts and majority labels of every voxel.
void voxel_features(const TilePoints& pts, const Accumulated& r, const Moments& mo, const Anchors& an,
                    const Grid& g, const VoxelConfig& cfg, bool returns, VoxelTile& t) {
  const int N = g.N, NZ = g.NZ;
  const float vs = g.vs, inv = g.inv;
  const bool labelled = pts.cls != nullptr, colour = pts.rgb != nullptr;
  const size_t V = r.acc.size();
  const int F = kNumFeat;
  t.features.assign(V * F, 0.f);
  t.point_count.resize(V);
  if (labelled) t.labels.resize(V);
  const float extent_m = NZ * vs;
  const float log_h = std::log1p(50.f);
  for (size_t v = 0; v < V; ++v) {
    const Acc& a = r.acc[v];
    const auto& cv = t.coords[v];
    float* f = &t.features[v * F];
    size_t c = size_t(cv[0]) * N + cv[1];
    float zmean = an.ref + t.column_anchor[c] + cv[2] * vs + mo.mean[v].z();  // relative to z_ref
    f[fOcc] = 1.f;
    f[fCount] = float(a.n) / (float(a.n) + mo.mean_n);
    f[fZRel] = clampf((zmean - an.ref - t.column_anchor[c]) / extent_m, 0.f, 1.f);
    float h = zmean - an.dtm_col[c];
    f[fHag] = (h >= 0 ? 1.f : -1.f) * std::log1p(std::fabs(h)) / log_h;
    f[fZTile] = clampf((zmean - an.zlow) / extent_m, -0.5f, 1.5f);
    f[fZInVoxel] = clampf(mo.mean[v].z() * inv, 0.f, 1.f);
    shape_features(v, r, mo, t, g, cfg, f);
    f[fDepth] = clampf((mo.top[c] - cv[2]) * vs / float(cfg.depth_scale), 0.f, 1.f);
    if (colour) {
      float s = float(pts.rgb_scale) / a.n;
      f[fR] = clampf(a.r * s, 0.f, 1.f);
      f[fG] = clampf(a.g * s, 0.f, 1.f);
      f[fB] = clampf(a.b * s, 0.f, 1.f);
      f[fHasColour] = 1.f;
    }
    if (returns) {
      f[fMultiReturn] = float(a.multi) / float(a.n);
      f[fNotLast] = float(a.not_last) / float(a.n);
      f[fHasReturns] = 1.f;
    }
    t.point_count[v] = a.n;
    if (labelled) {
      uint8_t best = kIgnore;
      uint32_t bn = 0;
      for (int k = 0; k < 3; ++k)
        if (a.votes[k] > bn) bn = a.votes[k], best = uint8_t(k);
      t.labels[v] = best;
    }
  }
}

}  // namespace

VoxelTile voxelize_points(const TilePoints& pts, const VoxelConfig& cfg, const Eigen::Vector2d& core_min,
                          double z_ref, std::vector<int32_t>* point_voxel) {
  const Grid g(cfg);
  VoxelTile t;
  t.nx = t.ny = g.N;
  t.nz = g.NZ;
  t.halo = cfg.halo;
  t.voxel_size = cfg.voxel_size;
  t.feature_names = voxel_feature_names();
  // Return information counts only where some point of the tile is one of several
  // returns: single-return captures (photogrammetry, meshes, some LiDAR exports)
  // read as "no return information", not as "nothing is penetrable".
  bool returns = false;
  if (pts.returns)
    for (size_t i = 0; i < pts.n && !returns; ++i) returns = (pts.returns[i] & kMultiReturn) != 0;
  const Columns cs = columns_of(pts, g);
  const Anchors an = anchor_columns(cs, cfg, g, core_min, z_ref, t);
  Accumulated r = accumulate(pts, cs.col, an.ref, t, g, returns);
  order_voxels(r, g, t);
  const Moments mo = voxel_moments(r.acc, t, g);
  voxel_features(pts, r, mo, an, g, cfg, returns, t);
  if (point_voxel) point_voxel->swap(r.pv);
  return t;
}

namespace {
struct CloudView {
  double mx = 1, mz = 1;
  std::array<uint8_t, 256> lut{};
  bool labelled = false, colour = false, returns = false;
  double rgb_scale = 1.0 / 65535.0;
};
CloudView make_view(const PointCloud& cloud, const ClassMap* class_map) {
  CloudView cv;
  cv.mx = cloud.xy_metres_per_unit();
  cv.mz = cloud.z_metres_per_unit();
  cv.labelled = class_map && cloud.has_classification();
  if (cv.labelled) cv.lut = class_map->make_lut();
  cv.colour = cloud.rgb_nonzero();
  cv.returns = cloud.number_of_returns.size() == cloud.size() && cloud.return_number.size() == cloud.size();
  if (cv.colour) {
    uint16_t mx = 0;
    for (const auto& c : cloud.rgb) mx = std::max({mx, c[0], c[1], c[2]});
    cv.rgb_scale = mx <= 255 ? 1.0 / 255.0 : 1.0 / 65535.0;
  }
  return cv;
}

VoxelTile voxelize_indices(const PointCloud& cloud, const CloudView& cv, const std::vector<size_t>* idx,
                           const VoxelConfig& cfg, const Eigen::Vector2d& core_min, std::vector<int32_t>* pv) {
  size_t n = idx ? idx->size() : cloud.size();
  std::vector<float> x(n), y(n), z(n);
  std::vector<uint8_t> cls;
  std::vector<std::array<uint16_t, 3>> rgb;
  std::vector<uint8_t> ret;
  if (cv.labelled) cls.resize(n);
  if (cv.colour) rgb.resize(n);
  if (cv.returns) ret.resize(n);
  const double ox = cloud.origin.x(), oy = cloud.origin.y();
  for (size_t k = 0; k < n; ++k) {
    size_t i = idx ? (*idx)[k] : k;
    const auto& p = cloud.xyz[i];
    x[k] = float((ox + p.x()) * cv.mx - core_min.x());
    y[k] = float((oy + p.y()) * cv.mx - core_min.y());
    z[k] = float(p.z() * cv.mz);
    if (cv.labelled) cls[k] = cv.lut[cloud.classification[i]];
    if (cv.colour) rgb[k] = cloud.rgb[i];
    if (cv.returns) ret[k] = return_bits(cloud.return_number[i], cloud.number_of_returns[i]);
  }
  TilePoints tp;
  tp.n = n;
  tp.x = x.data(), tp.y = y.data(), tp.z = z.data();
  tp.cls = cv.labelled ? cls.data() : nullptr;
  tp.rgb = cv.colour ? rgb.data() : nullptr;
  tp.rgb_scale = cv.rgb_scale;
  tp.returns = cv.returns ? ret.data() : nullptr;
  return voxelize_points(tp, cfg, core_min, cloud.origin.z() * cv.mz, pv);
}
}  // namespace

VoxelTile voxelize_tile(const PointCloud& cloud, const VoxelConfig& cfg, const Eigen::Vector2d& core_min,
                        const ClassMap* class_map, std::vector<int32_t>* point_voxel, int tile_ix, int tile_iy) {
  CloudView cv = make_view(cloud, class_map);
  VoxelTile t = voxelize_indices(cloud, cv, nullptr, cfg, core_min, point_voxel);
  t.tile_ix = tile_ix;
  t.tile_iy = tile_iy;
  return t;
}

std::vector<VoxelTile> voxelize_cloud(const PointCloud& cloud, const VoxelConfig& cfg, const ClassMap* class_map,
                                      std::vector<PointVoxel>* owner) {
  std::vector<VoxelTile> out;
  if (owner) owner->assign(cloud.size(), PointVoxel{});
  if (cloud.empty()) return out;
  CloudView cv = make_view(cloud, class_map);
  Eigen::Vector3d mn, mx;
  cloud.bounds(mn, mx);
  Tiling tl = make_tiling(cfg, mn.head<2>() * cv.mx, mx.head<2>() * cv.mx);
  const size_t T = tl.num_tiles();
  std::vector<std::vector<size_t>> members(T);
  std::vector<std::vector<size_t>> core_pos(T);  // positions (in members) of core points, parallel to core_pt
  std::vector<std::vector<size_t>> core_pt(T);
  for (size_t i = 0; i < cloud.size(); ++i) {
    double x = (cloud.origin.x() + cloud.xyz[i].x()) * cv.mx, y = (cloud.origin.y() + cloud.xyz[i].y()) * cv.mx;
    int cx, cy;
    tl.tile_of(x, y, cx, cy);
    int x0, y0, x1, y1;
    tl.tile_of(x - tl.halo, y - tl.halo, x0, y0);
    tl.tile_of(x + tl.halo, y + tl.halo, x1, y1);
    for (int ix = std::max(0, x0); ix <= std::min(tl.nx_tiles - 1, x1); ++ix)
      for (int iy = std::max(0, y0); iy <= std::min(tl.ny_tiles - 1, y1); ++iy) {
        size_t k = size_t(ix) * tl.ny_tiles + iy;
        if (ix == cx && iy == cy) core_pos[k].push_back(members[k].size()), core_pt[k].push_back(i);
        members[k].push_back(i);
      }
  }
  std::vector<size_t> used;  // tiles with core points (others carry nothing to label)
  for (size_t k = 0; k < T; ++k)
    if (!core_pt[k].empty()) used.push_back(k);
  out.resize(used.size());
#pragma omp parallel for schedule(dynamic, 1)
  for (long u = 0; u < long(used.size()); ++u) {
    const size_t k = used[size_t(u)];
    int ix = int(k / tl.ny_tiles), iy = int(k % tl.ny_tiles);
    std::vector<int32_t> pv;
    VoxelTile t = voxelize_indices(cloud, cv, &members[k], cfg, tl.core_min(ix, iy), &pv);
    t.tile_ix = ix;
    t.tile_iy = iy;
    if (owner)
      for (size_t j = 0; j < core_pt[k].size(); ++j) (*owner)[core_pt[k][j]] = PointVoxel{int32_t(u), pv[core_pos[k][j]]};
    out[size_t(u)] = std::move(t);
  }
  return out;
}

std::vector<uint8_t> backproject_labels(const std::vector<int32_t>& point_voxel,
                                        const std::vector<uint8_t>& voxel_labels) {
  std::vector<uint8_t> out(point_voxel.size(), kIgnore);
  for (size_t i = 0; i < point_voxel.size(); ++i) {
    int32_t v = point_voxel[i];
    if (v >= 0 && size_t(v) < voxel_labels.size()) out[i] = voxel_labels[v];
  }
  return out;
}

}  // namespace terraseg
