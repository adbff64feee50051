#include "fusion/seam_field.hpp"

#include <Eigen/Dense>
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
  int stride = 0;  // control points per row
};
Stencils observation_stencils(const std::vector<FieldObservation>& obs, const SeamField& field, int nx, int ny) {
  const int stride = nx + 3;
  Stencils st{std::vector<std::array<int, 16>>(obs.size()), std::vector<std::array<double, 16>>(obs.size()), stride};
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
// x, y and mixed, as D^T D divided by the number of terms (times the
// smoothness at the solve).
Eigen::SparseMatrix<double> bending_energy(int cols, int rows_net) {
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
  DtD *= 1.0 / std::max(1, rows);
  return DtD;
}

// Weight, relative to a mean supported control point's data weight, that holds
// a control point no observation reaches at 0.
constexpr double kUnsupportedHold = 10.0;

// Adds to the data normal matrix N a ridge on the control points that no
// observation reaches (data weight < 1% of the mean): there the B-spline
// carries nothing and the field is the trend alone. Without it the thin-plate
// term continues the residual's slope at the edge of the data linearly across
// water or large roofs.
void hold_unsupported(Eigen::SparseMatrix<double>& N) {
  const int n = int(N.rows());
  const Eigen::VectorXd d = N.diagonal();
  double mean = 0;
  int m = 0;
  for (int i = 0; i < n; ++i)
    if (d[i] > 0) {
      mean += d[i];
      ++m;
    }
  mean /= std::max(1, m);
  std::vector<Eigen::Triplet<double>> hold;
  for (int i = 0; i < n; ++i)
    if (d[i] < 1e-2 * mean) hold.emplace_back(i, i, kUnsupportedHold * mean);
  Eigen::SparseMatrix<double> H(n, n);
  H.setFromTriplets(hold.begin(), hold.end());
  N += H;
}

// The data term of the observations k with use(k) (observation weight x robust
// weight, normalised to sum 1): normal matrix and right-hand side; false when
// none has weight left.
// wsum_out: the sum of those weights.
template <class Use>
bool data_normals(const std::vector<FieldObservation>& obs, const Stencils& st, const std::vector<double>& robust,
                  int n, Use use, Eigen::SparseMatrix<double>& N, Eigen::VectorXd& rhs, double* wsum_out = nullptr) {
  double wsum = 0;
  for (size_t k = 0; k < obs.size(); ++k)
    if (use(k)) wsum += obs[k].weight * robust[k];
  if (wsum_out) *wsum_out = wsum;
  if (wsum <= 0) return false;
  // Summed in a band (control point p against the 7 x 7 control points around
  // it: two observations' 4 x 4 stencils meet no farther apart), not as
  // 256 triplets per observation.
  std::vector<double> band(size_t(n) * 49, 0.0);
  rhs = Eigen::VectorXd::Zero(n);
  for (size_t k = 0; k < obs.size(); ++k) {
    const double w = obs[k].weight * robust[k] / wsum;
    if (w <= 0 || !use(k)) continue;
    for (int a = 0; a < 16; ++a) {
      const double wa = w * st.wt[k][a];
      rhs[st.idx[k][a]] += wa * obs[k].value;
      double* row = &band[size_t(st.idx[k][a]) * 49];
      for (int b = 0; b < 16; ++b) row[(b / 4 - a / 4 + 3) * 7 + (b % 4 - a % 4 + 3)] += wa * st.wt[k][b];
    }
  }
  // Every band entry, zero or not: the pattern is the same for every solve of a
  // fit, so the factorisation's ordering is computed once (Factor).
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(size_t(n) * 49);
  const int rows = n / st.stride;
  for (int p = 0; p < n; ++p)
    for (int o = 0; o < 49; ++o) {
      const int i = p % st.stride + o % 7 - 3, j = p / st.stride + o / 7 - 3;
      if (i >= 0 && i < st.stride && j >= 0 && j < rows)
        trip.emplace_back(p, j * st.stride + i, band[size_t(p) * 49 + size_t(o)]);
    }
  N = Eigen::SparseMatrix<double>(n, n);
  N.setFromTriplets(trip.begin(), trip.end());
  return true;
}

// The sparse LDLT of one fit's normal equations: every solve of the fit has the
// same pattern (the control band), so the fill-reducing ordering is analysed once.
struct Factor {
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
  bool analysed = false;
};

// Control coefficients from the data normals plus smoothness x the bending energy.
Eigen::VectorXd solve_normals(Eigen::SparseMatrix<double> N, const Eigen::VectorXd& rhs,
                              const Eigen::SparseMatrix<double>& DtD, double smoothness, bool pin_unsupported,
                              Factor& factor) {
  const int n = int(N.rows());
  if (pin_unsupported) hold_unsupported(N);
  N += smoothness * DtD;
  // A tiny ridge keeps control points that no observation and no bending term pins down at 0.
  const Eigen::VectorXd d = N.diagonal();
  double tr = 0;
  for (int i = 0; i < n; ++i) tr += d[i];
  Eigen::SparseMatrix<double> I(n, n);
  I.setIdentity();
  N += I * (1e-9 * tr / n + 1e-15);
  if (!factor.analysed) {
    factor.ldlt.analyzePattern(N);
    factor.analysed = true;
  }
  factor.ldlt.factorize(N);
  if (factor.ldlt.info() != Eigen::Success)
    throw Error("seam field", "the field's normal equations could not be factorised");
  return factor.ldlt.solve(rhs);
}

// One weighted least-squares solve (observation weight x robust weight,
// normalised, plus the bending energy) into the field's coefficients;
// false when no observation has weight left.
bool solve_weighted(const std::vector<FieldObservation>& obs, const Stencils& st, const std::vector<double>& robust,
                    const Eigen::SparseMatrix<double>& DtD, double smoothness, bool pin_unsupported, Factor& factor,
                    SeamField& field) {
  const int n = int(DtD.rows());
  Eigen::SparseMatrix<double> N;
  Eigen::VectorXd rhs;
  if (!data_normals(obs, st, robust, n, [](size_t) { return true; }, N, rhs)) return false;
  const Eigen::VectorXd c = solve_normals(std::move(N), rhs, DtD, smoothness, pin_unsupported, factor);
  std::copy(c.data(), c.data() + n, field.coefficients().begin());
  return true;
}

// Fold of each observation: blocks of 2 x 2 control cells dealt to the folds
// by a hash, so that a held-out observation's neighbours are mostly held out
// too (the UAV surface and the city points make neighbouring ground
// differences share their errors; a random split would reward fitting them).
std::vector<int> spatial_folds(const std::vector<FieldObservation>& obs, const SeamField& field, int folds) {
  std::vector<int> f(obs.size());
  const double block = 2.0 * field.spacing();
  for (size_t k = 0; k < obs.size(); ++k) {
    const auto i = uint64_t(int64_t(std::floor((obs[k].x - field.x0()) / block)) + (1 << 20));
    const auto j = uint64_t(int64_t(std::floor((obs[k].y - field.y0()) / block)) + (1 << 20));
    uint64_t h = (i * 0x9E3779B97F4A7C15ull) ^ (j * 0xC2B2AE3D27D4EB4Full);
    h ^= h >> 29;
    f[k] = int(h % uint64_t(folds));
  }
  return f;
}

// Spatially blocked cross-validation of the bending weight: for each candidate
// smoothness x 10^(k/2), the field fitted without one fold predicts that fold;
// the candidate with the least weighted held-out squared error wins. Few or
// noisy observations (sparse cities) then give a smoother field; many exact
// ones (a real warp) a sharper one.
double select_smoothness(const std::vector<FieldObservation>& obs, const Stencils& st,
                         const std::vector<double>& robust, const Eigen::SparseMatrix<double>& DtD,
                         const SeamFieldConfig& cfg, const SeamField& field, Factor& factor) {
  if (cfg.smoothness_select != "cv" || cfg.cv_steps <= 1) return cfg.smoothness;
  const int n = int(DtD.rows());
  const std::vector<int> fold = spatial_folds(obs, field, cfg.cv_folds);
  // The training normals of fold f: all observations' minus fold f's (one pass over the observations in all).
  Eigen::SparseMatrix<double> N_all;
  Eigen::VectorXd rhs_all;
  double w_all = 0;
  if (!data_normals(obs, st, robust, n, [](size_t) { return true; }, N_all, rhs_all, &w_all)) return cfg.smoothness;
  std::vector<double> err(size_t(cfg.cv_steps), 0.0);
  bool any = false;
  for (int f = 0; f < cfg.cv_folds; ++f) {
    Eigen::SparseMatrix<double> N_f;
    Eigen::VectorXd rhs_f;
    double w_f = 0;
    if (!data_normals(obs, st, robust, n, [&](size_t k) { return fold[k] == f; }, N_f, rhs_f, &w_f)) continue;
    if (w_all - w_f <= 1e-9 * w_all) continue;  // nothing left to train on
    const Eigen::SparseMatrix<double> N = (w_all * N_all - w_f * N_f) / (w_all - w_f);
    const Eigen::VectorXd rhs = (w_all * rhs_all - w_f * rhs_f) / (w_all - w_f);
    any = true;
    SeamField g = field;
    for (int s = 0; s < cfg.cv_steps; ++s) {
      const Eigen::VectorXd c =
          solve_normals(N, rhs, DtD, cfg.smoothness * std::pow(10.0, 0.5 * s), cfg.trend == "quadratic", factor);
      std::copy(c.data(), c.data() + n, g.coefficients().begin());
      for (size_t k = 0; k < obs.size(); ++k)
        if (fold[k] == f) {
          const double r = obs[k].value - g.eval(obs[k].x, obs[k].y);
          err[size_t(s)] += obs[k].weight * robust[k] * r * r;
        }
    }
  }
  if (!any) return cfg.smoothness;
  const int best = int(std::min_element(err.begin(), err.end()) - err.begin());
  return cfg.smoothness * std::pow(10.0, 0.5 * best);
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
                        const std::vector<double>& resid, double spacing, int grid_x, int grid_y, double smoothness) {
  FieldFitStats st{};
  st.observations = obs.size();
  st.spacing = spacing;
  st.smoothness = smoothness;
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

// The field's low-order trend: a0 + a1 u + a2 v + a3 u^2 + a4 uv + a5 v^2 with
// u = (x - cx) / L, v = (y - cy) / L (L: half the larger footprint side).
struct Trend {
  double cx = 0, cy = 0, L = 1;
  Eigen::Matrix<double, 6, 1> a = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> row(double x, double y) const {
    const double u = (x - cx) / L, v = (y - cy) / L;
    Eigen::Matrix<double, 6, 1> r;
    r << 1, u, v, u * u, u * v, v * v;
    return r;
  }
  double eval(double x, double y) const { return a.dot(row(x, y)); }
};

// Ridge on the quadratic coefficients (normalised coordinates, relative to the
// mean observation weight): a curvature the observations do not constrain
// (ground only along a road, say) stays 0 and the field extrapolates linearly,
// as the B-spline alone does; a corner patch of ground already constrains it.
constexpr double kTrendRidge = 1e-4;

// Robust (Tukey IRLS) least-squares quadratic trend of the observations.
Trend fit_trend(const std::vector<FieldObservation>& obs, const Eigen::Vector2d& min, const Eigen::Vector2d& max,
                const SeamFieldConfig& cfg) {
  Trend t;
  t.cx = 0.5 * (min.x() + max.x());
  t.cy = 0.5 * (min.y() + max.y());
  t.L = std::max(1.0, 0.5 * (max - min).maxCoeff());
  if (cfg.trend != "quadratic" || obs.size() < 6) return t;
  std::vector<double> robust(obs.size(), 1.0), resid(obs.size(), 0.0);
  for (int round = 0; round < cfg.robust_iterations; ++round) {
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    double wsum = 0;
    for (size_t k = 0; k < obs.size(); ++k) {
      const double w = obs[k].weight * robust[k];
      if (w <= 0) continue;
      const Eigen::Matrix<double, 6, 1> r = t.row(obs[k].x, obs[k].y);
      A += w * r * r.transpose();
      b += w * obs[k].value * r;
      wsum += w;
    }
    if (wsum <= 0) break;
    A /= wsum;
    b /= wsum;
    for (int i = 3; i < 6; ++i) A(i, i) += kTrendRidge;
    const Eigen::Matrix<double, 6, 1> a = A.ldlt().solve(b);
    if (!a.allFinite()) break;
    t.a = a;
    for (size_t k = 0; k < obs.size(); ++k) resid[k] = obs[k].value - t.eval(obs[k].x, obs[k].y);
    tukey_weights(resid, cfg.min_outlier_threshold, robust);
  }
  return t;
}

// Adds the trend to the field's control coefficients. A uniform cubic B-spline
// reproduces quadratics exactly: coefficient j sits at x_j = x0 + (j - 1) s and
// carries x_j for x, x_j y_k for xy and x_j^2 - s^2 / 3 for x^2.
void add_trend(const Trend& t, SeamField& f) {
  const int cols = f.nx_cells() + 3, rows = f.ny_cells() + 3;
  const double s = f.spacing(), q = s * s / (3.0 * t.L * t.L);
  for (int k = 0; k < rows; ++k)
    for (int j = 0; j < cols; ++j) {
      const double u = (f.x0() + (j - 1) * s - t.cx) / t.L, v = (f.y0() + (k - 1) * s - t.cy) / t.L;
      f.coefficients()[size_t(k) * size_t(cols) + size_t(j)] +=
          t.a[0] + t.a[1] * u + t.a[2] * v + t.a[3] * (u * u - q) + t.a[4] * u * v + t.a[5] * (v * v - q);
    }
}

}  // namespace

SeamField fit_seam_field(const std::vector<FieldObservation>& obs_in, const Eigen::Vector2d& min,
                         const Eigen::Vector2d& max, const SeamFieldConfig& cfg, FieldFitStats* stats) {
  if (obs_in.empty()) throw Error("seam field", "no ground differences to fit the non-rigid field to");
  Eigen::Vector2d ext = (max - min).cwiseMax(Eigen::Vector2d(1, 1));
  double s = cfg.spacing > 0 ? cfg.spacing : std::clamp(std::sqrt(ext.x() * ext.y()) / 10.0, 4.0, 50.0);
  int nx = std::max(1, int(std::ceil(ext.x() / s)) + 2);
  int ny = std::max(1, int(std::ceil(ext.y() / s)) + 2);
  SeamField field(min.x() - s, min.y() - s, s, nx, ny);
  // The trend first; the B-spline then carries what is left.
  const Trend trend = fit_trend(obs_in, min, max, cfg);
  std::vector<FieldObservation> obs = obs_in;
  for (auto& o : obs) o.value -= trend.eval(o.x, o.y);
  const Stencils st = observation_stencils(obs, field, nx, ny);
  const Eigen::SparseMatrix<double> DtD = bending_energy(nx + 3, ny + 3);
  // Iteratively reweighted least squares: solve, residuals, Tukey weights. The
  // bending weight is chosen (cross-validation) once the first robust weights
  // have set the outliers aside.
  std::vector<double> robust(obs.size(), 1.0), resid(obs.size(), 0.0);
  double smoothness = cfg.smoothness;
  Factor factor;
  for (int round = 0; round < cfg.robust_iterations; ++round) {
    if (round == std::min(1, cfg.robust_iterations - 1))
      smoothness = select_smoothness(obs, st, robust, DtD, cfg, field, factor);
    if (!solve_weighted(obs, st, robust, DtD, smoothness, cfg.trend == "quadratic", factor, field)) break;
    for (size_t k = 0; k < obs.size(); ++k) resid[k] = obs[k].value - field.eval(obs[k].x, obs[k].y);
    if (round + 1 == cfg.robust_iterations) break;
    tukey_weights(resid, cfg.min_outlier_threshold, robust);
  }
  add_trend(trend, field);
  if (stats) *stats = fit_stats(obs_in, robust, resid, s, nx + 3, ny + 3, smoothness);
  return field;
}

}  // namespace terraseg::fusion
