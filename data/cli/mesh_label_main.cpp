// terraseg-mesh-label MESH POINTS OUT_PREFIX: labels the faces of a mesh with
// the majority class of its labelled sampled points (e.g. terraseg-infer
// output of terraseg-mesh-sample points; points keep face_index, or labels are
// transferred by nearest point), writes the labelled mesh(es) and
// OUT_PREFIX_areas.json, and prints the per-class face areas.
// Options: configs/mesh-label.yaml (MeshLabelConfig), --set key=value; the
// `sample` section starts from --mesh-config FILE (the mesh options every
// binary takes), so one file with require_textures: false serves the whole chain.
#include <chrono>
#include <filesystem>
#include <cstdio>

#include "data/core/output_paths.hpp"
#include "data/cli/cli_util.hpp"
#include "data/io/io.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_labels.hpp"
#include "data/mesh/mesh_sample.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  terraseg::enable_mesh_inputs();  // mesh inputs are sampled to points
  CLI::App app{"terraseg-mesh-label: labelled points -> labelled meshes + per-class face areas", "terraseg-mesh-label"};
  cli::CommonOptions common;
  cli::add_common(app, common);
  std::string mesh_path, points_path, prefix, output, truth_path;
  app.add_option("mesh", mesh_path, "the mesh the points were sampled from")->required();
  app.add_option("points", points_path, "labelled points (.las/.laz/.ply, classification = ASPRS codes)")->required();
  app.add_option("prefix", prefix, "output prefix (PREFIX_<class>.obj, PREFIX.ply or PREFIX.obj, PREFIX_areas.json)")
      ->required();
  app.add_option("--output", output, "per_class, ply or obj_groups (overrides the config)");
  app.add_option("--truth", truth_path,
                 "ground-truth labelled points of the same scene: also report the face-area agreement and per-class IoU");
  int rc = cli::parse(app, argc, argv);
  if (rc >= 0) return rc;
  return cli::run("terraseg-mesh-label", [&]() -> int {
    MeshLabelConfig cfg;
    cfg.sample = mesh_sample_defaults();  // --mesh-config, the file every mesh binary takes, then --config
    if (!cli::load_config(common, cfg)) return 0;
    if (!output.empty()) cfg.output = output;
    config::validate(cfg, "command line");
    // The outputs must not be inputs. An output whose folder does not exist yet cannot be an (existing) input; that
    // folder is created (as the mesh writers always did) only once the inputs are read and labelled, so that a
    // failed run leaves nothing behind.
    const std::filesystem::path folder = std::filesystem::path(prefix).parent_path();
    if (folder.empty() || std::filesystem::is_directory(folder))
      check_outputs({mesh_path, points_path, truth_path}, {prefix + ".obj", prefix + ".ply", prefix + "_areas.json"});
    const auto t0 = std::chrono::steady_clock::now();
    Mesh mesh = read_mesh(mesh_path, cfg.sample.read_options());
    PointCloud pts = read_cloud(points_path);
    FaceLabelStats st;
    auto labels = face_majority_labels(mesh, pts, cfg, &st, points_path);
    std::error_code ec;
    if (!folder.empty()) std::filesystem::create_directories(folder, ec);
    if (ec) throw Error(prefix, "cannot create the output folder " + folder.string() + ": " + ec.message());
    auto files = write_labelled_mesh(mesh, labels, prefix, cfg, st);
    auto areas = class_areas(mesh, labels, cfg.classes);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    double total = 0;
    for (const auto& a : areas) total += a.area;
    std::printf("faces %zu: %zu voted, %zu filled from neighbours, %zu unlabelled; ", st.faces, st.voted, st.filled,
                st.unlabelled);
    if (st.used_face_index)
      std::printf("%zu points voted by face_index\n", st.points);
    else
      std::printf("nearest-point transfer: %zu of %zu mesh samples took a label from %zu points\n", st.points_used,
                  st.samples, st.points);
    std::printf("%-12s %6s %10s %14s %9s\n", "class", "code", "faces", "area_m2", "share");
    for (const auto& a : areas)
      std::printf("%-12s %6d %10zu %14.3f %8.2f%%\n", a.name.c_str(), a.code, a.faces, a.area,
                  total > 0 ? 100 * a.area / total : 0.0);
    if (!truth_path.empty()) {
      PointCloud tp = read_cloud(truth_path);
      MeshLabelConfig tc = cfg;
      FaceLabelStats tst;
      // truth points carry no face_index of this sampling: transfer by nearest point
      if (ExtraDim* e = tp.find_extra("face_index")) e->name = "truth_face_index";
      auto truth = face_majority_labels(mesh, tp, tc, &tst, truth_path);
      LabelAgreement ag = compare_face_labels(mesh, labels, truth, cfg.classes);
      std::printf("truth %s: face-area agreement %.2f%% of %.3f m2\n", truth_path.c_str(), 100 * ag.accuracy(), ag.area);
      std::printf("%-12s %14s %14s %8s\n", "class", "truth_m2", "predicted_m2", "IoU");
      for (const auto& c : ag.classes)
        std::printf("%-12s %14.3f %14.3f %7.2f%%\n", c.name.c_str(), c.truth_area, c.pred_area, 100 * c.iou());
    }
    for (const auto& f : files) std::printf("wrote %s\n", f.c_str());
    std::printf("%.2f s\n", s);
    return 0;
  });
}
