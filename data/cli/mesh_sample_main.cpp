// terraseg-mesh-sample MESH OUT: samples a mesh (OBJ+MTL, PLY with faces,
// glTF/GLB with Draco or quantized attributes, b3dm, tileset.json) to a point
// cloud (.las, .laz or .ply) at a target density, with colours from the textures or
// vertex colours, face normals (extra dims normal_x/y/z) and the face index of
// every point (extra dim face_index, for terraseg-mesh-label).
// Options: configs/mesh-sample.yaml (MeshSampleConfig), --set key=value;
// --mesh-config FILE (the mesh options every binary takes) is the base.
// Labelled meshes: the `labels` section carries face labels into the
// classification (e.g. configs/mesh-sum.yaml for SUM-style PLY tiles).
#include <chrono>
#include <cstdio>

#include "data/cli/cli_util.hpp"
#include "data/io/io.hpp"
#include "data/core/log.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_sample.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  terraseg::enable_mesh_inputs();  // mesh inputs are sampled to points
  CLI::App app{"terraseg-mesh-sample: sample a textured mesh to a point cloud", "terraseg-mesh-sample"};
  cli::CommonOptions common;
  cli::add_common(app, common);
  std::string in, out;
  double density = 0;
  std::string method;
  app.add_option("mesh", in, "input mesh (OBJ, PLY with faces, glTF, GLB, b3dm, tileset.json)")->required();
  app.add_option("output", out, "output point cloud (.las, .laz or .ply)")->required();
  app.add_option("--density", density, "points per square metre (overrides the config)");
  app.add_option("--method", method, "uniform or poisson (overrides the config)");
  int rc = cli::parse(app, argc, argv);
  if (rc >= 0) return rc;
  return cli::run("terraseg-mesh-sample", [&]() -> int {
    MeshSampleConfig cfg = mesh_sample_defaults();  // --mesh-config, then --config
    if (density > 0) cfg.density = density;
    if (!method.empty()) cfg.method = method;
    if (!cli::load_config(common, cfg)) return 0;
    if (density > 0) cfg.density = density;  // the flag wins over the file
    if (!method.empty()) cfg.method = method;
    config::validate(cfg, "command line");
    const auto t0 = std::chrono::steady_clock::now();
    Mesh mesh = read_mesh(in, cfg.read_options());
    PointCloud pc = sample_mesh(mesh, cfg, in);
    write_cloud(pc, out);
    const double area = mesh.total_area();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("mesh %s: %zu vertices, %zu faces, %zu textures, area %.3f m2\n", in.c_str(), mesh.vertex_count(),
                mesh.face_count(), mesh.textures.size(), area);
    std::printf("points %zu (%s, seed %llu): %.4f pts/m2 for target %.4f (%+.3f%%), rgb %s, labels %s, %.2f s -> %s\n",
                pc.size(), cfg.method.c_str(), (unsigned long long)cfg.seed, pc.size() / area, cfg.density,
                100.0 * (pc.size() / area / cfg.density - 1.0), pc.has_rgb() ? "yes" : "no",
                pc.has_classification() ? cfg.labels.source.c_str() : "no", s, out.c_str());
    return 0;
  });
}
