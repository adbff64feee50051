// Labels back to meshes: each face takes the majority label (ASPRS code in
// the points' classification) of the sampled points that lie on it.
//
// Points that carry the extra dim "face_index" (terraseg-mesh-sample output,
// kept through terraseg-infer) vote for their face directly. Points without it
// (or from another sampling) are transferred: the mesh is sampled again with
// the `sample` options and each sample takes the label of its nearest labelled
// point within max_transfer_distance. Faces that got no vote (smaller than the
// sampling spacing) take the label of the nearest voted face (centroids), when
// fill_unsampled. Ties go to the smaller code (deterministic).
//
// Outputs: per_class (one OBJ per class, <prefix>_<class>.obj), ply (one PLY
// with an int face property "label"), obj_groups (one OBJ, one "g <class>"
// group per class); always <prefix>_areas.json with per-class face areas.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/classes.hpp"
#include "data/core/config.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_sample.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

struct MeshLabelConfig {
  std::string output = "per_class";
  double max_transfer_distance = 1.0;
  bool fill_unsampled = true;
  MeshSampleConfig sample;
  ClassMap classes;

  template <class V>
  void visit(V& v) {
    v("output", output, "per_class (one OBJ per class), ply (face property 'label') or obj_groups (one OBJ, a group per class)",
      config::one_of({"per_class", "ply", "obj_groups"}));
    v("max_transfer_distance", max_transfer_distance,
      "points without face_index: a mesh sample takes the label of the nearest point within this distance (metres)",
      config::positive<double>());
    v("fill_unsampled", fill_unsampled, "faces with no sampled point take the label of the nearest labelled face");
    v.section("sample", sample, "mesh reading and sampling (used to read the mesh, and to resample it for label transfer)");
    v.section("classes", classes, "ASPRS codes of the three classes (for class names in outputs)");
  }
};

struct FaceLabelStats {
  size_t faces = 0, voted = 0, filled = 0, unlabelled = 0;
  size_t points = 0, points_used = 0;  // points_used: points voting (face_index) or mesh samples labelled (transfer)
  size_t samples = 0;                    // transfer: mesh samples drawn
  bool used_face_index = false;
};

// Per-face ASPRS code (-1 = no label).
std::vector<int32_t> face_majority_labels(const Mesh& mesh, const PointCloud& labelled, const MeshLabelConfig& cfg,
                                          FaceLabelStats* stats = nullptr, const std::string& name = "points");

struct ClassArea {
  int32_t code = -1;
  std::string name;
  size_t faces = 0;
  double area = 0;  // square metres (mesh units squared)
};
// Sorted by code; the unlabelled faces (code -1) come first when any.
std::vector<ClassArea> class_areas(const Mesh& mesh, const std::vector<int32_t>& labels, const ClassMap& cm);
// "ground", "building", "tree" for the class map's codes, else "asprs_<code>"; -1 -> "unlabelled".
std::string label_name(int32_t code, const ClassMap& cm);

// Face-area agreement of two labellings of the same mesh (e.g. predicted vs
// the labels transferred from ground-truth points). Faces whose truth is -1 are skipped.
struct LabelAgreement {
  double area = 0, area_agree = 0;  // m2 over faces with a truth label
  struct PerClass {
    int32_t code = -1;
    std::string name;
    double truth_area = 0, pred_area = 0, inter_area = 0;
    double iou() const {
      double u = truth_area + pred_area - inter_area;
      return u > 0 ? inter_area / u : 0.0;
    }
  };
  std::vector<PerClass> classes;  // by code
  double accuracy() const { return area > 0 ? area_agree / area : 0.0; }
};
LabelAgreement compare_face_labels(const Mesh& mesh, const std::vector<int32_t>& pred,
                                   const std::vector<int32_t>& truth, const ClassMap& cm);

// Scoring by face area (terraseg-eval --mesh): truth and predicted points
// that correspond by order and carry face_index (terraseg-mesh-sample output
// through terraseg-infer) vote per face; every face with a vote gets its
// majority truth code, majority predicted code and area (m2).
struct FaceVote {
  int32_t truth = -1, pred = -1;
  double area = 0;
};
std::vector<FaceVote> face_area_votes(const Mesh& mesh, const PointCloud& truth, const PointCloud& pred,
                                      const std::string& name);

// Writes the labelled mesh(es) per cfg.output and <prefix>_areas.json; returns the files written.
std::vector<std::string> write_labelled_mesh(const Mesh& mesh, const std::vector<int32_t>& labels,
                                             const std::string& prefix, const MeshLabelConfig& cfg,
                                             const FaceLabelStats& stats);

}  // namespace terraseg
