#include "fusion/seam_field.hpp"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <cmath>

#include "data/core/error.hpp"

namespace terraseg::fusion {

namespace {
inline void basis(double u, double b[4]) {
  double u2 = u * u, u3 = u2 * u, v = 1 - u;
  b[0] = v * v * v / 6.0;
  b[1] = (3 * u3 - 6 * u2 + 4) / 6.0;
  b[2] = (-3 * u3 + 3 * u2 + 3 * u + 1) / 6.0;
  b[3] = u3 / 6.0;
}

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  return v[m];
}
}  // namespace

SeamField::SeamField(double x0, double y0, double spacing, int nx_cells, int ny_cells)
    : x0_(x0), y0_(y0), spacing_(spacing), nx_(nx_cells), ny_(ny_cells),
      coeff_(size_t(nx_cells + 3) * size_t(ny_cells + 3), 0.0) {}

// Locates (x, y): cell indices and the 4+4 basis weights.
static void locate(double x, double y, double x0, double y0, double s, int nx, int ny, int& ix, int& iy,
                   double bx[4], double by[4]) {
  double fx = std::clamp((x - x0) / s, 0.0, double(nx));
  double fy = std::clamp((y - y0) / s, 0.0, double(ny));
  ix = std::min(int(std::floor(fx)), nx - 1);
  iy = std::min(int(std::floor(fy)), ny - 1);
  basis(fx - ix, bx);
  basis(fy - iy, by);
}

double SeamField::eval(double x, double y) const {
  if (coeff_.empty()) return 0.0;
  int ix, iy;
  double bx[4], by[4];
  locate(x, y, x0_, y0_, spacing_, nx_, ny_, ix, iy, bx, by);
  const int stride = nx_ + 3;
  double v = 0;
  for (int b = 0; b < 4; ++b) {
    const double* row = &coeff_[size_t(iy + b) * stride + ix];
    v += by[b] * (bx[0] * row[0] + bx[1] * row[1] + bx[2] * row[2] + bx[3] * row[3]);
  }
  return v;
}

SeamField SeamField::shifted(double dx, double dy) const {
  SeamField f = *this;
  f.x0_ += dx;
  f.y0_ += dy;
  return f;
}

SeamField fit_seam_field(const std::vector<FieldObservation>& obs, const Eigen::Vector2d& min,
                         const Eigen::Vector2d& max, const SeamFieldConfig& cfg, FieldFitStats* stats) {
  if (obs.empty()) throw Error("seam field", "no ground differences to fit the non-rigid field to");
  Eigen::Vector2d ext = (max - min).cwiseMax(Eigen::Vector2d(1, 1));
  double s = cfg.spacing > 0 ? cfg.spacing : std::clamp(std::sqrt(ext.x() * ext.y()) / 10.0, 4.0, 50.0);
  int nx = std::max(1, int(std::ceil(ext.x() / s)) + 2);
  int ny = std::max(1, int(std::ceil(ext.y() / s)) + 2);
  SeamField field(min.x() - s, min.y() - s, s, nx, ny);
  const int stride = nx + 3;
  const int n = stride * (ny + 3);

  // Per observation: 16 coefficient indices and weights.
  std::vector<std::array<int, 16>> idx(obs.size());
  std::vector<std::array<double, 16>> wt(obs.size());
  for (size_t k = 0; k < obs.size(); ++k) {
    int ix, iy;
    double bx[4], by[4];
    locate(obs[k].x, obs[k].y, field.x0(), field.y0(), s, nx, ny, ix, iy, bx, by);
    for (int b = 0; b < 4; ++b)
      for (int a = 0; a < 4; ++a) {
        idx[k][b * 4 + a] = (iy + b) * stride + ix + a;
        wt[k][b * 4 + a] = by[b] * bx[a];
      }
  }

  // Thin-plate energy on the control net: second differences in x, y and mixed.
  std::vector<Eigen::Triplet<double>> reg;
  int rows = 0;
  auto id = [&](int i, int j) { return j * stride + i; };
  for (int j = 0; j < ny + 3; ++j)
    for (int i = 0; i < stride; ++i) {
      if (i >= 1 && i + 1 < stride) {
        reg.emplace_back(rows, id(i - 1, j), 1);
        reg.emplace_back(rows, id(i, j), -2);
        reg.emplace_back(rows, id(i + 1, j), 1);
        ++rows;
      }
      if (j >= 1 && j + 1 < ny + 3) {
        reg.emplace_back(rows, id(i, j - 1), 1);
        reg.emplace_back(rows, id(i, j), -2);
        reg.emplace_back(rows, id(i, j + 1), 1);
        ++rows;
      }
      if (i + 1 < stride && j + 1 < ny + 3) {
        const double r2 = std::sqrt(2.0);
        reg.emplace_back(rows, id(i, j), r2);
        reg.emplace_back(rows, id(i + 1, j), -r2);
        reg.emplace_back(rows, id(i, j + 1), -r2);
        reg.emplace_back(rows, id(i + 1, j + 1), r2);
        ++rows;
      }
    }
  Eigen::SparseMatrix<double> D(rows, n);
  D.setFromTriplets(reg.begin(), reg.end());
  Eigen::SparseMatrix<double> DtD = Eigen::SparseMatrix<double>(D.transpose()) * D;
  DtD *= cfg.smoothness / std::max(1, rows);

  std::vector<double> robust(obs.size(), 1.0), resid(obs.size(), 0.0);
  Eigen::VectorXd c = Eigen::VectorXd::Zero(n);
  for (int round = 0; round < cfg.robust_iterations; ++round) {
    double wsum = 0;
    for (size_t k = 0; k < obs.size(); ++k) wsum += obs[k].weight * robust[k];
    if (wsum <= 0) break;
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(obs.size() * 256);
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
    for (size_t k = 0; k < obs.size(); ++k) {
      double w = obs[k].weight * robust[k] / wsum;
      if (w <= 0) continue;
      for (int a = 0; a < 16; ++a) {
        rhs[idx[k][a]] += w * wt[k][a] * obs[k].value;
        for (int b = 0; b < 16; ++b) trip.emplace_back(idx[k][a], idx[k][b], w * wt[k][a] * wt[k][b]);
      }
    }
    Eigen::SparseMatrix<double> N(n, n);
    N.setFromTriplets(trip.begin(), trip.end());
    N += DtD;
    // A tiny ridge keeps control points that no observation and no bending term pins down at 0.
    double tr = 0;
    for (int i = 0; i < n; ++i) tr += N.coeff(i, i);
    Eigen::SparseMatrix<double> I(n, n);
    I.setIdentity();
    N += I * (1e-9 * tr / n + 1e-15);
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(N);
    if (solver.info() != Eigen::Success) throw Error("seam field", "the field's normal equations could not be factorised");
    c = solver.solve(rhs);
    std::copy(c.data(), c.data() + n, field.coefficients().begin());
    std::vector<double> absr(obs.size());
    for (size_t k = 0; k < obs.size(); ++k) {
      resid[k] = obs[k].value - field.eval(obs[k].x, obs[k].y);
      absr[k] = std::abs(resid[k]);
    }
    if (round + 1 == cfg.robust_iterations) break;
    double sigma = 1.4826 * median_of(absr);
    double cut = std::max(4.685 * sigma, cfg.min_outlier_threshold);
    for (size_t k = 0; k < obs.size(); ++k) {
      double u = resid[k] / cut;
      robust[k] = std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
    }
  }
  if (stats) {
    *stats = {};
    stats->observations = obs.size();
    stats->spacing = s;
    stats->grid_x = nx + 3;
    stats->grid_y = ny + 3;
    double ss = 0, wn = 0;
    stats->min_dz = 1e300;
    stats->max_dz = -1e300;
    for (size_t k = 0; k < obs.size(); ++k) {
      if (robust[k] <= 0) {
        ++stats->outliers;
      } else {
        ss += resid[k] * resid[k];
        wn += 1;
      }
      double f = obs[k].value - resid[k];
      stats->min_dz = std::min(stats->min_dz, f);
      stats->max_dz = std::max(stats->max_dz, f);
    }
    stats->rms_residual = wn > 0 ? std::sqrt(ss / wn) : 0;
  }
  return field;
}

}  // namespace terraseg::fusion
