#include "infer/runner.hpp"

#include <omp.h>
#include <unistd.h>

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "data/core/log.hpp"
#include "data/tiles/voxel.hpp"
#include "infer/tile_planner.hpp"
#include "infer/writeback.hpp"
#include "model/hierarchy.hpp"

namespace fs = std::filesystem;

namespace terraseg {

namespace {
using clk = std::chrono::steady_clock;
double since(clk::time_point t) { return std::chrono::duration<double>(clk::now() - t).count(); }
// CPU time of the calling thread (robust to other processes sharing the cores).
double thread_cpu() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// A temporary folder removed on destruction.
struct TempFolder {
  std::string path;
  explicit TempFolder(const std::string& parent) {
    std::string tmpl = (fs::path(parent.empty() ? "." : parent) / ".terraseg-infer-XXXXXX").string();
    std::vector<char> b(tmpl.begin(), tmpl.end());
    b.push_back('\0');
    if (!::mkdtemp(b.data())) throw Error(parent, "cannot create a temporary folder here (set temp_dir)");
    path = b.data();
  }
  ~TempFolder() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

void to_metres(PointCloud& c, double mxy, double mz) {
  if (mxy == 1.0 && mz == 1.0) return;
  c.origin = Eigen::Vector3d(c.origin.x() * mxy, c.origin.y() * mxy, c.origin.z() * mz);
  const float fx = static_cast<float>(mxy), fz = static_cast<float>(mz);
  for (auto& p : c.xyz) p = Eigen::Vector3f(p.x() * fx, p.y() * fx, p.z() * fz);
}
}  // namespace

std::string InferReport::summary() const {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << "points " << points << ", tiles " << tiles_processed << "/" << tiles << ", voxels " << voxels
    << ", unlabelled " << unlabelled << "\n";
  s << "voxel size " << voxel_size << " m (x" << density.scale << "; " << density.bbox_density
    << " pts/m^2 of the bounding box" << (density.measured ? ", " + std::to_string(density.density) + " of occupied cells" : "")
    << ")\n";
  s << "time total " << seconds_total << " s (" << (seconds_total > 0 ? points / seconds_total : 0)
    << " pts/s): pass1 read+bucket " << seconds_bucket << " s, write " << seconds_write << " s\n";
  s << "cpu-seconds per step: features+voxelize " << seconds_voxelize << ", model " << seconds_model
    << ", post-processing " << seconds_post << " (hybrid " << post.seconds_hybrid << ", ground " << post.seconds_ground << ", crf " << post.seconds_crf
    << ", clean " << post.seconds_clean << ")\n";
  s << "post: ground hybrid changed " << post.ground_hybrid << ", ground->non-ground small " << post.ground_small << " floating " << post.ground_floating
    << ", crf changed " << post.crf_changed << ", building clean "
    << (post.clean_skipped_no_rgb ? std::string("skipped (no RGB)")
                                  : "changed " + std::to_string(post.clean_changed) + " of " +
                                        std::to_string(post.clean_region) + " region points")
    << "\n";
  s << "output: " << (las_patched ? "LAS records copied, classification patched" : "rewritten through the writer")
    << (xy_metres_per_unit != 1.0 ? ", input in feet (voxelized in metres, written in the original units)" : "");
  return s.str();
}

std::string default_checkpoint(const std::string& argv0) {
  std::vector<std::string> cands;
  if (const char* env = std::getenv("TERRASEG_MODELS")) cands.push_back((fs::path(env) / "default").string());
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec || exe.empty()) exe = fs::absolute(argv0, ec);
  if (!exe.empty()) cands.push_back((exe.parent_path() / ".." / ".." / "models" / "default").lexically_normal().string());
  cands.push_back("models/default");
  for (const auto& c : cands)
    if (fs::exists(fs::path(c) / "model.yaml", ec)) return c;
  return cands.front();
}

InferReport run_inference(const std::string& input, const std::string& output, const Hierarchy& model,
                          const InferConfig& cfg) {
  const auto t_start = clk::now();
  InferReport rep;
  const CheckpointMeta& meta = model.meta();
  VoxelConfig vcfg = meta.voxel;
  if (cfg.tile_xy > 0) vcfg.tile_xy = cfg.tile_xy;
  if (cfg.halo >= 0) vcfg.halo = cfg.halo;

  // Model S only sees G's non-ground voxels in "nonground" checkpoints, so it
  // has no decision for the voxels G called ground: use the neighbours then.
  PostprocessConfig post = cfg.post;
  if (meta.split_input != "all" && post.ground_components.enabled && post.ground_components.s_decision == "model") {
    post.ground_components.s_decision = "nearest";
    log::info("checkpoint's model S sees non-ground voxels only: ground components use the nearest-neighbour decision");
  }

  // ---- set-up
  auto reader = open_reader(input);
  const CloudHeader& hdr = reader->header();
  if (hdr.point_count == 0) throw Error(input, "no points");
  rep.points = hdr.point_count;
  const double mxy = metres_per_unit(hdr.crs.horizontal_units), mz = metres_per_unit(hdr.crs.vertical_units);
  rep.xy_metres_per_unit = mxy;
  rep.z_metres_per_unit = mz;
  Eigen::Vector3d bmin = hdr.min, bmax = hdr.max;
  PointCloud chunk;
  if (!hdr.bounds_valid) {  // one extra streaming pass
    bool first = true;
    while (reader->read(chunk, cfg.chunk_points) > 0) {
      Eigen::Vector3d a, b;
      chunk.bounds(a, b);
      bmin = first ? a : bmin.cwiseMin(a);
      bmax = first ? b : bmax.cwiseMax(b);
      first = false;
    }
    reader->rewind();
  }
  rep.density = adapt_voxel_size(*reader, hdr, bmin, bmax, mxy, cfg.density, size_t(cfg.chunk_points));
  vcfg.voxel_size *= rep.density.scale;
  rep.voxel_size = vcfg.voxel_size;
  // Step 0 of the post-processing on sparse files: the whole cloud's PMF raster (one streamed pass).
  std::unique_ptr<PmfRaster> whole_ground;
  if (wants_whole_cloud_pmf(post.ground_hybrid, hdr.point_count, bmin, bmax, mxy))
    whole_ground = std::make_unique<PmfRaster>(
        stream_pmf_raster(*reader, bmin, bmax, mxy, mz, post.ground_hybrid.pmf, size_t(cfg.chunk_points)));
  const Tiling tiling = make_tiling(vcfg, Eigen::Vector2d(bmin.x() * mxy, bmin.y() * mxy),
                                    Eigen::Vector2d(bmax.x() * mxy, bmax.y() * mxy));
  rep.tiles = tiling.num_tiles();
  std::string tmp_parent = cfg.temp_dir;
  if (tmp_parent.empty()) {
    tmp_parent = fs::path(output).parent_path().string();
    if (tmp_parent.empty()) tmp_parent = ".";
  }
  TempFolder tmp(tmp_parent);
  const double z_ref = std::floor(bmin.z() * mz);

  // ---- pass 1: stream + bucket
  auto t0 = clk::now();
  TileBucketer buckets(tiling, z_ref, tmp.path, hdr.has_rgb, size_t(cfg.bucket_buffer_mb) << 20);
  bool any_rgb = false;
  uint16_t rgb_max = 0;
  uint64_t index = 0;
  {
    log::Progress prog("read + bucket", hdr.point_count);
    while (true) {
      const size_t n = reader->read(chunk, cfg.chunk_points);
      if (n == 0) break;
      for (const auto& c : chunk.rgb) {
        const uint16_t m = std::max({c[0], c[1], c[2]});
        rgb_max = std::max(rgb_max, m);
      }
      to_metres(chunk, mxy, mz);
      buckets.add(chunk, index);
      index += n;
      prog.add(n);
    }
    buckets.finish();
  }
  any_rgb = rgb_max > 0;
  if (index != hdr.point_count)
    throw Error(input, "header says " + std::to_string(hdr.point_count) + " points, read " + std::to_string(index));
  rep.used_rgb = any_rgb;
  const double vox_rgb_scale = rgb_max <= 255 ? 1.0 / 255.0 : 1.0 / 65535.0;  // to 0..1
  const double post_rgb_scale = vox_rgb_scale * 255.0;                          // to 0..255
  rep.seconds_bucket = since(t0);

  // ---- tiles
  LabelStore store(tmp.path, rep.points, cfg.probabilities);
  std::vector<std::array<int, 2>> work;
  for (int iy = 0; iy < tiling.ny_tiles; ++iy)
    for (int ix = 0; ix < tiling.nx_tiles; ++ix)
      if (buckets.owned(ix, iy) >= uint64_t(cfg.min_tile_points)) work.push_back({ix, iy});
  rep.tiles_processed = work.size();
  const int hw = std::max(1u, std::thread::hardware_concurrency());
  const int threads = cfg.threads > 0 ? cfg.threads : hw;
  // Groups of up to batch_tiles tiles: one forward pass of G and S per group, one group per worker at a time.
  const size_t B = size_t(std::max(1, cfg.batch_tiles));
  const size_t groups = (work.size() + B - 1) / B;
  const int workers = std::max(1, std::min<int>(threads, int(groups)));
  set_model_threads(std::max(1, threads / workers));
  std::mutex mu;
  std::exception_ptr failure;
  log::Progress prog("segment tiles", work.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(workers)
  for (size_t gi = 0; gi < groups; ++gi) {
    {
      std::lock_guard<std::mutex> lk(mu);
      if (failure) continue;
    }
    try {
      const size_t w0 = gi * B, w1 = std::min(work.size(), w0 + B);
      std::vector<TileBatch> tbs;
      std::vector<VoxelTile> vts;
      std::vector<std::vector<int32_t>> pvs;
      double s_vox = 0, s_model = 0, s_post = 0;
      for (size_t w = w0; w < w1; ++w) {
        const int ix = work[w][0], iy = work[w][1];
        tbs.push_back(buckets.load(ix, iy));
        const TileBatch& tb = tbs.back();
        const size_t n = tb.cloud.size();
        const double ta = thread_cpu();
        std::vector<float> x(n), y(n), z(n);
        for (size_t i = 0; i < n; ++i) {
          x[i] = tb.cloud.xyz[i].x();
          y[i] = tb.cloud.xyz[i].y();
          z[i] = tb.cloud.xyz[i].z();
        }
        TilePoints tp;
        tp.n = n;
        tp.x = x.data();
        tp.y = y.data();
        tp.z = z.data();
        if (!tb.ret.empty()) tp.returns = tb.ret.data();
        if (any_rgb && !tb.cloud.rgb.empty()) {
          tp.rgb = tb.cloud.rgb.data();
          tp.rgb_scale = vox_rgb_scale;
        }
        pvs.emplace_back();
        vts.push_back(voxelize_points(tp, vcfg, tiling.core_min(ix, iy), z_ref, &pvs.back()));
        vts.back().tile_ix = ix;
        vts.back().tile_iy = iy;
        s_vox += thread_cpu() - ta;
      }
      double ta = thread_cpu();
      std::vector<const VoxelTile*> ptrs;
      for (const auto& v : vts) ptrs.push_back(&v);
      std::vector<TilePrediction> preds = model.predict(ptrs, cfg.tta, rep.density.scale);
      s_model += thread_cpu() - ta;
      PostprocessReport prep;
      uint64_t nvox = 0;
      for (size_t k = 0; k < tbs.size(); ++k) {
        ta = thread_cpu();
        const TileBatch& tb = tbs[k];
        const TilePrediction& pred = preds[k];
        const std::vector<int32_t>& pv = pvs[k];
        const size_t n = tb.cloud.size();
        nvox += vts[k].num_voxels();
        // Back-project voxel probabilities to points.
        PointLabels pl;
        pl.label.assign(n, kIgnore);
        pl.p_ground.assign(n, 0.f);
        pl.p_building.assign(n, 0.5f);
        for (size_t i = 0; i < n; ++i) {
          const int32_t v = pv[i];
          if (v < 0 || size_t(v) >= pred.labels.size()) continue;
          const float pg = pred.probs[size_t(v) * 3], pb = pred.probs[size_t(v) * 3 + 1],
                      pt = pred.probs[size_t(v) * 3 + 2];
          pl.p_ground[i] = pg;
          pl.p_building[i] = (pb + pt) > 1e-12f ? pb / (pb + pt) : 0.5f;
          pl.label[i] = pred.labels[v];
        }
        prep.add(postprocess(tb.cloud, any_rgb, post_rgb_scale, pl, post, whole_ground.get()));
        for (size_t i = 0; i < n; ++i) {
          if (!tb.core[i]) continue;
          const uint64_t id = tb.index[i];
          store.set(id, pl.label[i]);
          if (cfg.probabilities && pl.label[i] != kIgnore) {
            const float pg = pl.p_ground[i], png = 1.f - pg;
            store.set_probs(id, pg, png * pl.p_building[i], png * (1.f - pl.p_building[i]));
          }
        }
        s_post += thread_cpu() - ta;
        buckets.remove(tb.ix, tb.iy);
      }
      std::lock_guard<std::mutex> lk(mu);
      rep.voxels += nvox;
      rep.seconds_voxelize += s_vox;
      rep.seconds_model += s_model;
      rep.seconds_post += s_post;
      rep.post.add(prep);
      prog.add(tbs.size());
    } catch (...) {
      std::lock_guard<std::mutex> lk(mu);
      if (!failure) failure = std::current_exception();
    }
  }
  if (failure) std::rethrow_exception(failure);
  prog.finish();
  rep.post.clean_skipped_no_rgb = cfg.post.building_clean.enabled && !any_rgb;
  rep.unlabelled = store.count_unlabelled();

  // ---- pass 2: write
  t0 = clk::now();
  reader.reset();
  rep.las_patched = write_labelled(input, output, store, cfg.classes);
  rep.seconds_write = since(t0);
  rep.seconds_total = since(t_start);
  return rep;
}

}  // namespace terraseg
