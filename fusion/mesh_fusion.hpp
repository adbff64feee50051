// Fusion with meshes: a UAV mesh into a city mesh.
//
//   1. Registration runs on points: each mesh is sampled (sample section), and
//      its ground is taken from labelled clouds given by the caller (e.g. the
//      terraseg-infer output of those samples) or, by default, from the
//      cloth-simulation ground filter on the samples (ground_from: csf).
//      fusion::fuse() then gives the final rigid transform and the non-rigid
//      vertical seam field.
//   2. Every UAV vertex is moved by FusionResult::apply() (georeference +
//      offset, rigid transform, seam field), in double precision.
//   3. City faces inside the footprint (xy convex hull of the corrected UAV
//      mesh) are removed; faces crossing its edge are clipped exactly to the
//      outside (pieces fan-triangulated, UV / colour interpolated), so no city
//      surface is left inside. Faces whose xy projection is degenerate
//      (vertical walls) are removed when any vertex lies inside.
//   4. The fused mesh = kept city faces + corrected UAV mesh, with a face
//      source (0 city, 1 UAV). Seam statistics: like the fusion report's (the
//      registration's UAV ground moved by apply() against the city ground
//      surface, border band), and the fused mesh's own vertical step along
//      the footprint edge (all surfaces, and where the city surface is ground).
#pragma once
#include <string>
#include <vector>

#include "data/core/config.hpp"
#include "data/label/ground_filter.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_sample.hpp"
#include "fusion/pipeline.hpp"

namespace terraseg::fusion {

struct MeshFuseConfig {
  FuseConfig fuse;
  MeshSampleConfig sample;
  std::string ground_from = "csf";
  GroundFilterConfig ground_filter;

  MeshFuseConfig() {
    sample.density = 4.0;
    sample.color = "none";
    sample.normals = false;
  }
  template <class V>
  void visit(V& v) {
    v.section("fuse", fuse, "registration (the terraseg-fuse pipeline, run on points sampled from the meshes)");
    v.section("sample", sample, "sampling of both meshes for the registration");
    v("ground_from", ground_from,
      "ground of the sampled meshes: csf (cloth-simulation filter on the samples) or points (--uav-points/--city-points "
      "labelled clouds)",
      config::one_of({"csf", "points"}));
    v.section("ground_filter", ground_filter, "ground filter used when ground_from is csf");
  }
};

struct MeshFuseStats {
  size_t city_faces = 0, city_kept = 0, city_removed = 0, city_clipped = 0, city_pieces = 0;
  size_t uav_faces = 0, fused_faces = 0;
  double city_area = 0, city_kept_area = 0, uav_area = 0, footprint_area = 0;
  // As in the fusion report: the registration's UAV ground moved by apply()
  // (as the mesh vertices are) vs the city ground surface; border band / whole overlap.
  SeamGapStats mesh_seam;
  SeamGapStats mesh_overlap;
  // The fused mesh's step at the seam: UAV surface just inside minus kept city
  // surface just outside, at samples every 0.5 m along the footprint edge.
  SeamGapStats seam_step;
  SeamGapStats seam_step_ground;  // the step samples where the city surface is its ground
  size_t max_inside_vertices = 0;  // kept city vertices strictly inside the footprint (should be 0)
};

// UAV mesh moved by the fusion result (apply() on every vertex); output in
// the target CRS.
Mesh corrected_uav_mesh(const Mesh& uav, const FusionResult& r);

// City faces clipped to the outside of `fp` (world xy). `tolerance` (metres)
// treats points this close to the boundary as on it.
Mesh remove_inside_footprint(const Mesh& city, const Footprint& fp, MeshFuseStats* stats = nullptr,
                             double tolerance = 1e-6);

struct MeshFusion {
  FusionResult result;
  Mesh fused;
  std::vector<int32_t> face_source;  // 0 city, 1 UAV
  std::vector<int32_t> face_class;   // ASPRS code: the class of the nearest registration point (ground from the labelled
                                     // clouds or the ground filter: 2 ground, else that cloud's class / 1 unclassified)
  Mesh uav_corrected;
  Footprint footprint;
  MeshFuseStats stats;
};

// uav_points / city_points: labelled clouds (ASPRS ground class) for the
// registration, or nullptr to sample the meshes (required when ground_from == points).
MeshFusion fuse_meshes(const Mesh& uav, const Mesh& city, const MeshFuseConfig& cfg,
                       const PointCloud* uav_points = nullptr, const PointCloud* city_points = nullptr,
                       const std::string& uav_name = "uav mesh", const std::string& city_name = "city mesh");

// JSON of the mesh part (+ the registration report_json()).
std::string mesh_fusion_report_json(const MeshFusion& f, const std::string& uav_path, const std::string& city_path,
                                    const std::string& output_path);

}  // namespace terraseg::fusion
