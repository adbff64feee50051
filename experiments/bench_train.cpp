// terraseg-bench-train TILES.h5 [--tiles N] [--threads T]
// Speed of the model variants on real prepared tiles, same run, same tiles:
// per-tile inference time of the G+S pair (median), points/s it implies, and
// training step time (forward + backward of G and S, batch of 1 tile).
// Baseline for the ratios: the dense 3D U-Net ("unet3d").
#include <algorithm>
#include <chrono>
#include <cstdio>

#include "data/cli/cli_util.hpp"
#include "model/hierarchy.hpp"
#include "model/net.hpp"
#include "train/trainer.hpp"

using namespace terraseg;

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"terraseg-bench-train: speed of the U-Net variants on prepared tiles", "terraseg-bench-train"};
  std::string path;
  int ntiles = 8, threads = 2;
  app.add_option("tiles", path, "HDF5 tile store")->required();
  app.add_option("--tiles", ntiles, "tiles to time");
  app.add_option("--threads", threads, "torch threads");
  bool skip3d = false;
  int base = NetConfig().base_channels, depth = NetConfig().depth;
  app.add_option("--base", base, "pillar2d base channels");
  app.add_option("--depth", depth, "pillar2d depth");
  app.add_flag("--skip-unet3d", skip3d, "time pillar2d only (no baseline ratios)");
  if (int rc = cli::parse(app, argc, argv); rc >= 0) return rc;
  return cli::run("terraseg-bench-train", [&]() {
    std::vector<VoxelTile> tiles;
    VoxelConfig vc;
    load_tile_store(path, tiles, &vc, nullptr);
    std::vector<VoxelTile> use;
    for (auto& t : tiles)
      if (t.rotation == 0 && int(use.size()) < ntiles) use.push_back(t);
    set_model_threads(threads);
    struct Variant {
      std::string name;
      NetConfig net;
    };
    std::vector<Variant> variants;
    if (!skip3d) {
      variants.push_back({"unet3d", {}});
      variants.back().net.arch = "unet3d";
      variants.back().net.base_channels = 8;
    }
    variants.push_back({"pillar2d", {}});
    variants.back().net.base_channels = base;
    variants.back().net.depth = depth;
    double base_inf = 0, base_train = 0;
    std::printf("tiles %zu, threads %d, mean voxels/tile %.0f\n", use.size(), threads, [&] {
      double s = 0;
      for (auto& t : use) s += double(t.num_voxels());
      return s / double(std::max<size_t>(1, use.size()));
    }());
    for (auto& v : variants) {
      CheckpointMeta meta;
      meta.ground_net = meta.split_net = v.net;
      meta.voxel = vc;
      meta.norm = FeatureNorm::fit(use);
      Hierarchy h(meta, 1);
      h.impl()->ground->eval();
      h.impl()->split->eval();
      std::vector<double> inf, tr;
      double pts = 0;
      for (auto& t : use) {
        h.predict(t);  // warm-up
        auto t0 = std::chrono::steady_clock::now();
        h.predict(t);
        inf.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        uint64_t p = 0;
        for (size_t i = 0; i < t.num_voxels(); ++i)
          if (t.in_core(t.coords[i][0], t.coords[i][1])) p += t.point_count.empty() ? 1 : t.point_count[i];
        pts += double(p);
      }
      h.impl()->ground->train();
      h.impl()->split->train();
      for (auto& t : use) {
        auto t0 = std::chrono::steady_clock::now();
        net::Batch b = net::make_batch({&t}, h.meta());
        auto loss = torch::nn::functional::cross_entropy(
                        h.impl()->ground->forward(b), net::ground_target(b.label),
                        torch::nn::functional::CrossEntropyFuncOptions().ignore_index(net::kIgnoreIndex)) +
                    torch::nn::functional::cross_entropy(
                        h.impl()->split->forward(b), net::split_target(b.label),
                        torch::nn::functional::CrossEntropyFuncOptions().ignore_index(net::kIgnoreIndex));
        loss.backward();
        tr.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      }
      double mi = median(inf), mt = median(tr);
      if (base_inf == 0) base_inf = mi, base_train = mt;
      double sum_inf = 0;
      for (double x : inf) sum_inf += x;
      std::printf("%-9s params %7zu  infer median %.4f s/tile (%.0f core points/s, x%.2f vs unet3d)  "
                  "train step median %.4f s/tile (x%.2f vs unet3d)\n",
                  v.name.c_str(), h.num_parameters(), mi, pts / sum_inf, base_inf / mi, mt, base_train / mt);
    }
    return 0;
  });
}
