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

#include "data/core/allocator.hpp"
#include "data/core/error.hpp"
#include "data/io/crs.hpp"
#include "data/io/io.hpp"
#include "data/core/log.hpp"
#include "data/core/subprocess.hpp"
#include "data/tiles/voxel.hpp"
#include "infer/scratch.hpp"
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

// The networks allocate and free the same few MB tensors for every batch. glibc's defaults hand
// blocks above its (adaptive) mmap threshold back to the kernel on free and trim the heap top,
// so every batch page-faults its tensors in again (~15% of a sparse file's CPU time in kernel
// page-fault handling). Keep freed memory for reuse instead: the peak stays what it was.
void keep_freed_memory() {
  static const bool once = keep_freed_buffers_for_reuse();
  (void)once;
}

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
    << ", unlabelled " << unlabelled << ", isolated " << isolated << "\n";
  s << "time total " << seconds_total << " s (" << (seconds_total > 0 ? points / seconds_total : 0)
    << " pts/s): pass1 read+bucket " << seconds_bucket << " s, write " << seconds_write << " s\n";
  s << "cpu-seconds per step: features+voxelize " << seconds_voxelize << ", model " << seconds_model
    << ", post-processing " << seconds_post << " (hybrid " << post.seconds_hybrid << ", ground " << post.seconds_ground << ", refine " << post.seconds_refine << ", crf " << post.seconds_crf
    << ", clean " << post.seconds_clean << ", sparse vegetation " << post.seconds_sparse << ")\n";
  s << "voxel size x" << density.scale << " (" << density.bbox_density << " pts/m^2 of the bounding box"
    << (density.measured ? ", " + std::to_string(density.density) + " of occupied cells" : std::string())
    << (density.single_scale_checkpoint ? "; not adapted: the checkpoint was trained at one voxel size" : "") << ")\n";
  s << "post: ground hybrid changed " << post.ground_hybrid
    << (hybrid_density >= 0 ? " (file " + std::to_string(hybrid_density) + " pts/m^2 of occupied 5 m cells)" : std::string())
    << ", ground->non-ground small " << post.ground_small << " floating " << post.ground_floating
    << ", refine ->building " << post.refine_to_building << " ->tree " << post.refine_to_tree << " (tiles "
    << post.refine_tiles << ", too sparse " << post.refine_skipped_sparse << ")"
    << ", crf changed " << post.crf_changed << ", building clean "
    << (post.clean_skipped_no_rgb ? std::string("skipped (no RGB)")
                                  : "changed " + std::to_string(post.clean_changed) + " of " +
                                        std::to_string(post.clean_region) + " region points")
    << ", sparse vegetation ->tree " << post.sparse_to_tree << " (tiles " << post.sparse_tiles
    << (sparse_density >= 0 ? ", file " + std::to_string(sparse_density) + " pts/m^2" : std::string()) << ")"
    << "\n";
  if (context_read > 0)
    s << "catalog context: " << context_read << " points read from neighbouring files in " << seconds_context
      << " s, " << context_records << " tile records kept\n";
  s << "output: " << (las_patched ? "LAS records copied, classification patched" : "rewritten through the writer")
    << (xy_metres_per_unit != 1.0 ? ", input in feet (voxelized in metres, written in the original units)" : "");
  return s.str();
}

std::string default_checkpoint(const std::string& argv0) {
  std::vector<std::string> cands;
  if (const char* env = std::getenv("TERRASEG_MODELS")) cands.push_back((fs::path(env) / "default").string());
  std::error_code ec;
  fs::path dir = running_binary_folder();
  if (dir.empty()) dir = fs::absolute(argv0, ec).parent_path();
  if (!dir.empty()) cands.push_back((dir / ".." / ".." / "models" / "default").lexically_normal().string());
  cands.push_back("models/default");
  for (const auto& c : cands)
    if (fs::exists(fs::path(c) / "model.yaml", ec)) return c;
  return cands.front();
}

VoxelConfig inference_voxel_config(const Hierarchy& model, const InferConfig& cfg) {
  VoxelConfig vcfg = model.meta().voxel;
  if (cfg.tile_xy > 0) vcfg.tile_xy = cfg.tile_xy;
  if (cfg.halo >= 0) vcfg.halo = cfg.halo;
  return vcfg;
}

namespace {

// What a run fixes before bucketing any point.
struct RunPlan {
  VoxelConfig vcfg;
  PostprocessConfig post;
  Tiling tiling;
  TileWindow window;  // the tiles bucketed: all of them, or a catalog file's
  double z_ref = 0, mxy = 1, mz = 1;
  const CoordinateGrid* grid = nullptr;  // catalog members: the shared LAS grid
  double voxel_scale = 1;                // density-adapted voxel size (single files only)
  std::shared_ptr<const PmfRaster> whole_ground;  // post step 0's whole-cloud PMF (sparse single files)
};

// Colour found in pass 1: used at all, and its scale (8- or 16-bit data).
struct ColourScale {
  bool any = false;
  double vox = 1.0 / 255.0;  // to 0..1 (voxel features)
  double post = 1.0;         // to 0..255 (post-processing)
};

// Model S only sees G's non-ground voxels in "nonground" checkpoints, so it
// has no decision for the voxels G called ground: use the neighbours then.
// Points sampled from a mesh: a mesh input, or terraseg-mesh-sample's output (extra dim face_index).
bool sampled_from_mesh(const CloudHeader& h) {
  return is_mesh_format(h.format) || h.prototype.find_extra("face_index") != nullptr;
}

PostprocessConfig effective_post(const CheckpointMeta& meta, const InferConfig& cfg, const CloudHeader& hdr) {
  PostprocessConfig post = post_for_input(cfg.post, sampled_from_mesh(hdr));
  if (cfg.post.ground_components.enabled && cfg.post.ground_components.floating && !post.ground_components.floating)
    log::info("points sampled from a mesh: the floating-ground test is off (post.ground_components.floating_on_meshes)");
  if (meta.split_input != "all" && post.ground_components.enabled && post.ground_components.s_decision == "model") {
    post.ground_components.s_decision = "nearest";
    log::info("checkpoint's model S sees non-ground voxels only: ground components use the nearest-neighbour decision");
  }
  return post;
}

// Header bounds, or one extra streaming pass when the header has none (PLY).
void file_bounds(PointReader& reader, int chunk_points, Eigen::Vector3d& bmin, Eigen::Vector3d& bmax) {
  const CloudHeader& hdr = reader.header();
  bmin = hdr.min;
  bmax = hdr.max;
  if (hdr.bounds_valid) return;
  PointCloud chunk;
  bool first = true;
  while (reader.read(chunk, chunk_points) > 0) {
    Eigen::Vector3d a, b;
    chunk.bounds(a, b);
    bmin = first ? a : bmin.cwiseMin(a);
    bmax = first ? b : bmax.cwiseMax(b);
    first = false;
  }
  reader.rewind();
}

// The tiling over the file (or, for a catalog member, over the catalog, with
// the window on this file's tiles) and the z reference.
RunPlan plan_run(const std::string& input, PointReader& reader, const Hierarchy& model, const InferConfig& cfg,
                 const CatalogScope* scope, InferReport& rep) {
  const CloudHeader& hdr = reader.header();
  if (hdr.point_count == 0) throw Error(input, "no points");
  RunPlan plan;
  plan.vcfg = inference_voxel_config(model, cfg);
  plan.post = effective_post(model.meta(), cfg, hdr);
  rep.points = hdr.point_count;
  plan.mxy = metres_per_unit(hdr.crs.horizontal_units);
  plan.mz = metres_per_unit(hdr.crs.vertical_units);
  rep.xy_metres_per_unit = plan.mxy;
  rep.z_metres_per_unit = plan.mz;
  Eigen::Vector3d bmin, bmax;
  file_bounds(reader, cfg.chunk_points, bmin, bmax);
  const Eigen::Vector2d fmin(bmin.x() * plan.mxy, bmin.y() * plan.mxy), fmax(bmax.x() * plan.mxy, bmax.y() * plan.mxy);
  if (!scope) {  // single files: density-adapted voxel size, whole-cloud PMF for post step 0
    rep.density = adapt_voxel_size(reader, hdr, bmin, bmax, plan.mxy, cfg.density, size_t(cfg.chunk_points),
                                   model.meta().voxel_scales);
    if (rep.density.scale != 1.0) {
      std::ostringstream m;
      m.precision(3);
      if (rep.density.measured) m << "sparse input (" << rep.density.density << " pts/m^2 of occupied cells): ";
      m << "voxel size x" << rep.density.scale << (rep.density.measured ? " (density.enabled)" : " (density.scale)");
      log::info(m.str());
    }
    plan.voxel_scale = rep.density.scale;
    plan.vcfg.voxel_size *= plan.voxel_scale;
    GroundHybridConfig& hybrid = plan.post.ground_hybrid;
    if (wants_whole_cloud_pmf(hybrid, hdr.point_count, bmin, bmax, plan.mxy)) {
      WholeCloudPmf w = stream_pmf_raster(reader, bmin, bmax, plan.mxy, plan.mz, hybrid, size_t(cfg.chunk_points));
      rep.hybrid_density = w.density;
      hybrid.enabled = w.density >= hybrid.min_density;  // too sparse: every tile is left to model G
      if (hybrid.enabled) plan.whole_ground = std::make_shared<const PmfRaster>(std::move(w.raster));
    }
    SparseVegetationConfig& veg = plan.post.sparse_vegetation;
    if (veg.enabled) {  // the whole file's density (post step 4): one streamed pass unless already measured
      if (rep.density.bbox_density >= veg.max_density)
        veg.input_density = rep.density.bbox_density;  // the occupied density is never below it
      else if (rep.density.measured && cfg.density.cell == veg.cell)
        veg.input_density = rep.density.density;
      else
        veg.input_density =
            stream_occupied_density(reader, bmin, bmax, plan.mxy, veg.cell, size_t(cfg.chunk_points));
      rep.sparse_density = veg.input_density;
    }
  }
  if (scope) {
    plan.tiling = make_tiling(plan.vcfg, scope->min_m.head<2>(), scope->max_m.head<2>());
    plan.z_ref = std::floor(scope->min_m.z());
    plan.window = tiles_covering(plan.tiling, fmin, fmax);
    plan.grid = &scope->grid;
  } else {
    plan.tiling = make_tiling(plan.vcfg, fmin, fmax);
    plan.z_ref = std::floor(bmin.z() * plan.mz);
    plan.window = TileWindow{0, 0, plan.tiling.nx_tiles - 1, plan.tiling.ny_tiles - 1};
  }
  rep.tiles = size_t(plan.window.ix1 - plan.window.ix0 + 1) * size_t(plan.window.iy1 - plan.window.iy0 + 1);
  return plan;
}

// Streams every point of `reader` into the buckets (x/y/z in metres) and
// returns the largest colour channel value seen. `count` = points read.
uint16_t stream_points(PointReader& reader, TileBucketer& buckets, const RunPlan& plan, int chunk_points,
                       bool context, log::Progress& prog, uint64_t& count) {
  bool on_grid = true;
  PointCloud chunk;
  uint16_t rgb_max = 0;
  count = 0;
  while (true) {
    const size_t n = reader.read(chunk, chunk_points);
    if (n == 0) break;
    for (const auto& c : chunk.rgb) {
      const uint16_t m = std::max({c[0], c[1], c[2]});
      rgb_max = std::max(rgb_max, m);
    }
    if (plan.grid) on_grid = rebase_chunk(chunk, *plan.grid) && on_grid;
    to_metres(chunk, plan.mxy, plan.mz);
    buckets.add(chunk, count, context);
    count += n;
    if (!context) prog.add(n);
  }
  if (plan.grid && plan.grid->valid && !on_grid)
    log::warn("catalog: some points are not on the catalog's LAS grid (scale/offset); borders may differ in the "
              "last float bit");
  return rgb_max;
}

// The neighbouring files' points inside the window's halo band, as context:
// files [first, last) of the scope.
uint16_t stream_context(const CatalogScope& scope, size_t first, size_t last, TileBucketer& buckets,
                        const RunPlan& plan, int chunk_points, log::Progress& prog, InferReport& rep) {
  const auto t0 = clk::now();
  uint16_t rgb_max = 0;
  for (size_t k = first; k < last; ++k) {
    const std::string& path = scope.context[k];
    auto reader = open_reader(path);
    const double mxy = metres_per_unit(reader->header().crs.horizontal_units);
    const double mz = metres_per_unit(reader->header().crs.vertical_units);
    if (mxy != plan.mxy || mz != plan.mz) throw Error(path, "units differ from the catalog's");
    uint64_t n = 0;
    rgb_max = std::max(rgb_max, stream_points(*reader, buckets, plan, chunk_points, true, prog, n));
    rep.context_read += n;
  }
  rep.context_records = buckets.context_records();
  rep.seconds_context += since(t0);
  return rgb_max;
}

// Pass 1: the input (and the catalog context) bucketed into tile files.
ColourScale bucket_pass(const std::string& input, PointReader& reader, TileBucketer& buckets, const RunPlan& plan,
                        const InferConfig& cfg, const CatalogScope* scope, InferReport& rep) {
  const auto t0 = clk::now();
  const CloudHeader& hdr = reader.header();
  uint64_t count = 0;
  uint16_t rgb_max = 0;
  {
    log::Progress prog("read + bucket", hdr.point_count);
    const size_t before = scope ? std::min(scope->context_before, scope->context.size()) : 0;
    if (scope) rgb_max = stream_context(*scope, 0, before, buckets, plan, cfg.chunk_points, prog, rep);
    rgb_max = std::max(rgb_max, stream_points(reader, buckets, plan, cfg.chunk_points, false, prog, count));
    if (scope)
      rgb_max = std::max(rgb_max, stream_context(*scope, before, scope->context.size(), buckets, plan,
                                                 cfg.chunk_points, prog, rep));
    buckets.finish();
  }
  if (count != hdr.point_count)
    throw Error(input, "header says " + std::to_string(hdr.point_count) + " points, read " + std::to_string(count));
  ColourScale col;
  col.any = rgb_max > 0;
  col.vox = rgb_max <= 255 ? 1.0 / 255.0 : 1.0 / 65535.0;
  col.post = col.vox * 255.0;
  rep.used_rgb = col.any;
  rep.seconds_bucket = since(t0);
  return col;
}

// Tiles of the window owning at least min_points points, row by row.
std::vector<std::array<int, 2>> tiles_to_segment(const TileBucketer& buckets, const TileWindow& w, int min_points) {
  std::vector<std::array<int, 2>> work;
  for (int iy = w.iy0; iy <= w.iy1; ++iy)
    for (int ix = w.ix0; ix <= w.ix1; ++ix)
      if (buckets.owned(ix, iy) >= uint64_t(min_points)) work.push_back({ix, iy});
  return work;
}

// The tile's voxels from its points but those `skip` marks (isolated points; empty: none), whose
// pv is -1. Without skipped points the returns and colours are read in place.
VoxelTile voxelize_batch(const TileBatch& tb, const RunPlan& plan, const ColourScale& col,
                         const std::vector<uint8_t>& skip, std::vector<int32_t>& pv) {
  const size_t n = tb.cloud.size();
  const bool subset = !skip.empty();
  std::vector<uint32_t> kept;  // the voxelized points, when some are skipped
  if (subset)
    for (size_t i = 0; i < n; ++i)
      if (!skip[i]) kept.push_back(uint32_t(i));
  const size_t m = subset ? kept.size() : n;
  auto src = [&](size_t k) { return subset ? size_t(kept[k]) : k; };
  std::vector<float> x(m), y(m), z(m);
  for (size_t k = 0; k < m; ++k) {
    const auto& p = tb.cloud.xyz[src(k)];
    x[k] = p.x();
    y[k] = p.y();
    z[k] = p.z();
  }
  TilePoints tp;
  tp.n = m;
  tp.x = x.data();
  tp.y = y.data();
  tp.z = z.data();
  std::vector<uint8_t> ret;
  std::vector<std::array<uint16_t, 3>> rgb;
  if (!tb.ret.empty()) {
    if (subset)
      for (uint32_t i : kept) ret.push_back(tb.ret[i]);
    tp.returns = subset ? ret.data() : tb.ret.data();
  }
  if (col.any && !tb.cloud.rgb.empty()) {
    if (subset)
      for (uint32_t i : kept) rgb.push_back(tb.cloud.rgb[i]);
    tp.rgb = subset ? rgb.data() : tb.cloud.rgb.data();
    tp.rgb_scale = col.vox;
  }
  std::vector<int32_t> kept_pv;
  VoxelTile vt =
      voxelize_points(tp, plan.vcfg, plan.tiling.core_min(tb.ix, tb.iy), plan.z_ref, subset ? &kept_pv : &pv);
  if (subset) {
    pv.assign(n, -1);
    for (size_t k = 0; k < m; ++k) pv[kept[k]] = kept_pv[k];
  }
  vt.tile_ix = tb.ix;
  vt.tile_iy = tb.iy;
  return vt;
}

// The points of a tile the noise step sets aside (infer/noise_points.hpp); empty when the step is off
// or sets nothing aside, and when every point would be (they are then left to the model).
std::vector<uint8_t> stray_points(const TileBatch& tb, const NoiseConfig& cfg) {
  if (!cfg.enabled) return {};
  std::vector<uint8_t> iso = isolated_points(tb.cloud, cfg);
  const auto k = std::count(iso.begin(), iso.end(), uint8_t(1));
  if (k == 0 || size_t(k) == iso.size()) iso.clear();
  return iso;
}

// Voxel probabilities back to the points (kIgnore outside every voxel).
PointLabels back_project(const TileBatch& tb, const TilePrediction& pred, const std::vector<int32_t>& pv) {
  const size_t n = tb.cloud.size();
  PointLabels pl;
  pl.label.assign(n, kIgnore);
  pl.p_ground.assign(n, 0.f);
  pl.p_building.assign(n, 0.5f);
  for (size_t i = 0; i < n; ++i) {
    const int32_t v = pv[i];
    if (v < 0 || size_t(v) >= pred.labels.size()) continue;
    const float pg = pred.probs[size_t(v) * 3], pb = pred.probs[size_t(v) * 3 + 1], pt = pred.probs[size_t(v) * 3 + 2];
    pl.p_ground[i] = pg;
    pl.p_building[i] = (pb + pt) > 1e-12f ? pb / (pb + pt) : 0.5f;
    pl.label[i] = pred.labels[v];
  }
  return pl;
}

// The labels (and probabilities) of the points the tile owns.
void store_owned(const TileBatch& tb, const PointLabels& pl, bool probabilities, LabelStore& store) {
  for (size_t i = 0; i < tb.cloud.size(); ++i) {
    if (!tb.core[i]) continue;
    const uint64_t id = tb.index[i];
    store.set(id, pl.label[i]);
    if (probabilities && pl.label[i] != kIgnore) {
      const float pg = pl.p_ground[i], png = 1.f - pg;
      store.set_probs(id, pg, png * pl.p_building[i], png * (1.f - pl.p_building[i]));
    }
  }
}

// Per-worker totals of one group, added to the report under the lock.
struct GroupStats {
  double s_vox = 0, s_model = 0, s_post = 0;
  uint64_t voxels = 0, isolated = 0;
  PostprocessReport post;
};

// One group of tiles: load, voxelize, one forward pass of G and S, back-project,
// post-process with the halo as context, store the owned labels.
GroupStats segment_group(TileBucketer& buckets, const std::vector<std::array<int, 2>>& tiles, const RunPlan& plan,
                         const ColourScale& col, const Hierarchy& model, const InferConfig& cfg, LabelStore& store) {
  GroupStats st;
  std::vector<TileBatch> tbs;
  std::vector<VoxelTile> vts;
  std::vector<std::vector<int32_t>> pvs;
  std::vector<std::vector<uint8_t>> isolated;
  for (const auto& t : tiles) {
    tbs.push_back(buckets.load(t[0], t[1]));
    const double ta = thread_cpu();
    isolated.push_back(stray_points(tbs.back(), cfg.noise));
    for (size_t i = 0; i < isolated.back().size(); ++i) st.isolated += isolated.back()[i] && tbs.back().core[i];
    pvs.emplace_back();
    vts.push_back(voxelize_batch(tbs.back(), plan, col, isolated.back(), pvs.back()));
    st.s_vox += thread_cpu() - ta;
  }
  double ta = thread_cpu();
  std::vector<const VoxelTile*> ptrs;
  for (const auto& v : vts) ptrs.push_back(&v);
  const std::vector<TilePrediction> preds = model.predict(ptrs, cfg.tta, plan.voxel_scale);
  st.s_model += thread_cpu() - ta;
  for (size_t k = 0; k < tbs.size(); ++k) {
    ta = thread_cpu();
    st.voxels += vts[k].num_voxels();
    PointLabels pl = back_project(tbs[k], preds[k], pvs[k]);
    st.post.add(postprocess(tbs[k].cloud, col.any, col.post, pl, plan.post, plan.whole_ground.get(), &tbs[k].ret));
    label_isolated_from_nearest(tbs[k].cloud, isolated[k], pl);
    store_owned(tbs[k], pl, cfg.probabilities, store);
    st.s_post += thread_cpu() - ta;
    buckets.remove(tbs[k].ix, tbs[k].iy);
  }
  return st;
}

// The tiles in parallel: groups of up to batch_tiles tiles, one group per worker at a time.
void segment_tiles(TileBucketer& buckets, const RunPlan& plan, const ColourScale& col, const Hierarchy& model,
                   const InferConfig& cfg, LabelStore& store, InferReport& rep) {
  const std::vector<std::array<int, 2>> work = tiles_to_segment(buckets, plan.window, cfg.min_tile_points);
  rep.tiles_processed = work.size();
  const int hw = std::max(1u, std::thread::hardware_concurrency());
  const int threads = cfg.threads > 0 ? cfg.threads : hw;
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
      const std::vector<std::array<int, 2>> tiles(work.begin() + gi * B, work.begin() + std::min(work.size(), gi * B + B));
      const GroupStats st = segment_group(buckets, tiles, plan, col, model, cfg, store);
      std::lock_guard<std::mutex> lk(mu);
      rep.voxels += st.voxels;
      rep.isolated += st.isolated;
      rep.seconds_voxelize += st.s_vox;
      rep.seconds_model += st.s_model;
      rep.seconds_post += st.s_post;
      rep.post.add(st.post);
      prog.add(tiles.size());
    } catch (...) {
      std::lock_guard<std::mutex> lk(mu);
      if (!failure) failure = std::current_exception();
    }
  }
  if (failure) std::rethrow_exception(failure);
  prog.finish();
}

}  // namespace

InferReport run_inference(const std::string& input, const std::string& output, const Hierarchy& model,
                          const InferConfig& cfg, const CatalogScope* scope) {
  const auto t_start = clk::now();
  keep_freed_memory();
  InferReport rep;
  auto reader = open_reader(input);
  las::require_metric_crs(reader->header().crs, input, "terraseg-infer");
  const RunPlan plan = plan_run(input, *reader, model, cfg, scope, rep);
  RunScratch tmp(cfg.temp_dir);
  {
    TileBucketer buckets(plan.tiling, plan.z_ref, tmp.path(), reader->header().has_rgb,
                         size_t(cfg.bucket_buffer_mb) << 20);
    buckets.set_window(plan.window);
    const ColourScale col = bucket_pass(input, *reader, buckets, plan, cfg, scope, rep);
    LabelStore store(tmp.path(), rep.points, cfg.probabilities);
    segment_tiles(buckets, plan, col, model, cfg, store, rep);
    rep.post.clean_skipped_no_rgb = cfg.post.building_clean.enabled && !col.any;
    rep.unlabelled = store.count_unlabelled();
    // pass 2: write
    const auto t0 = clk::now();
    reader.reset();
    rep.las_patched = write_labelled(input, output, store, cfg.classes);
    rep.seconds_write = since(t0);
  }
  rep.seconds_total = since(t_start);
  return rep;
}

}  // namespace terraseg
