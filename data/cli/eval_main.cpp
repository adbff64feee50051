// terraseg-eval --truth T --pred P [--json J] [--classes MAP.yaml] [--ground-errors] [--by FIELD]
// (--truth/--pred may repeat: pairs by order, one summed confusion matrix)
// Scores a predicted cloud against a truth cloud whose points correspond by
// order (same count, same coordinates within --tolerance). Codes are mapped
// to ground / building / tree with the class map (data/classes.hpp); truth
// codes outside the map are not scored. Prints the published table
// (ground, building, tree, macro avg, weighted avg x precision, recall,
// f1-score, IOU, # points) and the confusion matrix as markdown. With --mesh
// (one per --truth, the mesh the points were sampled from), the same table by
// face area: each face takes the majority truth and predicted class of its
// points (face_index), weighted by its area (support in cm2).
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>

#include "data/core/atomic_file.hpp"
#include "data/core/classes.hpp"
#include "data/label/ground_filter.hpp"
#include "data/cli/cli_util.hpp"
#include "data/io/io.hpp"
#include "data/label/metrics.hpp"
#include "data/mesh/mesh_labels.hpp"
#include "data/mesh/mesh_sample.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  terraseg::enable_mesh_inputs();  // mesh inputs are sampled to points
  CLI::App app{"terraseg-eval: per-class precision / recall / F1 / IoU of a prediction against a truth cloud"};
  app.name("terraseg-eval");
  std::vector<std::string> truth_paths, pred_paths, mesh_paths;
  std::string json_path, classes_path;
  std::string by_field;
  bool ground_errors_flag = false;
  double tolerance = -1;
  bool quiet = false;
  app.add_option("--truth", truth_paths, "truth cloud (LAS/LAZ/PLY with classification); repeat for several files")
      ->required();
  app.add_option("--pred", pred_paths,
                 "predicted cloud, same points in the same order; repeat in the order of --truth "
                 "(the confusion matrices are summed)")
      ->required();
  app.add_option("--mesh", mesh_paths,
                 "the mesh the points were sampled from (repeat in the order of --truth): also score by face area "
                 "through the points' face_index");
  app.add_option_function<std::string>(
      "--mesh-config", [](const std::string& path) { set_mesh_sample_defaults(config::load<MeshSampleConfig>(path)); },
      "YAML of mesh reading and sampling options for mesh inputs and --mesh (see configs/mesh.yaml)");
  app.add_option("--json", json_path, "also write the figures and the confusion matrix as JSON here");
  app.add_option("--classes", classes_path, "class map YAML (keys ground, building, tree; see configs/classes.yaml)");
  app.add_option("--tolerance", tolerance,
                 "largest coordinate difference (file units) still counted as the same point; "
                 "default: half the coarser LAS scale, or 1e-3");
  app.add_option("--by", by_field,
                 "also print truth counts per value of this extra-bytes field of the prediction "
                 "(e.g. annotate_step from terraseg-annotate --explain)");
  app.add_flag("--ground-errors", ground_errors_flag,
               "also print the ISPRS filter-test errors: every truth point is ground (classes.ground codes) "
               "or object (any other code); type I, type II and total error in %");
  app.add_flag("--quiet,-q", quiet, "no progress lines on stderr");
  int rc = cli::parse(app, argc, argv);
  if (rc >= 0) return rc;
  return cli::run("terraseg-eval", [&]() {
    log::set_quiet(quiet);
    if (truth_paths.size() != pred_paths.size())
      throw Error("terraseg-eval", std::to_string(truth_paths.size()) + " --truth but " +
                                       std::to_string(pred_paths.size()) + " --pred files (they pair by order)");
    ClassMap map = load_class_map(classes_path);
    auto lut = map.make_lut();
    if (!mesh_paths.empty() && mesh_paths.size() != truth_paths.size())
      throw Error("terraseg-eval", std::to_string(mesh_paths.size()) + " --mesh but " +
                                       std::to_string(truth_paths.size()) + " --truth files (they pair by order)");
    ConfusionMatrix cm(kNumClasses), cm_area(kNumClasses);
    GroundErrors ge;
    std::map<double, std::array<uint64_t, 4>> rows;  // by-field value -> truth ground/building/tree/ignored
    for (size_t k = 0; k < truth_paths.size(); ++k) {
      const std::string& truth_path = truth_paths[k];
      const std::string& pred_path = pred_paths[k];
      PointCloud truth = read_cloud(truth_path);
      PointCloud pred = read_cloud(pred_path);
      if (!truth.has_classification()) throw Error(truth_path, "has no classification to score against");
      if (!pred.has_classification()) throw Error(pred_path, "has no classification to score");
      if (truth.size() != pred.size())
        throw Error(pred_path, "has " + std::to_string(pred.size()) + " points but the truth " + truth_path +
                                   " has " + std::to_string(truth.size()) + " (points must correspond by order)");
      double tol = tolerance;
      if (!(tol >= 0)) {
        tol = 1e-3;
        if (truth.las.valid && pred.las.valid)
          tol = 0.5 * std::max(truth.las.scale.maxCoeff(), pred.las.scale.maxCoeff()) + 1e-9;
      }
      for (size_t i = 0; i < truth.size(); ++i) {
        Eigen::Vector3d d = truth.world(i) - pred.world(i);
        if (d.cwiseAbs().maxCoeff() > tol) {
          char b[256];
          Eigen::Vector3d a = truth.world(i), p = pred.world(i);
          std::snprintf(b, sizeof b,
                        "point %zu is at (%.3f, %.3f, %.3f) but the truth has (%.3f, %.3f, %.3f); the clouds do not "
                        "correspond by order",
                        i, p.x(), p.y(), p.z(), a.x(), a.y(), a.z());
          throw Error(pred_path, b);
        }
      }
      for (size_t i = 0; i < truth.size(); ++i) cm.add(lut[truth.classification[i]], lut[pred.classification[i]]);
      if (!mesh_paths.empty()) {
        Mesh mesh = read_mesh(mesh_paths[k], mesh_sample_defaults().read_options());
        for (const FaceVote& v : face_area_votes(mesh, truth, pred, pred_path))
          cm_area.add(lut[uint8_t(v.truth)], v.pred < 0 ? kNumClasses : lut[uint8_t(v.pred)],
                      uint64_t(std::llround(v.area * 1e4)));
      }
      if (ground_errors_flag) {
        std::vector<uint8_t> tg(truth.size()), pg(truth.size());
        for (size_t i = 0; i < truth.size(); ++i) {
          tg[i] = lut[truth.classification[i]] == kGround;
          pg[i] = lut[pred.classification[i]] == kGround;
        }
        GroundErrors e = ground_errors(tg, pg);
        ge.ground += e.ground;
        ge.object += e.object;
        ge.ground_as_object += e.ground_as_object;
        ge.object_as_ground += e.object_as_ground;
      }
      if (!by_field.empty()) {
        const ExtraDim* f = pred.find_extra(by_field);
        if (!f) throw Error(pred_path, "has no extra field '" + by_field + "'");
        for (size_t i = 0; i < pred.size(); ++i) {
          uint8_t t = lut[truth.classification[i]];
          rows[f->values[i]][t < 3 ? t : 3]++;
        }
      }
    }
    if (cm.total() == 0) throw Error(truth_paths[0], "no point has a scored class (see --classes)");
    Metrics m = compute_metrics(cm);
    std::cout << markdown_table(m) << "\n" << confusion_markdown(cm) << "\n";
    std::printf("accuracy %.4f over %llu scored points (%llu truth points ignored)\n", m.accuracy,
                (unsigned long long)m.total, (unsigned long long)m.ignored);
    if (!mesh_paths.empty()) {
      if (cm_area.total() == 0) throw Error(mesh_paths[0], "no face has a scored truth class");
      Metrics ma = compute_metrics(cm_area);
      std::cout << "\nby face area (# points = cm2 of faces):\n" << markdown_table(ma) << "\n"
                << confusion_markdown(cm_area) << "\n";
      std::printf("face-area accuracy %.4f over %.3f m2\n", ma.accuracy, double(ma.total) * 1e-4);
    }
    if (ground_errors_flag)
      std::printf("\n| ground points | object points | type I (%%) | type II (%%) | total error (%%) |\n"
                  "|---|---|---|---|---|\n| %llu | %llu | %.2f | %.2f | %.2f |\n",
                  (unsigned long long)ge.ground, (unsigned long long)ge.object, ge.type1(), ge.type2(), ge.total());
    if (!by_field.empty()) {
      std::printf("\n| %s | truth ground | truth building | truth tree | truth ignored |\n|---|---|---|---|---|\n",
                  by_field.c_str());
      for (const auto& [v, cnt] : rows)
        std::printf("| %g | %llu | %llu | %llu | %llu |\n", v, (unsigned long long)cnt[0], (unsigned long long)cnt[1],
                    (unsigned long long)cnt[2], (unsigned long long)cnt[3]);
    }
    if (!json_path.empty()) {
      AtomicFile f(json_path);
      {
        std::ofstream o(f.temp_path());
        o << to_json(m, &cm);
        if (!o) throw Error(json_path, "cannot write");
      }
      f.commit();
    }
    return 0;
  });
}
