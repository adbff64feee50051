// terraseg-fuse --uav U --city C --output FUSED [--uav-out U2] [--report R.json] [--strict] [--config C]
// Registers a UAV capture onto a city model (georeference, ICP on the full
// clouds, ICP on the city crop, ground border ICP with x/y translation zeroed,
// non-rigid vertical seam field), judges the result (verdict ok / suspect /
// failed in the report and on stderr; --strict fails on anything but ok),
// merges them (one source per place) and writes the fused cloud, the
// corrected UAV cloud and a JSON report. Inputs without ground classes get
// their ground from the segmentation model (ground.source: auto / model).
#include <string>

#include "data/core/allocator.hpp"
#include "data/core/output_paths.hpp"
#include "data/cli/cli_util.hpp"
#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "fusion/pipeline.hpp"
#include "data/mesh/mesh_sample.hpp"
#include "data/core/subprocess.hpp"
#include "fusion/ground_model.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  terraseg::enable_mesh_inputs();  // mesh inputs are sampled to points
  terraseg::keep_freed_buffers_for_reuse(size_t(1) << 30);
  return cli::run("terraseg-fuse", [&]() {
    CLI::App app("terraseg-fuse: fuse a UAV point cloud into a city point cloud (configs/fuse.yaml lists every option)");
    cli::CommonOptions common;
    cli::add_common(app, common);
    fusion::FuseFiles f;
    app.add_option("--uav", f.uav, "UAV point cloud (LAS, LAZ or PLY, with CRS or georef.uav_offset)");
    app.add_option("--city", f.city, "city point cloud (LAS, LAZ or PLY); its CRS is the target CRS by default");
    app.add_option("--output,-o", f.output, "fused point cloud (.las, .laz or .ply) with a source_id extra field");
    app.add_option("--uav-out", f.uav_out, "corrected UAV cloud, input point order (.las, .laz or .ply)");
    app.add_option("--report", f.report, "JSON report: every step's transform, fitness, RMSE, seam-gap statistics");
    app.add_flag("--strict", f.strict, "exit non-zero unless the verdict is ok (the report is still written; no cloud is)");
    app.add_option("--heatmap", f.heatmap, "PNG seam-gap heat map: rigid pipeline | after the non-rigid step (blue: UAV ground below city ground, red: above, +-0.5 m)");
    std::string checkpoint;
    app.add_option("--checkpoint,-c", checkpoint,
                   "segmentation checkpoint whose ground model G labels the inputs without ground classes (ground.source "
                   "auto / model; default: $TERRASEG_MODELS/default or <bin>/../../models/default, as terraseg-infer)");
    int rc = cli::parse(app, argc, argv);
    if (rc >= 0) return rc;
    fusion::FuseConfig cfg;
    if (!cli::load_config(common, cfg)) return 0;
    check_outputs({f.uav, f.city}, {f.output, f.uav_out, f.report, f.heatmap});
    if (f.uav.empty() || f.city.empty() || f.output.empty())
      throw Error("terraseg-fuse", "--uav, --city and --output are required (see --help)");
    auto check_out = [](const std::string& p, const char* what) {
      if (p.empty()) return;
      FileFormat ff = FileFormat::unknown;
      std::string ext = p.size() >= 4 ? p.substr(p.size() - 4) : "";
      for (auto& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
      if (ext == ".las") ff = FileFormat::las;
      if (ext == ".laz") ff = FileFormat::laz;
      if (ext == ".ply") ff = FileFormat::ply;
      if (ff == FileFormat::unknown) throw Error(p, std::string(what) + " must end in .las, .laz or .ply");
    };
    check_out(f.output, "--output");
    check_out(f.uav_out, "--uav-out");
    // terraseg-infer runs only if an input needs the model's ground.
    f.ground_model = fusion::infer_ground_model(sibling_binary("terraseg-infer"), checkpoint);
    fusion::fuse_files(f, cfg);
    return 0;
  });
}
