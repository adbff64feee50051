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

namespace {

// Per observation: the 16 control points it depends on and their weights.
struct Stencils {
  std::vector<std::array<int, 16>> idx;
  std::vector<std::array<double, 16>> wt;
};
Stencils observation_stencils(const std::vector<FieldObservation>& obs, const SeamField& field, int nx, int ny) {
  const int stride = nx + 3;
  Stencils st{std::vector<std::array<int, 16>>(obs.size()), std::vector<std::array<double, 16>>(obs.size())};
  for (size_t k = 0; k < obs.size(); ++k) {
    int ix, iy;
    double bx[4], by[4];
    locate(obs[k].x, obs[k].y, field.x0(), field.y0(), field.spacing(), nx, ny, ix, iy, bx, by);
    for (int b = 0; b < 4; ++b)
      for (int a = 0; a < 4; ++a) {
        st.idx[k][b * 4 + a] = (iy + b) * stride + ix + a;
        st.wt[k][b * 4 + a] = by[b] * bx[a];
      }
  }
  return st;
}

// Thin-plate energy on the control net (cols x rows): second differences in
// x, y and mixed, as D^T D scaled by smoothness / number of terms.
Eigen::SparseMatrix<double> bending_energy(int cols, int rows_net, double smoothness) {
  std::vector<Eigen::Triplet<double>> reg;
  int rows = 0;
  auto id = [&](int i, int j) { return j * cols + i; };
  for (int j = 0; j < rows_net; ++j)
    for (int i = 0; i < cols; ++i) {
      if (i >= 1 && i + 1 < cols) {
        reg.emplace_back(rows, id(i - 1, j), 1);
        reg.emplace_back(rows, id(i, j), -2);
        reg.emplace_back(rows, id(i + 1, j), 1);
        ++rows;
      }
      if (j >= 1 && j + 1 < rows_net) {
        reg.emplace_back(rows, id(i, j - 1), 1);
        reg.emplace_back(rows, id(i, j), -2);
        reg.emplace_back(rows, id(i, j + 1), 1);
        ++rows;
      }
      if (i + 1 < cols && j + 1 < rows_net) {
        const double r2 = std::sqrt(2.0);
        reg.emplace_back(rows, id(i, j), r2);
        reg.emplace_back(rows, id(i + 1, j), -r2);
        reg.emplace_back(rows, id(i, j + 1), -r2);
        reg.emplace_back(rows, id(i + 1, j + 1), r2);
        ++rows;
      }
    }
  Eigen::SparseMatrix<double> D(rows, cols * rows_net);
  D.setFromTriplets(reg.begin(), reg.end());
  Eigen::SparseMatrix<double> DtD = Eigen::SparseMatrix<double>(D.transpose()) * D;
  DtD *= smoothness / std::max(1, rows);
  return DtD;
}

// One weighted least-squares solve (observation weight x robust weight,
// normalised, plus the bending energy) into the field's coefficients;
// false when no observation has weight left.
bool solve_weighted(const std::vector<FieldObservation>& obs, const Stencils& st, const std::vector<double>& robust,
                    const Eigen::SparseMatrix<double>& DtD, SeamField& field) {
  const int n = int(DtD.rows());
  double wsum = 0;
  for (size_t k = 0; k < obs.size(); ++k) wsum += obs[k].weight * robust[k];
  if (wsum <= 0) return false;
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(obs.size() * 256);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
  for (size_t k = 0; k < obs.size(); ++k) {
    double w = obs[k].weight * robust[k] / wsum;
    if (w <= 0) continue;
    for (int a = 0; a < 16; ++a) {
      rhs[st.idx[k][a]] += w * st.wt[k][a] * obs[k].value;
      for (int b = 0; b < 16; ++b) trip.emplace_back(st.idx[k][a], st.idx[k][b], w * st.wt[k][a] * st.wt[k][b]);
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
  Eigen::VectorXd c = solver.solve(rhs);
  std::copy(c.data(), c.data() + n, field.coefficients().begin());
  return true;
}

// Tukey biweight of each residual, cut at max(4.685 x robust sigma, min_cut).
void tukey_weights(const std::vector<double>& resid, double min_cut, std::vector<double>& robust) {
  std::vector<double> absr(resid.size());
  for (size_t k = 0; k < resid.size(); ++k) absr[k] = std::abs(resid[k]);
  double sigma = 1.4826 * median_of(absr);
  double cut = std::max(4.685 * sigma, min_cut);
  for (size_t k = 0; k < resid.size(); ++k) {
    double u = resid[k] / cut;
    robust[k] = std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
  }
}

FieldFitStats fit_stats(const std::vector<FieldObservation>& obs, const std::vector<double>& robust,
                        const std::vector<double>& resid, double spacing, int grid_x, int grid_y) {
  FieldFitStats st{};
  st.observations = obs.size();
  st.spacing = spacing;
  st.grid_x = grid_x;
  st.grid_y = grid_y;
  double ss = 0, wn = 0;
  st.min_dz = 1e300;
  st.max_dz = -1e300;
  for (size_t k = 0; k < obs.size(); ++k) {
    if (robust[k] <= 0) {
      ++st.outliers;
    } else {
      ss += resid[k] * resid[k];
      wn += 1;
    }
    double f = obs[k].value - resid[k];
    st.min_dz = std::min(st.min_dz, f);
    st.max_dz = std::max(st.max_dz, f);
  }
  st.rms_residual = wn > 0 ? std::sqrt(ss / wn) : 0;
  return st;
}

}  // namespace

SeamField fit_seam_field(const std::vector<FieldObservation>& obs, const Eigen::Vector2d& min,
                         const Eigen::Vector2d& max, const SeamFieldConfig& cfg, FieldFitStats* stats) {
  if (obs.empty()) throw Error("seam field", "no ground differences to fit the non-rigid field to");
  Eigen::Vector2d ext = (max - min).cwiseMax(Eigen::Vector2d(1, 1));
  double s = cfg.spacing > 0 ? cfg.spacing : std::clamp(std::sqrt(ext.x() * ext.y()) / 10.0, 4.0, 50.0);
  int nx = std::max(1, int(std::ceil(ext.x() / s)) + 2);
  int ny = std::max(1, int(std::ceil(ext.y() / s)) + 2);
  SeamField field(min.x() - s, min.y() - s, s, nx, ny);
  const Stencils st = observation_stencils(obs, field, nx, ny);
  const Eigen::SparseMatrix<double> DtD = bending_energy(nx + 3, ny + 3, cfg.smoothness);
  // Iteratively reweighted least squares: solve, residuals, Tukey weights.
  std::vector<double> robust(obs.size(), 1.0), resid(obs.size(), 0.0);
  for (int round = 0; round < cfg.robust_iterations; ++round) {
    if (!solve_weighted(obs, st, robust, DtD, field)) break;
    for (size_t k = 0; k < obs.size(); ++k) resid[k] = obs[k].value - field.eval(obs[k].x, obs[k].y);
    if (round + 1 == cfg.robust_iterations) break;
    tukey_weights(resid, cfg.min_outlier_threshold, robust);
  }
  if (stats) *stats = fit_stats(obs, robust, resid, s, nx + 3, ny + 3);
  return field;
}

}  // namespace terraseg::fusion
