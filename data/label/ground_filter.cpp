#include "data/label/ground_filter.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>

#include "data/core/error.hpp"
#include "data/geom/raster.hpp"

namespace terraseg {

namespace {
void xy_bounds(const std::vector<Eigen::Vector3f>& pts, double& xmin, double& xmax, double& ymin, double& ymax) {
  xmin = pts[0].x(), xmax = xmin, ymin = pts[0].y(), ymax = ymin;
  for (const auto& p : pts) {
    xmin = std::min<double>(xmin, p.x());
    xmax = std::max<double>(xmax, p.x());
    ymin = std::min<double>(ymin, p.y());
    ymax = std::max<double>(ymax, p.y());
  }
}

// Breadth-first flood over the 4-neighbours of an nx x ny grid (index j * nx + i)
// from the cells in `q`: enter(from, to) is asked once per neighbour of each
// dequeued cell and returns true when `to` is taken (it is then queued).
template <class Enter>
void flood4(std::deque<size_t>& q, int nx, int ny, Enter enter) {
  const int di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
  while (!q.empty()) {
    const size_t k = q.front();
    q.pop_front();
    const int i = int(k % nx), j = int(k / nx);
    for (int e = 0; e < 4; ++e) {
      const int a = i + di[e], b = j + dj[e];
      if (a < 0 || b < 0 || a >= nx || b >= ny) continue;
      const size_t n = size_t(b) * nx + a;
      if (enter(k, n)) q.push_back(n);
    }
  }
}

// Cells equal to `none` take the value of the nearest filled cell (4-connected BFS).
void fill_empty_from_nearest(std::vector<double>& grid, int nx, int ny, double none) {
  std::deque<size_t> q;
  for (size_t k = 0; k < grid.size(); ++k)
    if (grid[k] != none) q.push_back(k);
  flood4(q, nx, ny, [&](size_t from, size_t to) {
    if (grid[to] != none) return false;
    grid[to] = grid[from];
    return true;
  });
}
}  // namespace

std::vector<uint8_t> csf_ground(const std::vector<Eigen::Vector3f>& pts, const CsfConfig& cfg) {
  std::vector<uint8_t> out(pts.size(), 0);
  if (pts.empty()) return out;
  const double res = cfg.cloth_resolution;
  double xmin, xmax, ymin, ymax;
  xy_bounds(pts, xmin, xmax, ymin, ymax);
  const double x0 = xmin - res, y0 = ymin - res;
  const long long nxl = static_cast<long long>(std::ceil((xmax - x0) / res)) + 2;
  const long long nyl = static_cast<long long>(std::ceil((ymax - y0) / res)) + 2;
  if (nxl * nyl > 400000000LL)
    throw Error("cloth simulation", "cloth of " + std::to_string(nxl) + " x " + std::to_string(nyl) +
                                        " particles is too large; raise cloth_resolution");
  const int nx = int(nxl), ny = int(nyl);
  const size_t np = size_t(nx) * ny;
  auto id = [nx](int i, int j) { return size_t(j) * nx + i; };

  // Lowest real point (= highest inverted point) under each particle.
  const double kNone = -std::numeric_limits<double>::infinity();
  std::vector<double> ihv(np, kNone);
  for (const auto& p : pts) {
    int i = int(std::lround((p.x() - x0) / res)), j = int(std::lround((p.y() - y0) / res));
    i = std::clamp(i, 0, nx - 1);
    j = std::clamp(j, 0, ny - 1);
    double zi = -double(p.z());
    double& h = ihv[id(i, j)];
    if (zi > h) h = zi;
  }
  // Empty particles take the value of the nearest filled one (grid BFS).
  fill_empty_from_nearest(ihv, nx, ny, kNone);
  double top = *std::max_element(ihv.begin(), ihv.end());
  std::vector<double> h(np, top + res), hp(np, top + res);
  std::vector<uint8_t> mov(np, 1);
  const int n = cfg.rigidness;
  const double single = 1.0 - std::pow(0.7, n), dbl = 0.5 * (1.0 - std::pow(0.4, n));
  const double drop = cfg.gravity * cfg.time_step * cfg.time_step, keep = 1.0 - cfg.damping;
  auto spring = [&](size_t a, size_t b) {
    double d = h[b] - h[a];
    if (mov[a] && mov[b]) {
      h[a] += d * dbl;
      h[b] -= d * dbl;
    } else if (mov[a]) {
      h[a] += d * single;
    } else if (mov[b]) {
      h[b] -= d * single;
    }
  };
  for (int it = 0; it < cfg.max_iterations; ++it) {
    for (size_t k = 0; k < np; ++k) {
      if (!mov[k]) continue;
      double cur = h[k];
      h[k] = cur + (cur - hp[k]) * keep - drop;
      hp[k] = cur;
    }
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i) spring(id(i, j), id(i + 1, j));
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i < nx; ++i) spring(id(i, j), id(i, j + 1));
    double maxdiff = 0;
    size_t moving = 0;
    for (size_t k = 0; k < np; ++k) {
      if (!mov[k]) continue;
      ++moving;
      maxdiff = std::max(maxdiff, std::abs(h[k] - hp[k]));
      if (h[k] < ihv[k]) {
        h[k] = ihv[k];
        mov[k] = 0;
      }
    }
    if (moving == 0 || (it > 0 && maxdiff < cfg.stop_displacement)) break;
  }
  if (cfg.slope_smoothing) {
    std::deque<size_t> q;
    for (size_t k = 0; k < np; ++k)
      if (!mov[k]) q.push_back(k);
    flood4(q, nx, ny, [&](size_t, size_t m) {
      if (!mov[m] || h[m] - ihv[m] >= cfg.smoothing_height) return false;
      h[m] = ihv[m];
      mov[m] = 0;
      return true;
    });
  }
  for (size_t k = 0; k < pts.size(); ++k) {
    const auto& p = pts[k];
    double fx = (p.x() - x0) / res, fy = (p.y() - y0) / res;
    int i = std::clamp(int(std::floor(fx)), 0, nx - 2), j = std::clamp(int(std::floor(fy)), 0, ny - 2);
    double tx = std::clamp(fx - i, 0.0, 1.0), ty = std::clamp(fy - j, 0.0, 1.0);
    double c = (1 - tx) * (1 - ty) * h[id(i, j)] + tx * (1 - ty) * h[id(i + 1, j)] +
               (1 - tx) * ty * h[id(i, j + 1)] + tx * ty * h[id(i + 1, j + 1)];
    out[k] = std::abs(-double(p.z()) - c) < cfg.class_threshold ? 1 : 0;
  }
  return out;
}

PmfRaster::PmfRaster(double x0, double y0, double c, double x1, double y1) : xmin(x0), ymin(y0), cell(c) {
  const long long nxl = static_cast<long long>(std::floor((x1 - x0) / c)) + 1;
  const long long nyl = static_cast<long long>(std::floor((y1 - y0) / c)) + 1;
  if (nxl * nyl > 400000000LL)
    throw Error("morphological filter", "raster of " + std::to_string(nxl) + " x " + std::to_string(nyl) +
                                            " cells is too large; raise cell_size");
  nx = int(nxl), ny = int(nyl);
  z.assign(size_t(nx) * ny, std::numeric_limits<double>::infinity());
}

size_t PmfRaster::cell_of(double x, double y) const {
  const int i = std::clamp(int((x - xmin) / cell), 0, nx - 1), j = std::clamp(int((y - ymin) / cell), 0, ny - 1);
  return size_t(j) * nx + i;
}

void PmfRaster::add(double x, double y, double zz) {
  double& v = z[cell_of(x, y)];
  v = std::min(v, zz);
}

void PmfRaster::to_thresholds(const PmfConfig& cfg) {
  const double kNone = std::numeric_limits<double>::infinity();
  fill_empty_from_nearest(z, nx, ny, kNone);  // empty cells: nearest filled cell
  std::vector<double> surf = z;
  std::fill(z.begin(), z.end(), kNone);
  double prev_w = 0;
  for (int k = 0;; ++k) {
    double w = cfg.exponential ? cell * (2.0 * std::pow(cfg.base, k) + 1.0) : cell * (2.0 * (k + 1) * cfg.base + 1.0);
    if (w > cfg.max_window_size) break;
    double dh = k == 0 ? cfg.initial_distance
                       : std::min(cfg.slope * (w - prev_w) + cfg.initial_distance, cfg.max_distance);
    int half = int(std::lround((w / cell - 1.0) / 2.0));
    raster::opening(surf, nx, ny, half);
    for (size_t c = 0; c < z.size(); ++c) z[c] = std::min(z[c], surf[c] + dh);
    prev_w = w;
  }
}

std::vector<uint8_t> pmf_ground(const std::vector<Eigen::Vector3f>& pts, const PmfConfig& cfg) {
  std::vector<uint8_t> out(pts.size(), 1);
  if (pts.empty()) return out;
  double xmin, xmax, ymin, ymax;
  xy_bounds(pts, xmin, xmax, ymin, ymax);
  PmfRaster r(xmin, ymin, cfg.cell_size, xmax, ymax);
  for (const auto& p : pts) r.add(p.x(), p.y(), p.z());
  r.to_thresholds(cfg);
  for (size_t k = 0; k < pts.size(); ++k) out[k] = r.ground(pts[k].x(), pts[k].y(), pts[k].z());
  return out;
}

std::vector<uint8_t> ground_filter(const std::vector<Eigen::Vector3f>& pts, const GroundFilterConfig& cfg) {
  if (cfg.method == "csf") return csf_ground(pts, cfg.csf);
  if (cfg.method == "pmf") return pmf_ground(pts, cfg.pmf);
  throw Error("ground filter", "unknown method '" + cfg.method + "'");
}

GroundErrors ground_errors(const std::vector<uint8_t>& t, const std::vector<uint8_t>& p) {
  if (t.size() != p.size()) throw Error("ground errors", "truth and prediction differ in length");
  GroundErrors e;
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i]) {
      ++e.ground;
      if (!p[i]) ++e.ground_as_object;
    } else {
      ++e.object;
      if (p[i]) ++e.object_as_ground;
    }
  }
  return e;
}

}  // namespace terraseg
