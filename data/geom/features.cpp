#include "data/geom/features.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "data/geom/covariance.hpp"

namespace terraseg {

namespace {

void finish(const CovarianceSums& m, double R, int min_n, Features& f, size_t i) {
  f.neighbors[i] = static_cast<uint32_t>(m.n);
  if (m.n < min_n) {
    f.valid[i] = 0;
    f.eigenvalues[i].setZero();
    f.normal[i] = Eigen::Vector3f(0, 0, 1);
    f.verticality[i] = 0.f;
    f.roughness[i] = 0.f;
    return;
  }
  const LocalShape sh = local_shape(m);
  const Eigen::Vector3d& ev = sh.eigenvalues;
  Eigen::Vector3d e3 = sh.normal;
  if (e3.z() < 0) e3 = -e3;
  double l1 = std::max(ev[2], 0.0), l2 = std::max(ev[1], 0.0), l3 = std::max(ev[0], 0.0);
  f.valid[i] = 1;
  if (l1 > 0)
    f.eigenvalues[i] = Eigen::Vector3f(1.f, float(l2 / l1), float(l3 / l1));
  else
    f.eigenvalues[i].setZero();
  f.normal[i] = e3.cast<float>();
  f.verticality[i] = float(std::clamp(1.0 - std::abs(e3.z()), 0.0, 1.0));
  double d = std::abs(sh.mean.dot(e3));
  f.roughness[i] = R > 0 ? float(std::clamp(d / R, 0.0, 1.0)) : 0.f;
}

void alloc(Features& f, size_t n) {
  f.eigenvalues.assign(n, Eigen::Vector3f::Zero());
  f.normal.assign(n, Eigen::Vector3f(0, 0, 1));
  f.verticality.assign(n, 0.f);
  f.roughness.assign(n, 0.f);
  f.neighbors.assign(n, 0);
  f.valid.assign(n, 0);
}

int nthreads(int t) { return t > 0 ? t : omp_get_max_threads(); }

}  // namespace

Features compute_features(const NeighborSearch& search, const std::vector<Eigen::Vector3f>& queries,
                          const FeatureConfig& cfg) {
  Features f;
  const size_t n = queries.size();
  alloc(f, n);
  const float r = static_cast<float>(cfg.radius);
  const bool xy = search.xy_only();
  if (cfg.knn > 0) {
#pragma omp parallel num_threads(nthreads(cfg.threads))
    {
      std::vector<uint32_t> idx;
      std::vector<float> d2;
#pragma omp for schedule(dynamic, 256)
      for (long long i = 0; i < (long long)n; ++i) {
        const auto& q = queries[i];
        search.knn(q, static_cast<size_t>(cfg.knn), idx, &d2);
        CovarianceSums m;
        for (uint32_t j : idx) m.add(search.points()[j], q);
        double R = d2.empty() ? 0.0 : std::sqrt(double(d2.back()));
        if (xy) {
          // Cylinder: the radius bounds the xy offset only; use the 3D
          // distance to the farthest neighbour so roughness stays in [0, 1].
          R = 0;
          for (uint32_t j : idx) R = std::max(R, double((search.points()[j] - q).norm()));
        }
        finish(m, R, cfg.min_neighbors, f, i);
      }
    }
    return f;
  }
#pragma omp parallel for schedule(dynamic, 256) num_threads(nthreads(cfg.threads))
  for (long long i = 0; i < (long long)n; ++i) {
    const auto& q = queries[i];
    CovarianceSums m;
    double maxd2 = 0;
    search.for_each_in_radius(q, r, [&](uint32_t, float, const Eigen::Vector3f& p) {
      m.add(p, q);
      if (xy) maxd2 = std::max(maxd2, double((p - q).squaredNorm()));
    });
    finish(m, xy ? std::sqrt(maxd2) : double(r), cfg.min_neighbors, f, i);
  }
  return f;
}

Features compute_features(const std::vector<Eigen::Vector3f>& pts, const FeatureConfig& cfg) {
  NeighborSearch s(pts, cfg.xy_neighbourhood, cfg.knn > 0 && cfg.search == "auto" ? SearchBackend::kdtree
                                                                                    : parse_backend(cfg.search),
                   static_cast<float>(cfg.radius));
  return compute_features(s, pts, cfg);
}

Features compute_features(const PointCloud& cloud, const FeatureConfig& cfg) {
  return compute_features(metric_points(cloud), cfg);
}

std::vector<uint32_t> neighbor_counts(const NeighborSearch& search, const std::vector<Eigen::Vector3f>& queries,
                                      float r, int threads) {
  std::vector<uint32_t> out(queries.size());
#pragma omp parallel for schedule(dynamic, 256) num_threads(nthreads(threads))
  for (long long i = 0; i < (long long)queries.size(); ++i)
    out[i] = static_cast<uint32_t>(search.count(queries[i], r));
  return out;
}

bool rgb_is_16bit(const PointCloud& c) {
  for (const auto& v : c.rgb)
    if (v[0] > 255 || v[1] > 255 || v[2] > 255) return true;
  return false;
}

std::vector<std::array<uint8_t, 3>> rgb8(const PointCloud& c) {
  std::vector<std::array<uint8_t, 3>> out(c.rgb.size());
  const bool wide = rgb_is_16bit(c);
  for (size_t i = 0; i < c.rgb.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      unsigned v = c.rgb[i][k];
      out[i][k] = static_cast<uint8_t>(wide ? (v * 255u + 32767u) / 65535u : v);
    }
  return out;
}

}  // namespace terraseg
