// Trainer (torch side). See trainer.hpp.
#include "train/trainer.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <random>
#include <sstream>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "data/label/metrics.hpp"
#include "data/tiles/tiles_h5.hpp"
#include "model/checkpoint.hpp"
#include "model/hierarchy.hpp"
#include "model/net.hpp"
#include "train/plot.hpp"
#include "train/tile_stream.hpp"

namespace fs = std::filesystem;
namespace F = torch::nn::functional;

namespace terraseg {
namespace {

uint64_t mix(uint64_t a, uint64_t b) {
  uint64_t z = a * 0x9E3779B97F4A7C15ULL + b + 0x632BE59BD9B4E019ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// Voxel counts of the two stages' classes: G ground / non-ground, S building / tree.
void count_stage_classes(const std::vector<uint8_t>& labels, std::vector<double>& c) {
  for (uint8_t l : labels) {
    if (l == kGround) c[0] += 1;
    if (l == kBuilding || l == kTree) c[1] += 1;
    if (l == kBuilding) c[2] += 1;
    if (l == kTree) c[3] += 1;
  }
}

std::vector<double> class_weights(double c0, double c1, const std::string& mode) {
  std::vector<double> w{1.0, 1.0};
  if (mode == "none") return w;
  const double c[2] = {c0, c1}, tot = c0 + c1;
  for (int k = 0; k < 2; ++k) {
    double f = c[k] > 0 ? c[k] / tot : 1.0;
    w[static_cast<size_t>(k)] = mode == "inv" ? 1.0 / f : 1.0 / std::sqrt(f);
  }
  double m = (w[0] + w[1]) / 2;
  for (auto& x : w) x /= m;
  return w;
}

struct Validation {
  double weighted_f1 = -1, score = -1;
  std::vector<double> f1, iou;
};

Validation validate(const Hierarchy& h, const std::vector<VoxelTile>& val, int batch, bool ground_only) {
  ConfusionMatrix cm2(2, {"ground", "non-ground"});
  Metrics m3 = evaluate_voxels(h, val, batch, &cm2);
  Validation out;
  for (const auto& c : m3.per_class) {
    out.f1.push_back(c.f1);
    out.iou.push_back(c.iou);
  }
  out.weighted_f1 = m3.weighted.f1;
  out.score = ground_only ? compute_metrics(cm2).weighted.f1 : m3.weighted.f1;
  if (m3.total == 0) out.score = out.weighted_f1 = -1;
  return out;
}

YAML::Node record_to_yaml(const EpochRecord& r) {
  YAML::Node n;
  n["epoch"] = r.epoch;
  n["lr"] = r.lr;
  n["loss"] = r.loss;
  n["loss_ground"] = r.loss_ground;
  n["loss_split"] = r.loss_split;
  n["val_weighted_f1"] = r.val_weighted_f1;
  n["val_f1"] = r.val_f1;
  n["val_iou"] = r.val_iou;
  n["seconds"] = r.seconds;
  n["voxels_per_s"] = r.voxels_per_s;
  n["tiles_per_s"] = r.tiles_per_s;
  n["voxels"] = static_cast<uint64_t>(r.voxels);
  n["tiles"] = static_cast<uint64_t>(r.tiles);
  return n;
}

EpochRecord record_from_yaml(const YAML::Node& n) {
  EpochRecord r;
  r.epoch = n["epoch"].as<int>();
  r.lr = n["lr"].as<double>();
  r.loss = n["loss"].as<double>();
  r.loss_ground = n["loss_ground"].as<double>();
  r.loss_split = n["loss_split"].as<double>();
  r.val_weighted_f1 = n["val_weighted_f1"].as<double>();
  r.val_f1 = n["val_f1"].as<std::vector<double>>();
  r.val_iou = n["val_iou"].as<std::vector<double>>();
  r.seconds = n["seconds"].as<double>();
  r.voxels_per_s = n["voxels_per_s"].as<double>();
  r.tiles_per_s = n["tiles_per_s"].as<double>();
  r.voxels = n["voxels"].as<size_t>();
  r.tiles = n["tiles"].as<size_t>();
  return r;
}

void write_text(const std::string& path, const std::string& text) {
  AtomicFile out(path);
  {
    std::ofstream f(out.temp_path());
    f << text;
    if (!f) throw Error(path, "cannot write");
  }
  out.commit();
}

std::string csv(const std::vector<EpochRecord>& h) {
  std::ostringstream os;
  os << "epoch,lr,loss,loss_ground,loss_split,val_weighted_f1,f1_ground,f1_building,f1_tree,iou_ground,iou_building,"
        "iou_tree,seconds,tiles,voxels,tiles_per_s,voxels_per_s\n";
  for (const auto& r : h) {
    os << r.epoch << ',' << r.lr << ',' << r.loss << ',' << r.loss_ground << ',' << r.loss_split << ','
       << r.val_weighted_f1;
    for (size_t k = 0; k < 3; ++k) os << ',' << (k < r.val_f1.size() ? r.val_f1[k] : -1.0);
    for (size_t k = 0; k < 3; ++k) os << ',' << (k < r.val_iou.size() ? r.val_iou[k] : -1.0);
    os << ',' << r.seconds << ',' << r.tiles << ',' << r.voxels << ',' << r.tiles_per_s << ',' << r.voxels_per_s
       << '\n';
  }
  return os.str();
}

void write_curves(const std::string& path, const std::vector<EpochRecord>& h) {
  PlotPanel loss, f1;
  PlotSeries l{"loss", {}, {0, 0, 0}}, lg{"loss_ground", {}, {120, 80, 20}}, ls{"loss_split", {}, {20, 120, 200}};
  PlotSeries wf{"val weighted F1", {}, {0, 0, 0}}, fg{"F1 ground", {}, {150, 100, 30}},
      fb{"F1 building", {}, {220, 30, 30}}, ft{"F1 tree", {}, {30, 160, 30}};
  for (const auto& r : h) {
    l.y.push_back(r.loss);
    lg.y.push_back(r.loss_ground);
    ls.y.push_back(r.loss_split);
    wf.y.push_back(r.val_weighted_f1 >= 0 ? r.val_weighted_f1 : NAN);
    fg.y.push_back(r.val_f1.size() > 0 && r.val_weighted_f1 >= 0 ? r.val_f1[0] : NAN);
    fb.y.push_back(r.val_f1.size() > 1 && r.val_weighted_f1 >= 0 ? r.val_f1[1] : NAN);
    ft.y.push_back(r.val_f1.size() > 2 && r.val_weighted_f1 >= 0 ? r.val_f1[2] : NAN);
  }
  loss.series = {lg, ls, l};
  f1.series = {fg, fb, ft, wf};
  f1.fixed_range = true;
  f1.ymin = 0;
  f1.ymax = 1;
  write_plot_png(path, {loss, f1});
}

void log_epoch(const EpochRecord& rec) {
  std::ostringstream msg;
  msg.precision(4);
  msg << "epoch " << rec.epoch << ": loss " << rec.loss << " (G " << rec.loss_ground << ", S " << rec.loss_split
      << ")";
  if (rec.val_weighted_f1 >= 0) {
    msg << ", val wF1 " << rec.val_weighted_f1 << " F1 g/b/t";
    for (double f : rec.val_f1) msg << " " << f;
  }
  msg << ", " << rec.seconds << " s, " << static_cast<long long>(rec.voxels_per_s) << " voxels/s";
  log::info(msg.str());
}

}  // namespace

Metrics evaluate_voxels(const Hierarchy& h, const std::vector<VoxelTile>& val, int batch,
                        ConfusionMatrix* cm2) {
  ConfusionMatrix cm3(3, {"ground", "building", "tree"});
  std::vector<const VoxelTile*> scored;
  for (const auto& t : val)
    if (t.rotation == 0 && t.num_voxels() > 0 && !t.labels.empty()) scored.push_back(&t);
  const size_t bs = static_cast<size_t>(std::max(1, batch));
  for (size_t i = 0; i < scored.size(); i += bs) {
    std::vector<const VoxelTile*> part(scored.begin() + static_cast<std::ptrdiff_t>(i),
                                       scored.begin() + static_cast<std::ptrdiff_t>(std::min(scored.size(), i + bs)));
    bool same = true;
    for (const auto* t : part) same = same && t->nx == part[0]->nx && t->ny == part[0]->ny;
    std::vector<TilePrediction> preds;
    if (same) {
      preds = h.predict(part);
    } else {
      for (const auto* t : part) preds.push_back(h.predict(*t));
    }
    for (size_t k = 0; k < part.size(); ++k) {
      const VoxelTile& t = *part[k];
      for (size_t v = 0; v < t.num_voxels(); ++v) {
        if (!t.in_core(t.coords[v][0], t.coords[v][1])) continue;
        const uint64_t w = t.point_count.empty() ? 1 : t.point_count[v];
        const int truth = t.labels[v], pred = preds[k].labels[v];
        cm3.add(truth, pred, w);
        if (cm2 && truth <= kTree) cm2->add(truth == kGround ? 0 : 1, pred == kGround ? 0 : 1, w);
      }
    }
  }
  return compute_metrics(cm3);
}

void load_tile_store(const std::string& path, std::vector<VoxelTile>& tiles, VoxelConfig* voxel,
                     ClassMap* class_map) {
  TileStoreReader r(path);
  tiles.clear();
  tiles.reserve(r.size());
  for (size_t i = 0; i < r.size(); ++i) tiles.push_back(r.read(i));
  if (voxel) *voxel = r.meta().voxel;
  if (class_map) *class_map = r.meta().class_map;
}

namespace {

// Everything one training run holds between its steps.
struct Run {
  const TrainConfig& cfg;
  const TrainRequest& req;
  ProcessGroup& group;
  std::shared_ptr<const TileSource> source;
  std::vector<VoxelTile> val;
  std::string last_dir, best_dir;
  bool train_g = true, train_s = true;
  std::unique_ptr<Hierarchy> h;
  std::unique_ptr<torch::optim::Adam> opt;
  std::vector<torch::Tensor> g_params, s_params;
  torch::Tensor wg, ws;        // class weights of the two losses
  std::vector<size_t> pool;    // usable training tiles (source indices)
  TrainSummary sum;
  int start_epoch = 0;
  std::shared_ptr<ResidentCounter> resident = std::make_shared<ResidentCounter>();
  Run(const TrainConfig& c, const TrainRequest& r, ProcessGroup& g) : cfg(c), req(r), group(g) {}
};

// Tiles `pool` in 1 of every `world` shares (this rank's), for statistics all-reduced afterwards.
std::vector<size_t> rank_share(size_t n, const ProcessGroup& g) {
  std::vector<size_t> out;
  for (size_t i = size_t(g.rank()); i < n; i += size_t(g.world_size())) out.push_back(i);
  return out;
}

// Feature normalisation of a fresh model over all training tiles: each rank reads its share.
FeatureNorm fit_feature_norm(Run& run) {
  FeatureMoments m;
  m.names = run.source->feature_names();
  for (size_t i : rank_share(run.source->size(), run.group)) m.add(run.source->read(i));
  m.sum.resize(m.names.size(), 0.0), m.sq.resize(m.names.size(), 0.0);
  std::vector<double> all = m.sum;
  all.insert(all.end(), m.sq.begin(), m.sq.end());
  all.push_back(m.count);
  run.group.allreduce_sum(all);
  const size_t c = m.names.size();
  std::copy(all.begin(), all.begin() + std::ptrdiff_t(c), m.sum.begin());
  std::copy(all.begin() + std::ptrdiff_t(c), all.begin() + std::ptrdiff_t(2 * c), m.sq.begin());
  m.count = all.back();
  return m.finish();
}

void resume_model(Run& run) {
  if (!fs::is_regular_file(run.last_dir + "/trainer_state.yaml"))
    throw Error(run.req.output, "nothing to resume (no last/trainer_state.yaml)");
  run.h = std::make_unique<Hierarchy>(Hierarchy::load(run.last_dir));
  YAML::Node state = YAML::LoadFile(run.last_dir + "/trainer_state.yaml");
  run.start_epoch = state["epoch"].as<int>();
  run.sum.best_epoch = state["best_epoch"].as<int>();
  run.sum.best_score = state["best_score"].as<double>();
  for (const auto& n : state["history"]) run.sum.history.push_back(record_from_yaml(n));
  log::info("resuming " + run.req.output + " after epoch " + std::to_string(run.start_epoch));
}

void create_model(Run& run, const TrainData& data) {
  const TrainConfig& cfg = run.cfg;
  CheckpointMeta meta;
  meta.ground_net = cfg.ground_net;
  meta.split_net = cfg.split_net;
  meta.voxel = data.voxel;
  meta.class_map = data.class_map;
  meta.norm = fit_feature_norm(run);
  for (const auto& name : cfg.blind_features) {
    auto it = std::find(meta.norm.names.begin(), meta.norm.names.end(), name);
    if (it == meta.norm.names.end())
      throw Error("training config", "blind_features names '" + name + "', which the tile store does not have");
    meta.norm.std[static_cast<size_t>(it - meta.norm.names.begin())] = 0.0f;
  }
  meta.split_input = cfg.split_input;
  meta.height_scale = cfg.height_scale;
  run.h = std::make_unique<Hierarchy>(std::move(meta), static_cast<uint64_t>(cfg.seed));
}

// Fine-tuning: a feature that the checkpoint was blind to and that the config does not blind is unblinded.
void unblind_on_init(Run& run) {
  const FeatureNorm& norm = run.h->meta().norm;
  for (const auto& name : run.cfg.blind_features) {
    auto it = std::find(norm.names.begin(), norm.names.end(), name);
    if (it != norm.names.end() && norm.std[size_t(it - norm.names.begin())] > FeatureNorm::kConstantStd)
      log::warn("blind_features: the checkpoint already uses '" + name + "'; fine-tuning keeps it");
  }
  std::vector<std::string> names = unblind_features(*run.h, fit_feature_norm(run), run.cfg.blind_features);
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  if (!names.empty()) log::info("unblinded (fresh normalisation, input weights from 0): " + list);
}

// Model: resumed, initialised from a checkpoint, or fresh; then stamped with this run's provenance.
void open_model(Run& run, const TrainData& data) {
  if (run.req.resume) {
    resume_model(run);
  } else if (!run.req.init.empty()) {
    run.h = std::make_unique<Hierarchy>(Hierarchy::load(run.req.init));
    log::info("initialised from " + run.req.init);
    unblind_on_init(run);
  } else {
    create_model(run, data);
  }
  CheckpointMeta& meta = run.h->meta();
  if (std::abs(meta.voxel.voxel_size - data.voxel.voxel_size) > 1e-9)
    throw Error(run.req.init.empty() ? run.req.output : run.req.init,
                "checkpoint voxel size differs from the training data's (" + std::to_string(data.voxel.voxel_size) + ")");
  for (double s : data.voxel_scales)  // the checkpoint records every voxel size it has been trained on
    if (std::none_of(meta.voxel_scales.begin(), meta.voxel_scales.end(), [&](double m) { return std::abs(m - s) < 1e-9; }))
      meta.voxel_scales.push_back(s);
  std::sort(meta.voxel_scales.begin(), meta.voxel_scales.end());
  VoxelTile probe;
  probe.feature_names = run.source->feature_names();
  meta.norm.columns_in(probe, "training data");  // every model feature present
  meta.data_digest = data.digest;
  meta.git_revision = git_revision();
  meta.command = run.req.command;
  std::vector<std::string> stages = meta.stages_trained;
  if (run.train_g && std::find(stages.begin(), stages.end(), "ground") == stages.end()) stages.push_back("ground");
  if (run.train_s && std::find(stages.begin(), stages.end(), "split") == stages.end()) stages.push_back("split");
  meta.stages_trained = stages;
}

// Which parameters train, Adam over them, and every rank starting from rank 0's weights.
void setup_optimizer(Run& run) {
  auto& G = run.h->impl()->ground;
  auto& S = run.h->impl()->split;
  for (auto& p : G->parameters()) {
    p.set_requires_grad(run.train_g);
    if (run.train_g) run.g_params.push_back(p);
  }
  for (auto& p : S->parameters()) {
    p.set_requires_grad(run.train_s);
    if (run.train_s) run.s_params.push_back(p);
  }
  std::vector<torch::Tensor> params = run.g_params;
  params.insert(params.end(), run.s_params.begin(), run.s_params.end());
  run.opt = std::make_unique<torch::optim::Adam>(
      params, torch::optim::AdamOptions(run.cfg.lr).weight_decay(run.cfg.weight_decay));
  if (run.req.resume && fs::is_regular_file(run.last_dir + "/optimizer.pt"))
    torch::load(*run.opt, run.last_dir + "/optimizer.pt");
  std::vector<torch::Tensor> state;
  for (auto* net : {&G, &S}) {
    for (auto& p : (*net)->parameters()) state.push_back(p);
    for (auto& b : (*net)->buffers()) state.push_back(b);
  }
  torch::NoGradGuard no_grad;
  run.group.broadcast(state);
}

// Class weights from the voxel counts of all training tiles (each rank counts its share) and the tile pool.
void setup_class_weights_and_pool(Run& run) {
  std::vector<double> counts(4, 0.0);
  for (size_t i : rank_share(run.source->size(), run.group)) count_stage_classes(run.source->read_labels(i), counts);
  run.group.allreduce_sum(counts);
  auto wg_v = class_weights(counts[0], counts[1], run.cfg.class_weighting);
  auto ws_v = class_weights(counts[2], counts[3], run.cfg.class_weighting);
  run.wg = torch::tensor({static_cast<float>(wg_v[0]), static_cast<float>(wg_v[1])});
  run.ws = torch::tensor({static_cast<float>(ws_v[0]), static_cast<float>(ws_v[1])});
  log::info("class weights: G ground/non-ground " + std::to_string(wg_v[0]) + "/" + std::to_string(wg_v[1]) +
            ", S building/tree " + std::to_string(ws_v[0]) + "/" + std::to_string(ws_v[1]));
  for (size_t i = 0; i < run.source->size(); ++i)
    if ((run.cfg.use_rotated_tiles || run.source->rotation(i) == 0) && run.source->num_voxels(i) >= 2)
      run.pool.push_back(i);
  if (run.pool.empty()) throw Error("training data", "no usable training tiles");
}

// The epoch's plan: shuffled tiles, cut into global minibatches and slices.
struct EpochPlan {
  std::vector<size_t> order;  // source indices, epoch order
  size_t global_batch = 0, slice = 0, slices = 0, steps = 0;
  // Positions in `order` of slice s of step k (clipped to the epoch's end).
  std::pair<size_t, size_t> range(size_t k, size_t s) const {
    const size_t b = std::min(order.size(), k * global_batch + s * slice);
    return {b, std::min(order.size(), b + slice)};
  }
};

EpochPlan plan_epoch(const Run& run, int epoch) {
  EpochPlan p;
  p.order = run.pool;
  std::mt19937_64 rng(mix(static_cast<uint64_t>(run.cfg.seed), 1000 + static_cast<uint64_t>(epoch)));
  std::shuffle(p.order.begin(), p.order.end(), rng);
  if (run.cfg.max_tiles_per_epoch > 0 && p.order.size() > size_t(run.cfg.max_tiles_per_epoch))
    p.order.resize(size_t(run.cfg.max_tiles_per_epoch));
  const size_t micro = size_t(run.cfg.micro_batches), world = size_t(run.group.world_size());
  p.global_batch = size_t(run.cfg.batch_size) * world;
  p.slice = size_t(run.cfg.batch_size) / micro;
  p.slices = world * micro;
  p.steps = (p.order.size() + p.global_batch - 1) / p.global_batch;
  return p;
}

// Source indices this rank reads in the epoch, in the order it uses them.
std::vector<size_t> rank_sequence(const EpochPlan& p, const ProcessGroup& g, int micro) {
  std::vector<size_t> seq;
  for (size_t k = 0; k < p.steps; ++k)
    for (int m = 0; m < micro; ++m) {
      auto [b, e] = p.range(k, size_t(g.rank() * micro + m));
      for (size_t i = b; i < e; ++i) seq.push_back(p.order[i]);
    }
  return seq;
}

// One slice's inputs and targets; the loss sums and weight totals are filled by the step.
struct Slice {
  std::vector<std::shared_ptr<const VoxelTile>> tiles;
  net::Batch b, bs;  // all voxels; the voxels model S sees (when split_input is nonground)
  torch::Tensor tg, ts;
  bool g_ok = false, s_ok = false;
};

torch::Tensor weight_total(const torch::Tensor& target, const torch::Tensor& w) {
  auto valid = target != net::kIgnoreIndex;
  return w.index_select(0, target.masked_select(valid)).sum();
}

void build_slice(const Run& run, Slice& sl, double* den) {
  std::vector<const VoxelTile*> ptrs;
  for (const auto& t : sl.tiles) ptrs.push_back(t.get());
  const CheckpointMeta& meta = run.h->meta();
  if (ptrs.empty()) return;
  sl.b = net::make_batch(ptrs, meta);
  if (sl.b.feats.size(0) < 2) return;
  if (run.train_g) {
    sl.tg = net::ground_target(sl.b.label);
    den[0] += weight_total(sl.tg, run.wg).item<double>();
    sl.g_ok = true;
  }
  if (!run.train_s) return;
  if (meta.split_input == "all") {
    sl.bs = sl.b;
  } else {
    std::vector<std::vector<uint8_t>> masks;
    for (const auto* t : ptrs) {
      std::vector<uint8_t> m(t->num_voxels(), 1);
      for (size_t i = 0; i < t->labels.size(); ++i) m[i] = t->labels[i] != kGround;
      masks.push_back(std::move(m));
    }
    sl.bs = net::make_batch(ptrs, meta, &masks);
    if (sl.bs.feats.size(0) < 2) return;
  }
  sl.ts = net::split_target(sl.bs.label);
  den[1] += weight_total(sl.ts, run.ws).item<double>();
  sl.s_ok = true;
}

// Zero gradients for parameters a rank did not reach, so every rank reduces the same tensors.
void collect_grads(std::vector<torch::Tensor>& params, std::vector<torch::Tensor>& grads) {
  for (auto& p : params) {
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    grads.push_back(p.grad());
  }
}

struct StepLoss {
  bool stepped = false;
  double ground = 0, split = 0;
};

// One optimizer step over the global minibatch, of which `slices` are this rank's:
// global slice indices first_slice, first_slice + 1, ... (their dropout seeds).
StepLoss train_step(Run& run, std::vector<Slice>& slices, uint64_t drop_seed, uint64_t first_slice) {
  const bool sliced = run.group.world_size() * run.cfg.micro_batches > 1;
  auto& G = run.h->impl()->ground;
  auto& S = run.h->impl()->split;
  std::vector<double> den(2, 0.0);
  for (auto& sl : slices) build_slice(run, sl, den.data());
  run.group.allreduce_sum(den);
  const bool g_on = den[0] > 0, s_on = den[1] > 0;
  StepLoss out;
  if (!g_on && !s_on) return out;
  run.opt->zero_grad();
  std::vector<double> num(2, 0.0);
  for (size_t k = 0; k < slices.size(); ++k) {
    Slice& sl = slices[k];
    // Dropout draws: seeded per global slice when the minibatch is sliced; one
    // process without slices keeps one stream per epoch (as before slicing existed).
    if (sliced) torch::manual_seed(mix(drop_seed, first_slice + k) >> 1);
    torch::Tensor loss = torch::zeros({});
    const auto sum_ce = [](const torch::Tensor& w) {
      return F::CrossEntropyFuncOptions().weight(w).ignore_index(net::kIgnoreIndex).reduction(torch::kSum);
    };
    if (g_on && sl.g_ok) {
      auto lg = F::cross_entropy(G->forward(sl.b), sl.tg, sum_ce(run.wg));
      num[0] += lg.item<double>();
      loss = loss + lg / den[0];
    }
    if (s_on && sl.s_ok) {
      auto ls = F::cross_entropy(S->forward(sl.bs), sl.ts, sum_ce(run.ws));
      num[1] += ls.item<double>();
      loss = loss + ls / den[1];
    }
    if (loss.requires_grad()) loss.backward();
  }
  std::vector<torch::Tensor> grads;
  if (g_on) collect_grads(run.g_params, grads);
  if (s_on) collect_grads(run.s_params, grads);
  run.group.allreduce_sum(grads);
  run.group.allreduce_sum(num);
  run.opt->step();
  out.stepped = true;
  out.ground = g_on ? num[0] / den[0] : 0.0;
  out.split = s_on ? num[1] / den[1] : 0.0;
  return out;
}

double epoch_lr(const TrainConfig& cfg, int epoch) {
  if (cfg.lr_schedule != "cosine") return cfg.lr;
  return cfg.lr * (0.05 + 0.95 * 0.5 * (1.0 + std::cos(M_PI * double(epoch) / double(cfg.epochs))));
}

// BatchNorm running statistics: the mean over ranks (each saw its own slices).
void average_buffers(Run& run) {
  if (!run.group.distributed()) return;
  std::vector<torch::Tensor> bufs;
  for (auto* net : {&run.h->impl()->ground, &run.h->impl()->split})
    for (auto& b : (*net)->buffers())
      if (b.is_floating_point()) bufs.push_back(b);
  torch::NoGradGuard no_grad;
  run.group.allreduce_sum(bufs);
  for (auto& b : bufs) b.div_(double(run.group.world_size()));
}

// Trains one epoch; fills the record's loss, counts and timing.
void run_epoch(Run& run, int epoch, EpochRecord& rec) {
  const auto t0 = std::chrono::steady_clock::now();
  const TrainConfig& cfg = run.cfg;
  rec.lr = epoch_lr(cfg, epoch);
  for (auto& g : run.opt->param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(rec.lr);
  const EpochPlan plan = plan_epoch(run, epoch);
  std::vector<size_t> seq = rank_sequence(plan, run.group, cfg.micro_batches);
  const AugmentConfig aug = cfg.augment;
  const uint64_t aug_seed = mix(static_cast<uint64_t>(cfg.seed), static_cast<uint64_t>(epoch));
  TileStream stream(run.source, seq, [aug, aug_seed](VoxelTile raw, size_t t) {
    return augment_tile(raw, aug, mix(aug_seed, t));
  }, static_cast<size_t>(cfg.data.max_resident_mb * 1048576.0), cfg.prefetch_workers, run.resident);
  run.h->impl()->ground->train(run.train_g);
  run.h->impl()->split->train(run.train_s);
  log::Progress bar("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(cfg.epochs), seq.size());
  const uint64_t drop_seed = mix(static_cast<uint64_t>(cfg.seed), 2000 + static_cast<uint64_t>(epoch));
  torch::manual_seed(drop_seed >> 1);
  double sl = 0, sg = 0, ss = 0;
  std::vector<double> counts(2, 0.0);  // tiles, voxels (all ranks)
  size_t nb = 0;
  for (size_t k = 0; k < plan.steps; ++k) {
    std::vector<Slice> slices(size_t(cfg.micro_batches));
    for (int m = 0; m < cfg.micro_batches; ++m) {
      auto [b, e] = plan.range(k, size_t(run.group.rank() * cfg.micro_batches + m));
      for (size_t i = b; i < e; ++i) {
        slices[size_t(m)].tiles.push_back(stream.next());
        counts[0] += 1;
        counts[1] += double(slices[size_t(m)].tiles.back()->num_voxels());
      }
      bar.add(e - b);
    }
    const uint64_t first_slice = uint64_t(k * plan.slices) + uint64_t(run.group.rank() * cfg.micro_batches);
    StepLoss l = train_step(run, slices, drop_seed, first_slice);
    if (!l.stepped) continue;
    sl += l.ground + l.split, sg += l.ground, ss += l.split;
    ++nb;
  }
  bar.finish();
  run.group.allreduce_sum(counts);
  average_buffers(run);
  rec.tiles = size_t(counts[0]), rec.voxels = size_t(counts[1]);
  rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  rec.tiles_per_s = rec.seconds > 0 ? double(rec.tiles) / rec.seconds : 0;
  rec.voxels_per_s = rec.seconds > 0 ? double(rec.voxels) / rec.seconds : 0;
  rec.loss = nb ? sl / double(nb) : 0;
  rec.loss_ground = nb ? sg / double(nb) : 0;
  rec.loss_split = nb ? ss / double(nb) : 0;
  if (!std::isfinite(rec.loss)) throw Error("training", "loss is not finite at epoch " + std::to_string(epoch + 1));
}

// Rank 0: validation, best/last checkpoints, log.csv, curves and the epoch's log line.
void finish_epoch(Run& run, int epoch, EpochRecord& rec) {
  Hierarchy& h = *run.h;
  CheckpointMeta& meta = h.meta();
  h.impl()->ground->eval();
  h.impl()->split->eval();
  if (!run.group.is_root()) {
    run.sum.history.push_back(rec);
    return;
  }
  double score = -rec.loss;
  if (!run.val.empty()) {
    const auto& st = meta.stages_trained;
    const bool ground_only = !run.train_s && !st.empty() && std::find(st.begin(), st.end(), "split") == st.end();
    Validation v = validate(h, run.val, run.cfg.batch_size, ground_only);
    rec.val_weighted_f1 = v.weighted_f1;
    rec.val_f1 = v.f1;
    rec.val_iou = v.iou;
    if (v.score >= 0) score = v.score;
  }
  TrainSummary& sum = run.sum;
  sum.history.push_back(rec);
  meta.epoch = epoch + 1;
  meta.created_utc = utc_now_iso();
  meta.val_weighted_f1 = rec.val_weighted_f1;
  meta.val_f1 = rec.val_f1;
  meta.val_iou = rec.val_iou;
  if (sum.best_epoch == 0 || score > sum.best_score) {
    sum.best_score = score;
    sum.best_epoch = epoch + 1;
    h.save(run.best_dir);
  }
  YAML::Node st;
  st["epoch"] = epoch + 1;
  st["best_epoch"] = sum.best_epoch;
  st["best_score"] = sum.best_score;
  st["seed"] = run.cfg.seed;
  for (const auto& r : sum.history) st["history"].push_back(record_to_yaml(r));
  YAML::Emitter em;
  em << st;
  const std::string state_text = std::string(em.c_str()) + "\n";
  h.save(run.last_dir, [&](const std::string& tmp) {
    torch::save(*run.opt, tmp + "/optimizer.pt");
    std::ofstream f(tmp + "/trainer_state.yaml");
    f << state_text;
    if (!f) throw Error(run.last_dir, "cannot write trainer state");
  });
  write_text(run.req.output + "/log.csv", csv(sum.history));
  write_curves(run.req.output + "/curves.png", sum.history);
  log_epoch(rec);
}

}  // namespace

std::vector<std::string> unblind_features(Hierarchy& h, const FeatureNorm& fresh,
                                          const std::vector<std::string>& keep_blind) {
  FeatureNorm& norm = h.meta().norm;
  std::vector<std::string> names;
  std::vector<size_t> cols;
  for (size_t j = 0; j < norm.size(); ++j) {
    auto f = std::find(fresh.names.begin(), fresh.names.end(), norm.names[j]);
    if (norm.std[j] > FeatureNorm::kConstantStd || f == fresh.names.end()) continue;
    if (std::find(keep_blind.begin(), keep_blind.end(), norm.names[j]) != keep_blind.end()) continue;
    const size_t k = size_t(f - fresh.names.begin());
    if (fresh.std[k] <= FeatureNorm::kConstantStd) continue;  // constant in the new data too
    norm.mean[j] = fresh.mean[k], norm.std[j] = fresh.std[k];
    names.push_back(norm.names[j]);
    cols.push_back(j);
  }
  h.zero_feature_inputs(cols);
  return names;
}

TrainSummary train(TrainData data, const TrainConfig& cfg, const TrainRequest& req) {
  set_model_threads(cfg.threads);
  if (data.train.empty() && data.train_stores.empty()) throw Error("training data", "no training tiles");
  if (req.output.empty()) throw Error("output", "no run folder given");
  if (cfg.batch_size % cfg.micro_batches != 0)
    throw Error("training config", "micro_batches " + std::to_string(cfg.micro_batches) + " does not divide batch_size " +
                                       std::to_string(cfg.batch_size));
  ProcessGroup single(DistSetup{});
  Run run(cfg, req, req.group ? *req.group : single);
  run.last_dir = req.output + "/last", run.best_dir = req.output + "/best";
  run.train_g = cfg.stage != "split" && cfg.freeze != "ground";
  run.train_s = cfg.stage != "ground";
  if (!run.train_g && !run.train_s) throw Error("config", "nothing to train: stage ground with freeze ground");
  run.source = data.train_stores.empty() ? TileSource::in_memory(std::move(data.train))
                                         : TileSource::open_stores(data.train_stores);
  if (run.source->size() == 0) throw Error("training data", "no training tiles");
  run.val = std::move(data.val);
  if (run.group.is_root()) fs::create_directories(req.output);
  open_model(run, data);
  setup_optimizer(run);
  setup_class_weights_and_pool(run);
  if (run.group.is_root()) write_text(req.output + "/config.yaml", config::to_yaml(cfg));
  log::info("training on " + std::to_string(run.pool.size()) + " tiles, " + std::to_string(run.h->num_parameters()) +
            " parameters, stage " + cfg.stage + (cfg.freeze == "ground" ? " (G frozen)" : "") + ", " +
            std::to_string(run.group.world_size()) + " process(es)");
  int ran = 0;
  for (int epoch = run.start_epoch; epoch < cfg.epochs; ++epoch) {
    if (cfg.stop_after > 0 && ran >= cfg.stop_after) {
      run.sum.stopped_early = true;
      break;
    }
    EpochRecord rec;
    rec.epoch = epoch + 1;
    run_epoch(run, epoch, rec);
    finish_epoch(run, epoch, rec);
    ++ran;
  }
  if (cfg.stop_after > 0 && ran >= cfg.stop_after && run.start_epoch + ran < cfg.epochs) run.sum.stopped_early = true;
  run.sum.loader_peak_bytes = run.resident->peak.load();
  return std::move(run.sum);
}

}  // namespace terraseg
