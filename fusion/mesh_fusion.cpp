#include "fusion/mesh_fusion.hpp"

#include <algorithm>
#include <array>
#include <memory>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "data/geom/neighbors.hpp"
#include "fusion/ground_border.hpp"
#include "fusion/report.hpp"

namespace terraseg::fusion {

Mesh corrected_uav_mesh(const Mesh& uav, const FusionResult& r) {
  Mesh m = uav;
  if (m.vertices.empty()) return m;
  std::vector<Eigen::Vector3d> w(m.vertices.size());
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < (long long)w.size(); ++i) w[i] = r.apply(uav.world(size_t(i)));
  Eigen::Vector3d lo = w[0], hi = w[0];
  for (const auto& p : w) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  m.origin = ((lo + hi) * 0.5).array().round().matrix();
  for (size_t i = 0; i < w.size(); ++i) m.vertices[i] = (w[i] - m.origin).cast<float>();
  m.crs = r.target_crs;
  return m;
}

namespace {

// A polygon vertex carried as barycentric coordinates of the source triangle.
struct PV {
  Eigen::Vector2d xy;
  Eigen::Vector3d bary;
};

// Keeps the part of `poly` where side(p) >= 0 (Sutherland-Hodgman, one half-plane).
template <class F>
std::vector<PV> clip(const std::vector<PV>& poly, F side) {
  std::vector<PV> out;
  const size_t n = poly.size();
  if (n == 0) return out;
  for (size_t i = 0; i < n; ++i) {
    const PV& a = poly[i];
    const PV& b = poly[(i + 1) % n];
    const double sa = side(a.xy), sb = side(b.xy);
    if (sa >= 0) out.push_back(a);
    if ((sa >= 0) != (sb >= 0)) {
      const double t = sa / (sa - sb);
      out.push_back({a.xy + t * (b.xy - a.xy), a.bary + t * (b.bary - a.bary)});
    }
  }
  return out;
}

double poly_area(const std::vector<PV>& p) {
  double s = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    const auto& a = p[i].xy;
    const auto& b = p[(i + 1) % p.size()].xy;
    s += a.x() * b.y() - a.y() * b.x();
  }
  return 0.5 * s;
}

// Cuts a city mesh along a UAV footprint (in the city's local frame): the
// faces outside are kept, those inside go, those across are clipped to their
// part outside the footprint's hull. One face at a time; the output mesh and
// the statistics grow as it goes.
class FootprintCut {
 public:
  FootprintCut(const Mesh& city, const Footprint& fp, double tol)
      : city_(city), fp_(fp), hull_(fp.hull()), hmin_(fp.min()), hmax_(fp.max()), tol_(tol),
        col_(!city.colors.empty()), uv_(!city.uvs.empty()), mat_(!city.face_material.empty()),
        remap_(city.vertices.size(), -1) {
    out_.origin = city.origin;
    out_.crs = city.crs;
    out_.materials = city.materials;
    out_.textures = city.textures;
    st_.city_faces = city.faces.size();
  }

  void face(size_t f) {
    const auto& t = city_.faces[f];
    const Eigen::Vector3f &A = city_.vertices[t[0]], &B = city_.vertices[t[1]], &C = city_.vertices[t[2]];
    const double a3 = city_.face_area(f);
    st_.city_area += a3;
    if (far_from_hull(A, B, C)) return keep_whole(f, a3);
    std::vector<PV> tri{{A.cast<double>().head<2>(), {1, 0, 0}},
                        {B.cast<double>().head<2>(), {0, 1, 0}},
                        {C.cast<double>().head<2>(), {0, 0, 1}}};
    const double axy = poly_area(tri);
    const double scale = std::max(1e-12, double((B - A).squaredNorm() + (C - A).squaredNorm()));
    if (std::abs(axy) < 1e-9 * scale) {  // vertical (or degenerate) face: all or nothing
      if (inside(A) || inside(B) || inside(C)) {
        st_.city_removed++;
        return;
      }
      return keep_whole(f, a3);
    }
    if (axy < 0) std::reverse(tri.begin(), tri.end());  // CCW in xy for clipping
    double kept_xy = 0;
    std::vector<std::vector<PV>> pieces = outside_pieces(tri, scale, kept_xy);
    if (pieces.empty()) {
      st_.city_removed++;
      return;
    }
    if (pieces.size() == 1 && kept_xy >= std::abs(axy) * (1 - 1e-9)) return keep_whole(f, a3);
    st_.city_clipped++;
    for (const auto& piece : pieces) add_piece(f, piece, axy < 0);
  }

  // The output mesh; the city_* fields of `stats` (when given) are set, the others left.
  Mesh finish(const Footprint& fp_world, MeshFuseStats* stats) {
    for (size_t v = 0; v < out_.vertices.size(); ++v)
      if (fp_.signed_distance(out_.vertices[v].x(), out_.vertices[v].y()) > 1e-3) st_.max_inside_vertices++;
    if (stats) {
      st_.footprint_area = fp_world.area();
      stats->city_faces = st_.city_faces;
      stats->city_kept = st_.city_kept;
      stats->city_removed = st_.city_removed;
      stats->city_clipped = st_.city_clipped;
      stats->city_pieces = st_.city_pieces;
      stats->city_area = st_.city_area;
      stats->city_kept_area = st_.city_kept_area;
      stats->footprint_area = st_.footprint_area;
      stats->max_inside_vertices = st_.max_inside_vertices;
    }
    return std::move(out_);
  }

 private:
  bool inside(const Eigen::Vector3f& p) const { return fp_.signed_distance(p.x(), p.y()) > tol_; }

  bool far_from_hull(const Eigen::Vector3f& A, const Eigen::Vector3f& B, const Eigen::Vector3f& C) const {
    const double fxmin = std::min({A.x(), B.x(), C.x()}), fxmax = std::max({A.x(), B.x(), C.x()});
    const double fymin = std::min({A.y(), B.y(), C.y()}), fymax = std::max({A.y(), B.y(), C.y()});
    return fxmax < hmin_.x() - tol_ || fxmin > hmax_.x() + tol_ || fymax < hmin_.y() - tol_ ||
           fymin > hmax_.y() + tol_;
  }

  // Half-plane of hull edge i: >= 0 on the inner (left) side of the CCW hull.
  double edge_side(size_t i, const Eigen::Vector2d& q) const {
    const Eigen::Vector2d& a = hull_[i];
    const Eigen::Vector2d& b = hull_[(i + 1) % hull_.size()];
    const Eigen::Vector2d e = b - a;
    const double len = e.norm();
    return (e.x() * (q.y() - a.y()) - e.y() * (q.x() - a.x())) / (len > 0 ? len : 1.0);
  }

  // T \ hull = union over i of T ∩ outside(e_i) ∩ inside(e_0..e_{i-1}): disjoint
  // pieces; `kept_xy` sums their xy areas.
  std::vector<std::vector<PV>> outside_pieces(const std::vector<PV>& tri, double scale, double& kept_xy) const {
    std::vector<std::vector<PV>> pieces;
    std::vector<PV> rest = tri;  // T ∩ inside(e_0..e_{i-1})
    for (size_t i = 0; i < hull_.size() && rest.size() >= 3; ++i) {
      auto outside_part = clip(rest, [&](const Eigen::Vector2d& q) { return -edge_side(i, q) - tol_; });
      if (outside_part.size() >= 3) {
        double ar = std::abs(poly_area(outside_part));
        if (ar > 1e-12 * scale) {
          kept_xy += ar;
          pieces.push_back(std::move(outside_part));
        }
      }
      rest = clip(rest, [&](const Eigen::Vector2d& q) { return edge_side(i, q) + tol_; });
    }
    return pieces;
  }

  uint32_t keep_vertex(uint32_t v) {
    if (remap_[v] < 0) {
      remap_[v] = int64_t(out_.vertices.size());
      out_.vertices.push_back(city_.vertices[v]);
      if (col_) out_.colors.push_back(city_.colors[v]);
      if (uv_) out_.uvs.push_back(city_.uvs[v]);
    }
    return uint32_t(remap_[v]);
  }

  void keep_whole(size_t f, double area) {
    const auto& t = city_.faces[f];
    out_.faces.push_back({keep_vertex(t[0]), keep_vertex(t[1]), keep_vertex(t[2])});
    if (mat_) out_.face_material.push_back(city_.face_material[f]);
    st_.city_kept++;
    st_.city_kept_area += area;
  }

  // A clipped piece of face f: new vertices by barycentric interpolation, fan
  // triangles. Pieces are CCW in xy; `flip` restores the source face's winding.
  void add_piece(size_t f, const std::vector<PV>& piece, bool flip) {
    const auto& t = city_.faces[f];
    const Eigen::Vector3f &A = city_.vertices[t[0]], &B = city_.vertices[t[1]], &C = city_.vertices[t[2]];
    std::vector<uint32_t> ids;
    for (const PV& q : piece) {
      const Eigen::Vector3d& b = q.bary;
      Eigen::Vector3f pos = (A.cast<double>() * b[0] + B.cast<double>() * b[1] + C.cast<double>() * b[2]).cast<float>();
      ids.push_back(uint32_t(out_.vertices.size()));
      out_.vertices.push_back(pos);
      if (col_)
        out_.colors.push_back(city_.colors[t[0]] * float(b[0]) + city_.colors[t[1]] * float(b[1]) +
                              city_.colors[t[2]] * float(b[2]));
      if (uv_)
        out_.uvs.push_back(city_.uvs[t[0]] * float(b[0]) + city_.uvs[t[1]] * float(b[1]) +
                           city_.uvs[t[2]] * float(b[2]));
    }
    for (size_t k = 1; k + 1 < ids.size(); ++k) {
      if (flip)
        out_.faces.push_back({ids[0], ids[k + 1], ids[k]});
      else
        out_.faces.push_back({ids[0], ids[k], ids[k + 1]});
      if (mat_) out_.face_material.push_back(city_.face_material[f]);
      st_.city_pieces++;
      st_.city_kept_area += out_.face_area(out_.faces.size() - 1);
    }
  }

  const Mesh& city_;
  const Footprint& fp_;
  const std::vector<Eigen::Vector2d>& hull_;
  const Eigen::Vector2d hmin_, hmax_;
  const double tol_;
  const bool col_, uv_, mat_;
  std::vector<int64_t> remap_;
  Mesh out_;
  MeshFuseStats st_;
};

}  // namespace

Mesh remove_inside_footprint(const Mesh& city, const Footprint& fp_world, MeshFuseStats* stats, double tol) {
  if (fp_world.empty()) throw Error("footprint", "the UAV footprint is empty (fewer than 3 distinct xy points)");
  // Work in the city's local frame (doubles).
  const Footprint fp = fp_world.translated(-city.origin.x(), -city.origin.y());
  FootprintCut cut(city, fp, tol);
  for (size_t f = 0; f < city.faces.size(); ++f) cut.face(f);
  return cut.finish(fp_world, stats);
}

namespace {

// Samples a mesh and classifies its ground (2) / other (1) with the CSF filter.
PointCloud ground_labelled_samples(const Mesh& m, const MeshSampleConfig& sc, const GroundFilterConfig& gf,
                                   const std::string& name) {
  PointCloud pc = sample_mesh(m, sc, name);
  std::vector<uint8_t> g = ground_filter(metric_points(pc), gf);
  pc.classification.resize(pc.size());
  for (size_t i = 0; i < pc.size(); ++i) pc.classification[i] = g[i] ? 2 : 1;
  return pc;
}

// Highest surface of a mesh above a world (x, y): triangles binned on an xy grid.
class HeightQuery {
 public:
  explicit HeightQuery(const Mesh& m) : m_(m) {
    if (m.faces.empty()) return;
    Eigen::Vector3d lo, hi;
    m.bounds(lo, hi);
    lo_ = lo.head<2>();
    double area = std::max(1.0, (hi.x() - lo.x()) * (hi.y() - lo.y()));
    cell_ = std::max(0.25, std::sqrt(area / double(m.faces.size())) * 2);
    nx_ = std::max(1, int((hi.x() - lo.x()) / cell_) + 1);
    ny_ = std::max(1, int((hi.y() - lo.y()) / cell_) + 1);
    bins_.resize(size_t(nx_) * ny_);
    for (size_t f = 0; f < m.faces.size(); ++f) {
      Eigen::Vector2d a = xy(m.faces[f][0]), b = xy(m.faces[f][1]), c = xy(m.faces[f][2]);
      Eigen::Vector2d mn = a.cwiseMin(b).cwiseMin(c), mx = a.cwiseMax(b).cwiseMax(c);
      for (int j = iy(mn.y()); j <= iy(mx.y()); ++j)
        for (int i = ix(mn.x()); i <= ix(mx.x()); ++i) bins_[size_t(j) * nx_ + i].push_back(uint32_t(f));
    }
  }
  bool height(const Eigen::Vector2d& p, double& z) const {
    if (bins_.empty()) return false;
    const double px = p.x(), py = p.y();
    if (px < lo_.x() || py < lo_.y()) return false;
    const int i = int((px - lo_.x()) / cell_), j = int((py - lo_.y()) / cell_);
    if (i >= nx_ || j >= ny_) return false;
    bool found = false;
    for (uint32_t f : bins_[size_t(j) * nx_ + i]) {
      const auto& t = m_.faces[f];
      Eigen::Vector2d a = xy(t[0]), b = xy(t[1]), c = xy(t[2]);
      const double d = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
      if (std::abs(d) < 1e-12) continue;
      const double l1 = ((p - a).x() * (c - a).y() - (p - a).y() * (c - a).x()) / d;
      const double l2 = ((b - a).x() * (p - a).y() - (b - a).y() * (p - a).x()) / d;
      const double l0 = 1 - l1 - l2;
      if (l0 < -1e-9 || l1 < -1e-9 || l2 < -1e-9) continue;
      const double zz = m_.origin.z() + l0 * m_.vertices[t[0]].z() + l1 * m_.vertices[t[1]].z() + l2 * m_.vertices[t[2]].z();
      if (!found || zz > z) z = zz;
      found = true;
    }
    return found;
  }

 private:
  Eigen::Vector2d xy(uint32_t v) const { return m_.origin.head<2>() + m_.vertices[v].head<2>().cast<double>(); }
  int ix(double x) const { return std::clamp(int((x - lo_.x()) / cell_), 0, nx_ - 1); }
  int iy(double y) const { return std::clamp(int((y - lo_.y()) / cell_), 0, ny_ - 1); }
  const Mesh& m_;
  Eigen::Vector2d lo_{0, 0};
  double cell_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<std::vector<uint32_t>> bins_;
};

// Per-face ASPRS class of `m`: the class of the registration point (world
// coordinates `pts`, classes `cls`) nearest to the face centroid; 1 when none.
std::vector<int32_t> face_classes(const Mesh& m, const std::vector<Eigen::Vector3d>& pts, const std::vector<uint8_t>& cls) {
  std::vector<int32_t> out(m.faces.size(), 1);
  if (pts.empty() || cls.size() != pts.size()) return out;
  std::vector<Eigen::Vector3f> local(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) local[i] = (pts[i] - m.origin).cast<float>();
  NeighborSearch ns(local, false, SearchBackend::kdtree);
  std::vector<uint32_t> nn;
  for (size_t f = 0; f < m.faces.size(); ++f) {
    ns.knn(m.face_centroid(f), 1, nn);
    if (!nn.empty()) out[f] = cls[nn[0]];
  }
  return out;
}

}  // namespace

MeshFusion fuse_meshes(const Mesh& uav, const Mesh& city, const MeshFuseConfig& cfg, const PointCloud* uav_points,
                       const PointCloud* city_points, const std::string& uav_name, const std::string& city_name) {
  uav.validate(uav_name);
  city.validate(city_name);
  if (uav.empty()) throw Error(uav_name, "mesh has no faces");
  if (city.empty()) throw Error(city_name, "mesh has no faces");
  if (cfg.ground_from == "points" && (!uav_points || !city_points))
    throw Error("mesh fusion", "ground_from: points needs labelled UAV and city point clouds (--uav-points, --city-points)");
  MeshFusion out;
  // 1. registration on points
  PointCloud up, cp;
  if (uav_points) {
    up = *uav_points;
  } else {
    up = ground_labelled_samples(uav, cfg.sample, cfg.ground_filter, uav_name);
    up.crs = uav.crs;
  }
  if (city_points) {
    cp = *city_points;
  } else {
    cp = ground_labelled_samples(city, cfg.sample, cfg.ground_filter, city_name);
    cp.crs = city.crs;
  }
  log::info("mesh fusion: registering " + std::to_string(up.size()) + " UAV points onto " + std::to_string(cp.size()) +
            " city points");
  out.result = fuse(up, cp, cfg.fuse, uav_name, city_name);
  // 2. UAV mesh moved
  out.uav_corrected = corrected_uav_mesh(uav, out.result);
  std::vector<Eigen::Vector3d> hull_pts(out.uav_corrected.vertices.size());
  for (size_t i = 0; i < hull_pts.size(); ++i) hull_pts[i] = out.uav_corrected.world(i);
  out.footprint = Footprint::from_points3(hull_pts);
  // 3. city faces inside removed / clipped
  Mesh kept = remove_inside_footprint(city, out.footprint, &out.stats);
  out.stats.uav_faces = uav.faces.size();
  out.stats.uav_area = out.uav_corrected.total_area();
  // 4. fused mesh
  out.fused = kept;
  out.face_source.assign(kept.faces.size(), 0);
  out.fused.append(out.uav_corrected);
  out.face_source.resize(out.fused.faces.size(), 1);
  {
    std::vector<Eigen::Vector3d> cw(cp.size()), uw(up.size());
    for (size_t i = 0; i < cp.size(); ++i) cw[i] = cp.world(i);
    for (size_t i = 0; i < up.size(); ++i) uw[i] = out.result.apply(up.world(i));
    out.face_class = face_classes(kept, cw, cp.classification);
    const std::vector<int32_t> uc = face_classes(out.uav_corrected, uw, up.classification);
    out.face_class.insert(out.face_class.end(), uc.begin(), uc.end());
  }
  out.stats.fused_faces = out.fused.faces.size();
  // seam gap on the meshes, as in the fusion report: the registration's UAV
  // ground moved vertex-wise by apply() (the transform the mesh got) against
  // the city ground surface, in the footprint's border band
  std::array<bool, 256> is_ground{};
  for (int k : cfg.fuse.ground.classes) is_ground[size_t(k)] = true;
  const Eigen::Vector3d o = out.fused.origin;
  std::vector<Eigen::Vector3d> ug, cg;
  for (size_t i = 0; i < up.size(); ++i)
    if (is_ground[up.classification[i]]) ug.push_back(out.result.apply(up.world(i)) - o);
  for (size_t i = 0; i < cp.size(); ++i)
    if (is_ground[cp.classification[i]]) cg.push_back(cp.world(i) - o);
  std::unique_ptr<GroundSurface> surface;
  if (ug.size() >= 3 && cg.size() >= 3) {
    surface = std::make_unique<GroundSurface>(cg, cfg.fuse.border.neighbours, 0.0);
    const double cell = resolve_cell(cfg.fuse.border, *surface);
    surface->set_max_radius(cfg.fuse.border.max_radius > 0 ? cfg.fuse.border.max_radius : 3.0 * cell);
    const Footprint fpl = out.footprint.translated(-o.x(), -o.y());
    auto diffs = ground_differences(ug, *surface, fpl, cell);
    out.stats.mesh_seam = seam_gap(diffs, cfg.fuse.border.band_width);
    std::vector<double> all;
    for (const auto& d : diffs) all.push_back(d.gap);
    out.stats.mesh_overlap = gap_stats(all);
  } else {
    log::warn("mesh fusion: too little ground to measure the seam gap");
  }
  // the fused mesh's step along the footprint edge
  if (!kept.faces.empty()) {
    HeightQuery hu(out.uav_corrected), hc(kept);
    std::vector<double> steps, ground_steps;
    const auto& H = out.footprint.hull();
    for (size_t i = 0; i < H.size(); ++i) {
      const Eigen::Vector2d a = H[i], b = H[(i + 1) % H.size()];
      const double len = (b - a).norm();
      if (len <= 0) continue;
      const Eigen::Vector2d dir = (b - a) / len, inward(-dir.y(), dir.x());
      for (double t = 0.25; t < len; t += 0.5) {
        const Eigen::Vector2d p = a + t * dir;
        double zu = 0, zc = 0;
        if (hu.height(p + 0.05 * inward, zu) && hc.height(p - 0.05 * inward, zc)) {
          steps.push_back(zu - zc);
          // on the ground: the city surface there is its ground surface
          double zg;
          if (surface && surface->height(p.x() - o.x(), p.y() - o.y(), zg) && std::abs(zc - o.z() - zg) < 0.5)
            ground_steps.push_back(zu - zc);
        }
      }
    }
    out.stats.seam_step = gap_stats(steps);
    out.stats.seam_step_ground = gap_stats(ground_steps);
  }
  return out;
}

std::string mesh_fusion_report_json(const MeshFusion& f, const std::string& uav_path, const std::string& city_path,
                                    const std::string& output_path) {
  const MeshFuseStats& s = f.stats;
  ReportExtras ex;
  ex.uav_path = uav_path;
  ex.city_path = city_path;
  ex.output_path = output_path;
  Json mesh{{"city_faces", s.city_faces},
            {"city_kept", s.city_kept},
            {"city_removed", s.city_removed},
            {"city_clipped", s.city_clipped},
            {"city_pieces", s.city_pieces},
            {"uav_faces", s.uav_faces},
            {"fused_faces", s.fused_faces},
            {"city_area_m2", s.city_area},
            {"city_kept_area_m2", s.city_kept_area},
            {"uav_area_m2", s.uav_area},
            {"footprint_area_m2", s.footprint_area},
            {"city_vertices_inside_footprint", s.max_inside_vertices},
            {"seam_gap", gap_json(s.mesh_seam)},
            {"overlap_gap", gap_json(s.mesh_overlap)},
            {"seam_step", gap_json(s.seam_step)},
            {"seam_step_ground", gap_json(s.seam_step_ground)}};
  Json doc{{"uav_mesh", uav_path}, {"city_mesh", city_path}, {"output", output_path}, {"mesh", mesh},
           {"registration", report_document(f.result, ex)}};
  return doc.dump(2) + "\n";
}

}  // namespace terraseg::fusion
