// terraseg-render IN --output OUT.png [--view top|oblique] [--color class|rgb|height|error] [--truth T]
#include <cstdio>

#include "data/cli/cli_util.hpp"
#include "data/synth/render.hpp"
#include "data/mesh/mesh_sample.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  terraseg::enable_mesh_inputs();  // mesh inputs are sampled to points
  return cli::run("terraseg-render", [&]() {
    CLI::App app("terraseg-render: PNG picture of a point cloud or of a result's errors", "terraseg-render");
    cli::CommonOptions common;
    cli::add_common(app, common);
    std::string input, output, view, color, truth;
    int width = 0;
    app.add_option("input", input, "point cloud (LAS, PLY, mesh)");
    app.add_option("--output,-o", output, "output PNG");
    app.add_option("--view", view, "top or oblique (overrides the config)");
    app.add_option("--color", color, "class, rgb, height or error (overrides the config)");
    app.add_option("--truth", truth, "truth cloud (same points, same order) for --color error");
    app.add_option("--width", width, "image width in pixels (overrides the config)");
    int rc = cli::parse(app, argc, argv);
    if (rc >= 0) return rc;
    RenderConfig cfg;
    if (!view.empty()) common.sets.push_back("view=" + view);
    if (!color.empty()) common.sets.push_back("color=" + color);
    if (width > 0) common.sets.push_back("width=" + std::to_string(width));
    if (!cli::load_config(common, cfg)) return 0;
    if (input.empty()) throw Error("terraseg-render", "no input file given");
    if (output.empty()) throw Error("terraseg-render", "--output is required");
    RenderStats st = render_file(input, output, cfg, truth);
    std::printf("points %lld\n", (long long)st.points);
    if (cfg.color == "error")
      std::printf("compared %lld\nerrors %lld\nerror_rate %.5f\n", (long long)st.compared, (long long)st.errors,
                  st.compared ? double(st.errors) / st.compared : 0.0);
    return 0;
  });
}
