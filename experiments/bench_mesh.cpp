// terraseg-bench-mesh [--size-m 160] [--seed 3] [--reps 3]
// Meshes (issue 8), on a synthetic scene's top surface built here as a
// heightfield mesh with a known class per face:
//  A. sampling: achieved vs target density and time, uniform vs Poisson-disk
//     (medians of --reps runs); labels back: face_index votes vs the
//     nearest-point transfer baseline (time, face-area agreement with truth);
//  B. mesh fusion: a UAV mesh (0.5 m grid over the middle, shifted by a known
//     rigid offset plus a bowl-shaped vertical distortion) fused into the city
//     mesh (2 m grid): vertical error of the UAV vertices against the true
//     surface before / after, the seam gap at every registration stage, the
//     fused mesh's own seam gap, and city faces left inside the footprint.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "data/cli/cli_util.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_labels.hpp"
#include "data/mesh/mesh_sample.hpp"
#include "data/synth/synth.hpp"
#include "fusion/mesh_fusion.hpp"

using namespace terraseg;
using Clock = std::chrono::steady_clock;

namespace {
double secs(Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); }
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}
double pct(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[std::min(v.size() - 1, size_t(q * (v.size() - 1) + 0.5))];
}

// Heightfield mesh of the scene's top surface over [x0, x0+w]^2 (scene coords), cell c; face class from the
// surface at the face centre. `warp` adds the UAV distortion (dx, dy, dz(x, y)).
struct Warp {
  double dx = 0, dy = 0, dz = 0, bowl = 0, cx = 0, cy = 0, r = 1;
  double z(double x, double y) const {
    double q = ((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (r * r);
    return dz + bowl * q;
  }
};
Mesh heightfield(const SynthScene& s, double x0, double y0, double w, double c, const Warp& warp,
                 std::vector<int32_t>& face_class) {
  Mesh m;
  const PointCloud proto = s.prototype();
  m.origin = proto.origin;
  m.crs = proto.crs;
  const int n = int(std::round(w / c));
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double x = x0 + i * c, y = y0 + j * c;
      SynthSurface t = s.top(x, y);
      m.vertices.emplace_back(float(x + warp.dx), float(y + warp.dy), float(t.z + warp.z(x, y)));
      m.colors.emplace_back(t.rgb[0] / 255.f, t.rgb[1] / 255.f, t.rgb[2] / 255.f, 1.f);
    }
  face_class.clear();
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, cc = a + uint32_t(n + 1), d = cc + 1;
      m.faces.push_back({a, b, d});
      m.faces.push_back({a, d, cc});
      int32_t cls = s.top(x0 + (i + 0.5) * c, y0 + (j + 0.5) * c).asprs;
      face_class.push_back(cls);
      face_class.push_back(cls);
    }
  return m;
}
// Points of a sampling labelled with the class of their face (truth).
void label_from_faces(PointCloud& pc, const std::vector<int32_t>& face_class) {
  const ExtraDim* fi = pc.find_extra("face_index");
  pc.classification.resize(pc.size());
  for (size_t i = 0; i < pc.size(); ++i) pc.classification[i] = uint8_t(face_class[size_t(fi->values[i])]);
}
}  // namespace

int main(int argc, char** argv) {
  return cli::run("terraseg-bench-mesh", [&]() -> int {
    CLI::App app{"terraseg-bench-mesh: mesh sampling, labels back and mesh fusion on a synthetic scene"};
    double size_m = 160;
    int64_t seed = 3;
    int reps = 3;
    bool quiet = true;
    app.add_option("--size-m", size_m, "scene side in metres");
    app.add_option("--seed", seed, "scene seed");
    app.add_option("--reps", reps, "repetitions for the timing medians");
    int rc = cli::parse(app, argc, argv);
    if (rc >= 0) return rc;
    log::set_quiet(quiet);
    const auto t_all = Clock::now();
    SynthConfig sc;
    sc.style = "aircraft";
    sc.seed = seed;
    sc.size_m = size_m;
    SynthScene scene(sc);
    std::vector<int32_t> city_class, uav_class;
    Mesh city = heightfield(scene, 0, 0, size_m, 2.0, Warp(), city_class);
    std::printf("scene aircraft seed %lld, %.0f m; city mesh %zu faces (2 m grid), area %.1f m2\n", (long long)seed,
                size_m, city.face_count(), city.total_area());

    // ---------------- A. sampling and labels back
    std::printf("\n# A. sampling (uniform: median of %d runs; poisson: one run)\n", reps);
    std::printf("%-8s %8s %10s %10s %9s %10s\n", "method", "target", "points", "achieved", "error", "seconds");
    double t_uniform = 0, t_poisson = 0;
    for (const char* method : {"uniform", "poisson"}) {
      for (double density : {2.0, 10.0}) {
        MeshSampleConfig c;
        c.method = method;
        c.density = density;
        std::vector<double> ts;
        size_t n = 0;
        const int nrep = std::string(method) == "poisson" ? 1 : reps;  // poisson is slow: one run
        for (int r = 0; r < nrep; ++r) {
          auto t0 = Clock::now();
          n = sample_mesh(city, c).size();
          ts.push_back(secs(t0));
        }
        const double got = n / city.total_area();
        std::printf("%-8s %8.1f %10zu %10.4f %+8.3f%% %10.4f\n", method, density, n, got, 100 * (got / density - 1),
                    median(ts));
        if (density == 10.0) (std::string(method) == "uniform" ? t_uniform : t_poisson) = median(ts);
      }
    }
    std::printf("poisson / uniform time at 10 pts/m2: %.2fx\n", t_poisson / std::max(1e-9, t_uniform));

    std::printf("\n# A. labels back to faces (truth-labelled samples at 10 pts/m2, median of %d runs)\n", reps);
    MeshLabelConfig lc;
    lc.sample.density = 10;
    PointCloud pts = sample_mesh(city, lc.sample);
    label_from_faces(pts, city_class);
    std::vector<double> t_fi, t_tr;
    std::vector<int32_t> lab_fi, lab_tr;
    for (int r = 0; r < reps; ++r) {
      auto t0 = Clock::now();
      lab_fi = face_majority_labels(city, pts, lc);
      t_fi.push_back(secs(t0));
    }
    PointCloud nofi = pts;
    nofi.extra.clear();  // baseline: no face_index, labels transferred by nearest point
    for (int r = 0; r < reps; ++r) {
      auto t0 = Clock::now();
      lab_tr = face_majority_labels(city, nofi, lc);
      t_tr.push_back(secs(t0));
    }
    LabelAgreement a_fi = compare_face_labels(city, lab_fi, city_class, ClassMap());
    LabelAgreement a_tr = compare_face_labels(city, lab_tr, city_class, ClassMap());
    std::printf("face_index votes:        %.4f s, face-area agreement with truth %.3f%%\n", median(t_fi),
                100 * a_fi.accuracy());
    std::printf("nearest-point transfer:  %.4f s, face-area agreement with truth %.3f%%\n", median(t_tr),
                100 * a_tr.accuracy());
    std::printf("transfer / face_index time: %.2fx\n", median(t_tr) / std::max(1e-9, median(t_fi)));

    // ---------------- B. mesh fusion
    std::printf("\n# B. mesh fusion\n");
    Warp w;
    w.dx = 0.6;
    w.dy = -0.4;
    w.dz = 1.2;
    w.bowl = 0.35;
    w.cx = size_m / 2;
    w.cy = size_m / 2;
    w.r = 30;
    const double ux0 = size_m / 2 - 30, uw = 60;
    Mesh uav = heightfield(scene, ux0, ux0, uw, 0.5, w, uav_class);
    std::printf("UAV mesh %zu faces (0.5 m grid, %.0f x %.0f m), injected offset (%.2f, %.2f, %.2f) m + bowl %.2f m at r = %.0f m\n",
                uav.face_count(), uw, uw, w.dx, w.dy, w.dz, w.bowl, w.r);
    auto vertical_error = [&](const Mesh& m) {
      std::vector<double> e;
      for (size_t v = 0; v < m.vertex_count(); v += 3) {
        Eigen::Vector3d p = m.world(v) - m.origin + (m.origin - city.origin);
        double x = p.x(), y = p.y();
        if (x < 0 || y < 0 || x > size_m || y > size_m) continue;
        // only ground: building edges / trees make a vertical error ill-defined under an xy shift
        if (scene.top(x, y).asprs != 2) continue;
        e.push_back(std::abs(p.z() - scene.top(x, y).z));
      }
      return e;
    };
    auto e0 = vertical_error(uav);
    std::printf("UAV ground vertices |dz| to the true surface before: median %.3f p95 %.3f m\n", median(e0), pct(e0, 0.95));
    for (const char* ground_from : {"points", "csf"}) {
      fusion::MeshFuseConfig fc;
      fc.sample.density = 4;
      fc.fuse.border.band_width = 8;
      fc.ground_from = ground_from;
      PointCloud up, cp;
      MeshSampleConfig ps = fc.sample;
      ps.face_index = true;
      if (std::string(ground_from) == "points") {  // truth ground labels of the samples
        up = sample_mesh(uav, ps);
        label_from_faces(up, uav_class);
        cp = sample_mesh(city, ps);
        label_from_faces(cp, city_class);
      }
      auto t0 = Clock::now();
      fusion::MeshFusion f = fusion::fuse_meshes(uav, city, fc, up.empty() ? nullptr : &up, cp.empty() ? nullptr : &cp);
      const double ts = secs(t0);
      auto e1 = vertical_error(f.uav_corrected);
      std::printf("\n## ground from %s (%.1f s)\n", ground_from, ts);
      std::printf("%-16s %7s %8s %8s %8s %8s\n", "stage", "cells", "mean", "median", "p95", "max");
      for (const auto& s : f.result.stages)
        if (s.seam.valid())
          std::printf("%-16s %7zu %8.3f %8.3f %8.3f %8.3f\n", s.name.c_str(), s.seam.cells, s.seam.mean, s.seam.median,
                      s.seam.p95, s.seam.max);
      const fusion::SeamGapStats* rows[3] = {&f.stats.mesh_seam, &f.stats.seam_step, &f.stats.seam_step_ground};
      const char* labels[3] = {"mesh vertices", "edge step (all)", "edge step (gnd)"};
      for (int k = 0; k < 3; ++k) {
        const auto& m = *rows[k];
        if (m.valid())
          std::printf("%-16s %7zu %8.3f %8.3f %8.3f %8.3f\n", labels[k], m.cells, m.mean, m.median, m.p95, m.max);
        else
          std::printf("%-16s no cells\n", labels[k]);
      }
      std::printf("UAV ground vertices |dz| after: median %.3f p95 %.3f m (before %.3f / %.3f)\n", median(e1),
                  pct(e1, 0.95), median(e0), pct(e0, 0.95));
      std::printf("city faces %zu: kept %zu, clipped %zu -> %zu pieces, removed %zu; city vertices inside footprint %zu; "
                  "footprint %.1f m2\n",
                  f.stats.city_faces, f.stats.city_kept, f.stats.city_clipped, f.stats.city_pieces, f.stats.city_removed,
                  f.stats.max_inside_vertices, f.stats.footprint_area);
    }
    std::printf("\ntotal %.1f s\n", secs(t_all));
    return 0;
  });
}
