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

// ---- torch::data dataset over in-memory tiles (loaded from HDF5)
struct TileExample {
  std::shared_ptr<const VoxelTile> tile;
};

class TileDataset : public torch::data::datasets::Dataset<TileDataset, TileExample> {
 public:
  TileDataset(std::shared_ptr<const std::vector<VoxelTile>> tiles, std::vector<size_t> order, AugmentConfig aug,
              uint64_t seed, int epoch)
      : tiles_(std::move(tiles)), order_(std::move(order)), aug_(aug), seed_(seed), epoch_(epoch) {}
  TileExample get(size_t index) override {
    const size_t t = order_.at(index);
    uint64_t s = mix(mix(seed_, static_cast<uint64_t>(epoch_)), t);
    return {std::make_shared<const VoxelTile>(augment_tile((*tiles_)[t], aug_, s))};
  }
  torch::optional<size_t> size() const override { return order_.size(); }

 private:
  std::shared_ptr<const std::vector<VoxelTile>> tiles_;
  std::vector<size_t> order_;
  AugmentConfig aug_;
  uint64_t seed_;
  int epoch_;
};

std::vector<double> class_weights(const std::vector<VoxelTile>& tiles, bool ground_stage, const std::string& mode) {
  double c[2] = {0, 0};
  for (const auto& t : tiles)
    for (uint8_t l : t.labels) {
      if (ground_stage) {
        if (l == kGround) c[0] += 1;
        else if (l == kBuilding || l == kTree) c[1] += 1;
      } else {
        if (l == kBuilding) c[0] += 1;
        else if (l == kTree) c[1] += 1;
      }
    }
  std::vector<double> w{1.0, 1.0};
  if (mode == "none") return w;
  const double tot = c[0] + c[1];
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

TrainSummary train(TrainData data, const TrainConfig& cfg, const TrainRequest& req) {
  set_model_threads(cfg.threads);
  if (data.train.empty()) throw Error("training data", "no training tiles");
  if (req.output.empty()) throw Error("output", "no run folder given");
  fs::create_directories(req.output);
  const std::string last_dir = req.output + "/last", best_dir = req.output + "/best";
  const bool train_g = cfg.stage != "split" && cfg.freeze != "ground";
  const bool train_s = cfg.stage != "ground";
  if (!train_g && !train_s) throw Error("config", "nothing to train: stage ground with freeze ground");

  // Model: resumed, initialised from a checkpoint, or fresh.
  TrainSummary sum;
  int start_epoch = 0;
  std::unique_ptr<Hierarchy> h;
  YAML::Node state;
  if (req.resume) {
    if (!fs::is_regular_file(last_dir + "/trainer_state.yaml"))
      throw Error(req.output, "nothing to resume (no last/trainer_state.yaml)");
    h = std::make_unique<Hierarchy>(Hierarchy::load(last_dir));
    state = YAML::LoadFile(last_dir + "/trainer_state.yaml");
    start_epoch = state["epoch"].as<int>();
    sum.best_epoch = state["best_epoch"].as<int>();
    sum.best_score = state["best_score"].as<double>();
    for (const auto& n : state["history"]) sum.history.push_back(record_from_yaml(n));
    log::info("resuming " + req.output + " after epoch " + std::to_string(start_epoch));
  } else if (!req.init.empty()) {
    h = std::make_unique<Hierarchy>(Hierarchy::load(req.init));
    log::info("initialised from " + req.init);
  } else {
    CheckpointMeta meta;
    meta.ground_net = cfg.ground_net;
    meta.split_net = cfg.split_net;
    meta.voxel = data.voxel;
    meta.class_map = data.class_map;
    meta.norm = FeatureNorm::fit(data.train);
    for (const auto& name : cfg.blind_features) {
      auto it = std::find(meta.norm.names.begin(), meta.norm.names.end(), name);
      if (it == meta.norm.names.end())
        throw Error("training config", "blind_features names '" + name + "', which the tile store does not have");
      meta.norm.std[static_cast<size_t>(it - meta.norm.names.begin())] = 0.0f;
    }
    meta.split_input = cfg.split_input;
    meta.height_scale = cfg.height_scale;
    h = std::make_unique<Hierarchy>(std::move(meta), static_cast<uint64_t>(cfg.seed));
  }
  CheckpointMeta& meta = h->meta();
  if (std::abs(meta.voxel.voxel_size - data.voxel.voxel_size) > 1e-9)
    throw Error(req.init.empty() ? req.output : req.init,
                "checkpoint voxel size differs from the training data's (" + std::to_string(data.voxel.voxel_size) + ")");
  meta.norm.columns_in(data.train.front(), "training data");  // every model feature present
  meta.data_digest = data.digest;
  meta.git_revision = git_revision();
  meta.command = req.command;
  std::vector<std::string> stages;
  for (const auto& s : meta.stages_trained) stages.push_back(s);
  if (train_g && std::find(stages.begin(), stages.end(), "ground") == stages.end()) stages.push_back("ground");
  if (train_s && std::find(stages.begin(), stages.end(), "split") == stages.end()) stages.push_back("split");
  meta.stages_trained = stages;

  auto& G = h->impl()->ground;
  auto& S = h->impl()->split;
  std::vector<torch::Tensor> params;
  for (auto& p : G->parameters()) {
    p.set_requires_grad(train_g);
    if (train_g) params.push_back(p);
  }
  for (auto& p : S->parameters()) {
    p.set_requires_grad(train_s);
    if (train_s) params.push_back(p);
  }
  torch::optim::Adam opt(params, torch::optim::AdamOptions(cfg.lr).weight_decay(cfg.weight_decay));
  if (req.resume && fs::is_regular_file(last_dir + "/optimizer.pt")) torch::load(opt, last_dir + "/optimizer.pt");

  auto wg_v = class_weights(data.train, true, cfg.class_weighting);
  auto ws_v = class_weights(data.train, false, cfg.class_weighting);
  auto wg = torch::tensor({static_cast<float>(wg_v[0]), static_cast<float>(wg_v[1])});
  auto ws = torch::tensor({static_cast<float>(ws_v[0]), static_cast<float>(ws_v[1])});
  log::info("class weights: G ground/non-ground " + std::to_string(wg_v[0]) + "/" + std::to_string(wg_v[1]) +
            ", S building/tree " + std::to_string(ws_v[0]) + "/" + std::to_string(ws_v[1]));

  std::vector<size_t> pool;
  for (size_t i = 0; i < data.train.size(); ++i)
    if ((cfg.use_rotated_tiles || data.train[i].rotation == 0) && data.train[i].num_voxels() >= 2) pool.push_back(i);
  if (pool.empty()) throw Error("training data", "no usable training tiles");
  auto tiles = std::make_shared<const std::vector<VoxelTile>>(std::move(data.train));
  write_text(req.output + "/config.yaml", config::to_yaml(cfg));
  log::info("training on " + std::to_string(pool.size()) + " tiles, " + std::to_string(h->num_parameters()) +
            " parameters, stage " + cfg.stage + (cfg.freeze == "ground" ? " (G frozen)" : ""));

  int ran = 0;
  for (int epoch = start_epoch; epoch < cfg.epochs; ++epoch) {
    if (cfg.stop_after > 0 && ran >= cfg.stop_after) {
      sum.stopped_early = true;
      break;
    }
    const auto t0 = std::chrono::steady_clock::now();
    EpochRecord rec;
    rec.epoch = epoch + 1;
    double lr = cfg.lr;
    if (cfg.lr_schedule == "cosine")
      lr = cfg.lr * (0.05 + 0.95 * 0.5 * (1.0 + std::cos(M_PI * double(epoch) / double(cfg.epochs))));
    for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
    rec.lr = lr;
    std::vector<size_t> order = pool;
    std::mt19937_64 rng(mix(static_cast<uint64_t>(cfg.seed), 1000 + static_cast<uint64_t>(epoch)));
    std::shuffle(order.begin(), order.end(), rng);
    if (cfg.max_tiles_per_epoch > 0 && order.size() > size_t(cfg.max_tiles_per_epoch))
      order.resize(size_t(cfg.max_tiles_per_epoch));
    torch::manual_seed(mix(static_cast<uint64_t>(cfg.seed), 2000 + static_cast<uint64_t>(epoch)) >> 1);
    G->train(train_g);
    S->train(train_s);
    const size_t n_order = order.size();
    auto loader = torch::data::make_data_loader(
        TileDataset(tiles, std::move(order), cfg.augment, static_cast<uint64_t>(cfg.seed), epoch),
        torch::data::samplers::SequentialSampler(n_order),
        torch::data::DataLoaderOptions().batch_size(size_t(cfg.batch_size)).workers(size_t(cfg.prefetch_workers))
            .enforce_ordering(true));
    log::Progress bar("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(cfg.epochs), n_order);
    double sl = 0, sg = 0, ss = 0;
    size_t nb = 0;
    for (auto& batch : *loader) {
      std::vector<const VoxelTile*> ptrs;
      for (const auto& ex : batch) ptrs.push_back(ex.tile.get());
      net::Batch b = net::make_batch(ptrs, meta);
      rec.tiles += ptrs.size();
      rec.voxels += static_cast<size_t>(b.feats.size(0));
      bar.add(ptrs.size());
      if (b.feats.size(0) < 2) continue;
      torch::Tensor loss = torch::zeros({});
      double lgv = 0, lsv = 0;
      if (train_g) {
        auto tg = net::ground_target(b.label);
        if ((tg != net::kIgnoreIndex).any().item<bool>()) {
          auto lg = F::cross_entropy(G->forward(b), tg,
                                     F::CrossEntropyFuncOptions().weight(wg).ignore_index(net::kIgnoreIndex));
          loss = loss + lg;
          lgv = lg.item<double>();
        }
      }
      if (train_s) {
        torch::Tensor logits, ts;
        if (meta.split_input == "all") {
          logits = S->forward(b);
          ts = net::split_target(b.label);
        } else {
          std::vector<std::vector<uint8_t>> masks;
          for (const auto* t : ptrs) {
            std::vector<uint8_t> m(t->num_voxels(), 1);
            for (size_t i = 0; i < t->labels.size(); ++i) m[i] = t->labels[i] != kGround;
            masks.push_back(std::move(m));
          }
          net::Batch bs = net::make_batch(ptrs, meta, &masks);
          if (bs.feats.size(0) >= 2) {
            logits = S->forward(bs);
            ts = net::split_target(bs.label);
          }
        }
        if (logits.defined() && (ts != net::kIgnoreIndex).any().item<bool>()) {
          auto ls = F::cross_entropy(logits, ts, F::CrossEntropyFuncOptions().weight(ws).ignore_index(net::kIgnoreIndex));
          loss = loss + ls;
          lsv = ls.item<double>();
        }
      }
      if (!loss.requires_grad()) continue;
      opt.zero_grad();
      loss.backward();
      opt.step();
      sl += loss.item<double>();
      sg += lgv;
      ss += lsv;
      ++nb;
    }
    bar.finish();
    rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rec.tiles_per_s = rec.seconds > 0 ? double(rec.tiles) / rec.seconds : 0;
    rec.voxels_per_s = rec.seconds > 0 ? double(rec.voxels) / rec.seconds : 0;
    rec.loss = nb ? sl / double(nb) : 0;
    rec.loss_ground = nb ? sg / double(nb) : 0;
    rec.loss_split = nb ? ss / double(nb) : 0;
    if (!std::isfinite(rec.loss)) throw Error("training", "loss is not finite at epoch " + std::to_string(epoch + 1));

    G->eval();
    S->eval();
    double score = -rec.loss;
    if (!data.val.empty()) {
      Validation v = validate(*h, data.val, cfg.batch_size, !train_s && !meta.stages_trained.empty() &&
                                                                std::find(meta.stages_trained.begin(),
                                                                          meta.stages_trained.end(), "split") ==
                                                                    meta.stages_trained.end());
      rec.val_weighted_f1 = v.weighted_f1;
      rec.val_f1 = v.f1;
      rec.val_iou = v.iou;
      if (v.score >= 0) score = v.score;
    }
    sum.history.push_back(rec);
    meta.epoch = epoch + 1;
    meta.created_utc = utc_now_iso();
    meta.val_weighted_f1 = rec.val_weighted_f1;
    meta.val_f1 = rec.val_f1;
    meta.val_iou = rec.val_iou;
    if (sum.best_epoch == 0 || score > sum.best_score) {
      sum.best_score = score;
      sum.best_epoch = epoch + 1;
      h->save(best_dir);
    }
    YAML::Node st;
    st["epoch"] = epoch + 1;
    st["best_epoch"] = sum.best_epoch;
    st["best_score"] = sum.best_score;
    st["seed"] = cfg.seed;
    for (const auto& r : sum.history) st["history"].push_back(record_to_yaml(r));
    YAML::Emitter em;
    em << st;
    const std::string state_text = std::string(em.c_str()) + "\n";
    h->save(last_dir, [&](const std::string& tmp) {
      torch::save(opt, tmp + "/optimizer.pt");
      std::ofstream f(tmp + "/trainer_state.yaml");
      f << state_text;
      if (!f) throw Error(last_dir, "cannot write trainer state");
    });
    write_text(req.output + "/log.csv", csv(sum.history));
    write_curves(req.output + "/curves.png", sum.history);
    std::ostringstream msg;
    msg.precision(4);
    msg << "epoch " << epoch + 1 << ": loss " << rec.loss << " (G " << rec.loss_ground << ", S " << rec.loss_split
        << ")";
    if (rec.val_weighted_f1 >= 0) {
      msg << ", val wF1 " << rec.val_weighted_f1 << " F1 g/b/t";
      for (double f : rec.val_f1) msg << " " << f;
    }
    msg << ", " << rec.seconds << " s, " << static_cast<long long>(rec.voxels_per_s) << " voxels/s";
    log::info(msg.str());
    ++ran;
  }
  if (cfg.stop_after > 0 && ran >= cfg.stop_after && start_epoch + ran < cfg.epochs) sum.stopped_early = true;
  return sum;
}

}  // namespace terraseg
