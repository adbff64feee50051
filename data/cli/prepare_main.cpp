// terraseg-prepare --output tiles.h5 [--config C] IN...
// Point clouds -> voxel tiles (rotation/thinning augmentation) in an HDF5 tile store.
#include <cstdio>

#include "data/cli/cli_util.hpp"
#include "data/core/log.hpp"
#include "data/tiles/prepare.hpp"
#include "data/mesh/mesh_sample.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  terraseg::enable_mesh_inputs();  // mesh inputs are sampled to points
  return cli::run("terraseg-prepare", [&]() {
    CLI::App app("terraseg-prepare: point clouds -> voxel tiles in an HDF5 tile store (docs/tiles_h5.md)",
                 "terraseg-prepare");
    cli::CommonOptions common;
    cli::add_common(app, common);
    std::string output;
    std::vector<std::string> inputs;
    app.add_option("--output,-o", output, "output HDF5 tile store (.h5)");
    app.add_option("inputs", inputs, "input point clouds (LAS, PLY, meshes), treated as one scene");
    std::string shard;
    app.add_option("--shard", shard,
                   "I/N: prepare only shard I (0-based) of N of the inputs, a contiguous run of the list balanced by "
                   "point count, as a scene of its own (one store per shard; N jobs write N stores)");
    int rc = cli::parse(app, argc, argv);
    if (rc >= 0) return rc;
    PrepareConfig cfg;
    if (!cli::load_config(common, cfg)) return 0;
    if (output.empty()) throw Error("terraseg-prepare", "--output is required");
    if (inputs.empty()) throw Error("terraseg-prepare", "no input files given");
    if (!shard.empty()) {
      int i = -1, n = 0;
      char tail = 0;
      if (std::sscanf(shard.c_str(), "%d/%d%c", &i, &n, &tail) != 2)
        throw Error("--shard", "'" + shard + "' is not I/N (e.g. 0/4)");
      inputs = shard_inputs(inputs, i, n);
      log::info("prepare: shard " + shard + ": " + std::to_string(inputs.size()) + " input file(s)");
    }
    PrepareStats st = prepare_tiles(inputs, output, cfg);
    std::printf("input_points %lld\nrotations %d\ntiles %lld\nvoxels %lld\npasses %d\nbands %d\n",
                (long long)st.input_points, cfg.rotations, (long long)st.tiles, (long long)st.voxels, st.passes,
                st.bands);
    for (size_t r = 0; r < st.class_voxels.size(); ++r)
      std::printf("rotation %zu voxels ground %lld building %lld tree %lld ignored %lld\n", r,
                  (long long)st.class_voxels[r][0], (long long)st.class_voxels[r][1],
                  (long long)st.class_voxels[r][2], (long long)st.class_voxels[r][3]);
    std::printf("backprojection_agreement %.5f (%lld of %lld labelled core points)\n", st.agreement(),
                (long long)st.backproject_agree, (long long)st.backproject_total);
    std::printf("seconds %.3f\npoints_per_second %.0f\n", st.seconds,
                st.seconds > 0 ? double(st.input_points) * cfg.rotations / st.seconds : 0.0);
    return 0;
  });
}
