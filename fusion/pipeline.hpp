// terraseg-fuse: the UAV-into-city fusion pipeline.
//
//   georeference (PROJ) -> global search (surface-height grids over yaw and
//   x/y shift, fusion/global_search.hpp) -> ICP on the full downsampled clouds -> crop the city
//   to the UAV footprint + buffer, ICP again -> ground of both inputs -> ICP
//   of the UAV ground in the border band against the city ground, x/y
//   translation zeroed, composed -> non-rigid vertical seam field (fitted to
//   city ground points against the dense UAV ground surface, and bridge decks
//   class against class; a quadratic trend plus a B-spline; its planar tilt
//   moved into the rigid transform as roll/pitch; a refinement ICP of the city
//   onto the field-corrected UAV, field refitted) -> quality figures and
//   verdict (fusion/quality.hpp) -> merge.
//
// For the mesh engineer: fuse() returns a FusionResult; apply it to a vertex
// given in the UAV input's world coordinates (its own CRS) with
// result.apply(v), or to a vertex already in the target CRS with
// result.apply_aligned(v). City faces inside result.footprint (world x, y of
// the target CRS) are the ones to remove. A separate tool can rebuild the same
// FusionResult from terraseg-fuse's --report JSON with read_fusion_result()
// (fusion/report.hpp).
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "data/core/config.hpp"
#include "data/label/ground_filter.hpp"
#include "data/core/point_cloud.hpp"
#include "fusion/footprint.hpp"
#include "fusion/georef.hpp"
#include "fusion/global_search.hpp"
#include "fusion/ground_border.hpp"
#include "fusion/icp.hpp"
#include "fusion/merge.hpp"
#include "fusion/quality.hpp"
#include "fusion/seam_field.hpp"

namespace terraseg::fusion {

struct GroundConfig {
  std::string source = "auto";            // classification | filter | model | auto
  std::vector<int> classes{2};            // ASPRS codes that are ground (source classification)
  size_t min_points = 30;                 // fewer ground points than this in an input = "no ground found"
  GroundFilterConfig filter;              // the classical ground filter (source filter / auto)
  template <class V>
  void visit(V& v) {
    v("source", source,
      "ground source: classification (the inputs' ASPRS classes), filter (the classical ground filter, "
      "data/label/ground_filter.hpp), model (G of the segmentation checkpoint, terraseg-fuse --checkpoint) or auto "
      "(classification where an input has at least min_points ground points by class, else the model; the filter "
      "where no model is available)",
      config::one_of({"classification", "filter", "model", "auto"}));
    v.section("filter", filter, "classical ground filter (PMF or CSF) for source filter");
    v("classes", classes, "ASPRS codes taken as ground", config::each(config::in_range<int>(0, 255)));
    v("min_points", min_points, "an input with fewer ground points than this fails with 'no ground found'",
      config::positive<size_t>());
  }
};

struct FuseConfig {
  GeorefConfig georef;
  GlobalConfig global;         // global search before step 1
  double voxel_full = 1.0;     // metres: ICP downsampling of both clouds for step 1
  double voxel = 0.5;          // metres: ICP downsampling of both clouds for step 2
  double ground_voxel = 0.5;   // metres: downsampling of the UAV ground (steps 4, 5 and seam gap)
  double crop_buffer = 20.0;   // metres around the UAV footprint for the city crop (step 2)
  IcpConfig icp_full;          // step 1
  IcpConfig icp_crop;          // step 2
  IcpConfig icp_ground;        // step 4
  GroundConfig ground;         // step 3
  GroundBorderConfig border;   // step 4 band and the seam-gap measure
  SeamFieldConfig field;       // non-rigid step
  int refine_rounds = 1;       // non-rigid step: rigid re-registration of the field-corrected UAV, field refitted
  std::string refine_direction = "city_to_uav";  // city_to_uav (city points onto the dense UAV surface) | uav_to_city
  bool tilt_to_rigid = true;   // the field's best-fit plane over the footprint becomes roll/pitch of the rigid transform
  std::string field_observations = "city_points";  // city_points (city ground vs UAV ground surface) | uav_cells
  std::vector<int> field_stable_classes{17};  // city_points: these classes (bridge decks) also observed, class against class
  bool ambiguous_retry = true;  // global search ambiguous: the ICP stages also from the georeferenced pose, the better fit kept
  IcpConfig icp_refine;        // the refinement ICP
  MergeConfig merge;
  QualityConfig quality;       // quality figures and verdict
  FuseConfig() {
    icp_full.distances = {10.0, 5.0, 2.5, 1.0};
    icp_crop.distances = {3.0, 1.5, 0.75, 0.4};
    icp_ground.distances = {2.0, 1.0, 0.5};
    icp_ground.kernel = "tukey";
    icp_refine.distances = {1.0, 0.5, 0.3};
    icp_ground.dof = "z_tilt";  // ground cannot observe x, y or yaw (see docs in configs/fuse.yaml)
  }
  template <class V>
  void visit(V& v) {
    v.section("georef", georef, "coarse alignment by georeference (PROJ)");
    v.section("global", global, "global search before step 1 (surface-height grid correlation over yaw and x/y shift)");
    v("voxel_full", voxel_full, "voxel size in metres for downsampling both clouds before the first ICP (step 1)",
      config::positive<double>());
    v("voxel", voxel, "voxel size in metres for downsampling both clouds before the second ICP (step 2)",
      config::positive<double>());
    v("ground_voxel", ground_voxel, "voxel size in metres for the UAV ground used by the ground ICP, the seam field and the seam gap",
      config::positive<double>());
    v("crop_buffer", crop_buffer, "metres of city kept around the UAV footprint for the second ICP", config::non_negative<double>());
    v.section("icp_full", icp_full, "step 1: ICP on the full downsampled clouds");
    v.section("icp_crop", icp_crop, "step 2: ICP against the city cropped to the footprint + buffer");
    v.section("ground", ground, "step 3: ground of both inputs");
    v.section("border", border, "step 4 border band (UAV ground vs city ground) and the seam-gap measure");
    v.section("icp_ground", icp_ground, "step 4: ICP of UAV border-band ground against city ground (x/y translation then zeroed)");
    v.section("field", field, "beyond the paper: non-rigid vertical seam field");
    v("refine_rounds", refine_rounds, "non-rigid step: rounds of rigid re-registration of the field-corrected UAV against the city crop, each followed by a field refit (0 = none)",
      config::in_range<int>(0, 10));
    v("refine_direction", refine_direction,
      "direction of the refinement ICP: city_to_uav (the city crop's points registered onto the dense, field-corrected UAV "
      "surface, then inverted: the sparse city's coarse normals cannot bias x/y) or uav_to_city",
      config::one_of({"city_to_uav", "uav_to_city"}));
    v("tilt_to_rigid", tilt_to_rigid,
      "non-rigid step: the tilt of the field's best-fit plane over the footprint is moved into the rigid transform "
      "(roll/pitch about the footprint centre) and the field refitted: a tilt is rigid (it also moves raised points "
      "sideways), so the field keeps only what no rigid motion explains");
    v("field_observations", field_observations,
      "what the non-rigid field is fitted to: city_points (per cell, the median of city ground point z minus the UAV "
      "ground surface under it: unbiased where the city is sparse) or uav_cells (per cell, the median of UAV ground z "
      "minus a plane through the nearest city ground points, the seam-gap measure)",
      config::one_of({"city_points", "uav_cells"}));
    v("ambiguous_retry", ambiguous_retry,
      "when the global search is ambiguous (global_ambiguity above quality.ambiguity_ok), the ICP stages are also run "
      "from the georeferenced pose and that result is kept if it fits the city better (overlap ratio and median "
      "residual); the verdict keeps the ambiguity either way (never ok)");
    v("field_stable_classes", field_stable_classes,
      "field_observations city_points: ASPRS codes of surfaces as stable as the ground (17 bridge deck) that also give "
      "field observations, city points of these classes against the UAV surface of the same classes (where both inputs "
      "are classified): the field is then measured over water under a bridge instead of extrapolated; [] = ground only",
      config::each(config::in_range<int>(0, 255)));
    v.section("icp_refine", icp_refine, "the refinement ICP of the non-rigid step");
    v.section("merge", merge, "merge: city points inside the UAV footprint removed");
    v.section("quality", quality, "quality figures and the verdict ok / suspect / failed (--strict fails on anything but ok)");
  }
};

// One stage of the pipeline as reported.
struct StageRecord {
  std::string name;                  // before_coarse, after_coarse, after_global, after_icp_full, after_icp_crop, after_ground, after_nonrigid
  bool has_icp = false;
  IcpResult icp;                     // the step's ICP (transform in the local frame, incremental)
  Eigen::Matrix4d step_world = Eigen::Matrix4d::Identity();   // this step's transform, world coords of the target CRS
  Eigen::Matrix4d total_world = Eigen::Matrix4d::Identity();  // composed rigid transform so far, world coords
  SeamGapStats seam;                 // border band
  SeamGapStats overlap;              // every ground cell with city ground under it
  double seconds = 0;
  std::string note;
  std::vector<GroundDiff> cells;     // the per-cell ground differences behind `seam` (local frame)
};

// The heights of the UAV brought into the target's vertical datum (georef.hpp plan_georef).
struct VerticalShift {
  bool applied = false;        // the georeference transformed heights (3D)
  std::string note;            // what was done, or why heights were left unchanged
  double min = 0, mean = 0, max = 0;  // z after - z before over the UAV points (metres; 0 when not applied)
};

struct FusionResult {
  Crs target_crs;
  Crs uav_crs, city_crs;                     // as read (reports print both parts)
  VerticalShift vertical;                    // UAV heights into the target's vertical datum
  std::string georef_description;
  std::string uav_crs_def, target_crs_def;   // PROJ definitions the georef was built from ("" = none)
  std::shared_ptr<Georef> georef;            // UAV CRS -> target CRS (identity when none/same)
  Eigen::Vector3d uav_offset{0, 0, 0};       // added after georef
  Eigen::Vector3d origin{0, 0, 0};           // local frame used inside (world = origin + local)
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // final rigid, world coords of the target CRS
  SeamField field;                           // dz(x, y), world x, y of the target CRS, after `transform`
  Footprint footprint;                       // xy hull of the corrected UAV, world coords of the target CRS
  std::vector<StageRecord> stages;
  FieldFitStats field_stats;
  double cell = 0;                           // ground-difference cell used (metres)
  size_t uav_ground_points = 0, city_ground_points = 0;
  std::string uav_ground_source, city_ground_source;  // classification | filter | model (as used)
  bool has_global = false;
  GlobalResult global;                       // the global search (local frame)
  std::string start = "global search";       // where the ICP stages started: global search | georeference (...)
  Quality quality;                           // figures and verdict of the final result

  // A point already in the target CRS (world): rigid transform, then the vertical field.
  Eigen::Vector3d apply_aligned(const Eigen::Vector3d& target_world) const {
    Eigen::Vector3d p = transform.block<3, 3>(0, 0) * target_world + transform.block<3, 1>(0, 3);
    p.z() += field.eval(p.x(), p.y());
    return p;
  }
  // A point in the UAV input's world coordinates: georeference + offset, then apply_aligned.
  Eigen::Vector3d apply(const Eigen::Vector3d& uav_world) const {
    Eigen::Vector3d p = georef ? georef->transform(uav_world) : uav_world;
    return apply_aligned(p + uav_offset);
  }
};

// The ground of a cloud by the segmentation model: 1 = ground, one value per
// point, in the cloud's order. The fusion library runs no model: the caller
// computes it (terraseg-fuse asks terraseg-infer, fusion/ground_model.hpp).
using GroundMask = std::vector<uint8_t>;
using GroundModel = std::function<GroundMask(const PointCloud& cloud, const std::string& name)>;

// Model ground of the two inputs for ground.source model / auto; an empty
// mask = not computed (auto then falls back on the classical filter).
struct ModelGround {
  GroundMask uav, city;
};

// Whether `cloud` takes its ground from the model under `g`: source model, or
// auto and fewer than g.min_points ground points by class.
bool needs_model_ground(const PointCloud& cloud, const GroundConfig& g);

// Runs the registration on two clouds (names are used in error messages).
FusionResult fuse(const PointCloud& uav, const PointCloud& city, const FuseConfig& cfg,
                  const std::string& uav_name = "uav", const std::string& city_name = "city",
                  const ModelGround& model_ground = {});

// The UAV cloud corrected by `r`, input order and columns kept, in the target CRS.
PointCloud corrected_uav(const PointCloud& uav, const FusionResult& r);

// The fused cloud: city points outside the footprint (+ blend band) and the
// corrected UAV, with an extra-bytes field "source_id" (0 city, 1 UAV).
PointCloud merged_cloud(const PointCloud& city, const PointCloud& uav_corrected, const FusionResult& r,
                        const FuseConfig& cfg, MergeStats* stats = nullptr);

// Whole-file run used by terraseg-fuse: read, fuse, write outputs (atomically) and the JSON report.
struct FuseFiles {
  std::string uav, city, output, uav_out, report;
  bool strict = false;  // a verdict other than ok is an error: report written, no cloud output
  std::string heatmap;  // PNG: seam-gap heat map, rigid pipeline | after the non-rigid step
  GroundModel ground_model;  // runs G on an input as read, when needs_model_ground(); none = no model
};
FusionResult fuse_files(const FuseFiles& files, const FuseConfig& cfg);

}  // namespace terraseg::fusion
