#include "data/mesh/mesh_labels.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "data/geom/neighbors.hpp"

namespace fs = std::filesystem;

namespace terraseg {

namespace {
// Majority of a small code histogram; ties -> smaller code.
int32_t majority(const std::map<int32_t, uint32_t>& h) {
  int32_t best = -1;
  uint32_t bc = 0;
  for (const auto& [code, n] : h)
    if (n > bc) {
      best = code;
      bc = n;
    }
  return best;
}
}  // namespace

std::vector<int32_t> face_majority_labels(const Mesh& mesh, const PointCloud& pts, const MeshLabelConfig& cfg,
                                          FaceLabelStats* stats_out, const std::string& name) {
  if (!pts.has_classification()) throw Error(name, "labelled points have no classification");
  const size_t nf = mesh.faces.size();
  FaceLabelStats st;
  st.faces = nf;
  st.points = pts.size();
  std::vector<std::map<int32_t, uint32_t>> votes(nf);
  const ExtraDim* fi = pts.find_extra("face_index");
  bool direct = fi != nullptr;
  if (direct)
    for (double v : fi->values)
      if (!(v >= 0) || v >= double(nf) || v != std::floor(v)) {
        direct = false;
        log::warn(name + ": face_index does not match this mesh; transferring labels by nearest point");
        break;
      }
  if (direct) {
    st.used_face_index = true;
    for (size_t i = 0; i < pts.size(); ++i) votes[size_t(fi->values[i])][pts.classification[i]]++;
    st.points_used = pts.size();
  } else {
    // Transfer: resample the mesh, each sample takes the nearest labelled point's code.
    MeshSampleConfig sc = cfg.sample;
    sc.face_index = true;
    sc.normals = false;
    sc.color = "none";
    PointCloud s = sample_mesh(mesh, sc, name);
    PointCloud local = pts;
    local.set_origin(mesh.origin);
    NeighborSearch ns(local.xyz, false, SearchBackend::kdtree);
    const ExtraDim* sfi = s.find_extra("face_index");
    const float maxd2 = float(cfg.max_transfer_distance * cfg.max_transfer_distance);
    std::vector<int32_t> code(s.size(), -1);
#pragma omp parallel for schedule(dynamic, 4096)
    for (long long i = 0; i < (long long)s.size(); ++i) {
      std::vector<uint32_t> nn;
      std::vector<float> d2;
      ns.knn(s.xyz[i], 1, nn, &d2);
      if (!nn.empty() && d2[0] <= maxd2) code[i] = local.classification[nn[0]];
    }
    st.samples = s.size();
    for (size_t i = 0; i < s.size(); ++i)
      if (code[i] >= 0) {
        votes[size_t(sfi->values[i])][code[i]]++;
        st.points_used++;
      }
  }
  std::vector<int32_t> label(nf, -1);
  for (size_t f = 0; f < nf; ++f)
    if (!votes[f].empty()) {
      label[f] = majority(votes[f]);
      st.voted++;
    }
  if (st.voted == 0) throw Error(name, "no labelled point lies on the mesh (wrong mesh or transfer distance?)");
  if (cfg.fill_unsampled && st.voted < nf) {
    std::vector<Eigen::Vector3f> cent;
    std::vector<uint32_t> which;
    cent.reserve(st.voted);
    for (size_t f = 0; f < nf; ++f)
      if (label[f] >= 0) {
        cent.push_back(mesh.face_centroid(f));
        which.push_back(uint32_t(f));
      }
    NeighborSearch ns(cent, false, SearchBackend::kdtree);
    std::vector<int32_t> filled = label;
#pragma omp parallel for schedule(dynamic, 4096)
    for (long long f = 0; f < (long long)nf; ++f) {
      if (label[f] >= 0) continue;
      std::vector<uint32_t> nn;
      ns.knn(mesh.face_centroid(size_t(f)), 1, nn);
      if (!nn.empty()) filled[f] = label[which[nn[0]]];
    }
    for (size_t f = 0; f < nf; ++f)
      if (label[f] < 0 && filled[f] >= 0) st.filled++;
    label.swap(filled);
  }
  for (int32_t l : label)
    if (l < 0) st.unlabelled++;
  if (stats_out) *stats_out = st;
  return label;
}

std::vector<FaceVote> face_area_votes(const Mesh& mesh, const PointCloud& truth, const PointCloud& pred,
                                      const std::string& name) {
  if (truth.size() != pred.size()) throw Error(name, "truth and prediction differ in point count");
  const ExtraDim* fi = pred.find_extra("face_index");
  if (!fi) fi = truth.find_extra("face_index");
  if (!fi) throw Error(name, "scoring by face area needs the extra dim face_index (terraseg-mesh-sample output)");
  MeshLabelConfig cfg;
  cfg.fill_unsampled = false;
  PointCloud t = truth, p = pred;  // both vote through the same face_index
  for (PointCloud* c : {&t, &p})
    if (!c->find_extra("face_index")) c->add_extra("face_index", 5, "face of the point").values = fi->values;
  for (const PointCloud* c : {&t, &p})
    for (double v : c->find_extra("face_index")->values)
      if (!(v >= 0) || v >= double(mesh.faces.size()))
        throw Error(name, "face_index " + std::to_string(v) + " is not a face of the mesh (" +
                              std::to_string(mesh.faces.size()) + " faces)");
  const auto tl = face_majority_labels(mesh, t, cfg, nullptr, name);
  const auto pl = face_majority_labels(mesh, p, cfg, nullptr, name);
  std::vector<FaceVote> out;
  for (size_t f = 0; f < mesh.faces.size(); ++f)
    if (tl[f] >= 0) out.push_back({tl[f], pl[f], mesh.face_area(f)});
  return out;
}

std::string label_name(int32_t code, const ClassMap& cm) {
  if (code < 0) return "unlabelled";
  if (code == cm.out_ground) return "ground";
  if (code == cm.out_building) return "building";
  if (code == cm.out_tree) return "tree";
  uint8_t c = cm.to_class(code);
  if (c != kIgnore) return class_name(c);
  return "asprs_" + std::to_string(code);
}

std::vector<ClassArea> class_areas(const Mesh& mesh, const std::vector<int32_t>& labels, const ClassMap& cm) {
  if (labels.size() != mesh.faces.size()) throw Error("mesh labels", "label count does not match the face count");
  std::map<int32_t, ClassArea> by;
  for (size_t f = 0; f < labels.size(); ++f) {
    ClassArea& a = by[labels[f]];
    a.code = labels[f];
    a.faces++;
    a.area += mesh.face_area(f);
  }
  std::vector<ClassArea> out;
  for (auto& [code, a] : by) {
    a.name = label_name(code, cm);
    out.push_back(a);
  }
  return out;
}

LabelAgreement compare_face_labels(const Mesh& mesh, const std::vector<int32_t>& pred,
                                   const std::vector<int32_t>& truth, const ClassMap& cm) {
  if (pred.size() != mesh.faces.size() || truth.size() != mesh.faces.size())
    throw Error("mesh labels", "label count does not match the face count");
  LabelAgreement out;
  std::map<int32_t, LabelAgreement::PerClass> by;
  for (size_t f = 0; f < truth.size(); ++f) {
    if (truth[f] < 0) continue;
    const double a = mesh.face_area(f);
    out.area += a;
    auto& t = by[truth[f]];
    t.truth_area += a;
    auto& p = by[pred[f]];
    p.pred_area += a;
    if (pred[f] == truth[f]) {
      out.area_agree += a;
      t.inter_area += a;
    }
  }
  for (auto& [code, c] : by) {
    c.code = code;
    c.name = label_name(code, cm);
    out.classes.push_back(c);
  }
  return out;
}

std::vector<std::string> write_labelled_mesh(const Mesh& mesh, const std::vector<int32_t>& labels,
                                             const std::string& prefix, const MeshLabelConfig& cfg,
                                             const FaceLabelStats& st) {
  if (labels.size() != mesh.faces.size()) throw Error(prefix, "label count does not match the face count");
  const auto areas = class_areas(mesh, labels, cfg.classes);
  std::vector<std::string> written;
  const fs::path pp(prefix);
  if (!pp.parent_path().empty()) fs::create_directories(pp.parent_path());
  if (cfg.output == "per_class") {
    for (const auto& a : areas) {
      std::vector<size_t> idx;
      for (size_t f = 0; f < labels.size(); ++f)
        if (labels[f] == a.code) idx.push_back(f);
      Mesh sub = mesh.subset_faces(idx);
      std::string path = prefix + "_" + a.name + ".obj";
      write_mesh_obj(sub, path);
      written.push_back(path);
    }
  } else if (cfg.output == "ply") {
    std::string path = prefix + ".ply";
    write_mesh_ply(mesh, path, {FaceProperty{"label", labels}});
    written.push_back(path);
  } else {
    std::vector<int32_t> group(labels.size());
    ObjWriteOptions o;
    for (size_t i = 0; i < areas.size(); ++i) o.group_names.push_back(areas[i].name);
    for (size_t f = 0; f < labels.size(); ++f)
      for (size_t i = 0; i < areas.size(); ++i)
        if (areas[i].code == labels[f]) group[f] = int32_t(i);
    o.face_group = &group;
    std::string path = prefix + ".obj";
    write_mesh_obj(mesh, path, o);
    written.push_back(path);
  }
  // per-class face areas
  const std::string jpath = prefix + "_areas.json";
  AtomicFile out(jpath);
  {
    std::ofstream o(out.temp_path());
    if (!o) throw Error(jpath, "cannot write");
    double total = 0;
    for (const auto& a : areas) total += a.area;
    char buf[256];
    o << "{\n  \"faces\": " << st.faces << ",\n  \"voted_faces\": " << st.voted << ",\n  \"filled_faces\": " << st.filled
      << ",\n  \"unlabelled_faces\": " << st.unlabelled << ",\n  \"points\": " << st.points
      << ",\n  \"points_used\": " << st.points_used << ",\n  \"transfer_samples\": " << st.samples << ",\n  \"used_face_index\": " << (st.used_face_index ? "true" : "false");
    std::snprintf(buf, sizeof buf, ",\n  \"total_area_m2\": %.4f,\n  \"classes\": [", total);
    o << buf;
    for (size_t i = 0; i < areas.size(); ++i) {
      const auto& a = areas[i];
      std::snprintf(buf, sizeof buf, "%s\n    {\"code\": %d, \"name\": \"%s\", \"faces\": %zu, \"area_m2\": %.4f, \"fraction\": %.6f}",
                    i ? "," : "", a.code, a.name.c_str(), a.faces, a.area, total > 0 ? a.area / total : 0.0);
      o << buf;
    }
    o << "\n  ]\n}\n";
    if (!o) throw Error(jpath, "write failed");
  }
  out.commit();
  written.push_back(jpath);
  return written;
}

}  // namespace terraseg
