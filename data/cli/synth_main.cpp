// terraseg-synth --output OUT.las --seed N --style uav|aircraft [--size-m W] [--points N]
//                [--mesh OUT.obj|.ply|.glb|.gltf]
// A procedural labelled city (ASPRS 2 ground, 6 building, 5 tree), streamed to
// disk; --mesh also writes it as an aircraft- or UAV-style photogrammetric mesh
// with labelled faces (data/synth/synth_mesh.hpp).
#include <cstdio>

#include "data/cli/cli_util.hpp"
#include "data/synth/synth.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  return cli::run("terraseg-synth", [&]() {
    CLI::App app("terraseg-synth: procedural labelled city point cloud (and optional labelled mesh)", "terraseg-synth");
    cli::CommonOptions common;
    cli::add_common(app, common);
    std::string output, mesh, style;
    int64_t seed = -1, points = -1;
    double size_m = -1;
    app.add_option("--output,-o", output, "output point cloud (.las, .laz or .ply)");
    app.add_option("--seed", seed, "random seed (overrides the config's seed)");
    app.add_option("--style", style, "uav or aircraft (overrides the config's style)");
    app.add_option("--size-m", size_m, "scene side in metres (overrides size_m)");
    app.add_option("--points", points, "target number of points (overrides points)");
    app.add_option("--mesh", mesh,
                   "also write the scene as a photogrammetric mesh with labelled faces (.obj, .ply, .glb or .gltf)");
    int rc = cli::parse(app, argc, argv);
    if (rc >= 0) return rc;
    SynthConfig cfg;
    if (common.help_config) {
      cli::load_config(common, cfg);
      return 0;
    }
    if (!style.empty()) common.sets.push_back("style=" + style);
    if (seed >= 0) common.sets.push_back("seed=" + std::to_string(seed));
    if (size_m >= 0) common.sets.push_back("size_m=" + std::to_string(size_m));
    if (points >= 0) common.sets.push_back("points=" + std::to_string(points));
    if (!cli::load_config(common, cfg)) return 0;
    if (output.empty()) throw Error("terraseg-synth", "--output is required");
    SynthStats st = synthesize_to_file(cfg, output, mesh);
    std::printf("style %s\nseed %lld\nsize_m %.1f\npoints %lld\nground %lld\nbuilding %lld\ntree %lld\n"
                "buildings %lld\ntrees %lld\ndensity %.3f\nseconds %.3f\n",
                cfg.style.c_str(), (long long)cfg.seed, cfg.size_m, (long long)st.points, (long long)st.ground,
                (long long)st.building, (long long)st.tree, (long long)st.buildings, (long long)st.trees, st.density,
                st.seconds);
    return 0;
  });
}
