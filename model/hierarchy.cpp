// Torch side of the model: modules (net.hpp), batch building, Hierarchy.
#include "model/hierarchy.hpp"

#include <algorithm>
#include <filesystem>
#include <thread>

#include "data/core/error.hpp"
#include "model/net.hpp"

namespace F = torch::nn::functional;
namespace fs = std::filesystem;

namespace terraseg {
namespace net {

// ---------------------------------------------------------------- modules
NormImpl::NormImpl(const std::string& kind, int channels, int dim) {
  if (kind == "batch") {
    if (dim == 1) bn1 = register_module("bn", torch::nn::BatchNorm1d(channels));
    if (dim == 2) bn2 = register_module("bn", torch::nn::BatchNorm2d(channels));
    if (dim == 3) bn3 = register_module("bn", torch::nn::BatchNorm3d(channels));
  } else if (kind == "group") {
    int g = std::min(8, channels);
    while (channels % g) --g;
    gn = register_module("gn", torch::nn::GroupNorm(torch::nn::GroupNormOptions(g, channels)));
  }
}

torch::Tensor NormImpl::forward(const torch::Tensor& x) {
  if (bn1) return bn1(x);
  if (bn2) return bn2(x);
  if (bn3) return bn3(x);
  if (gn) return gn(x);
  return x;
}

ConvBlockImpl::ConvBlockImpl(int d, int in, int out, const std::string& norm) : dim(d) {
  bool bias = norm == "none";
  if (dim == 2) {
    c2a = register_module("ca", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).padding(1).bias(bias)));
    c2b = register_module("cb", torch::nn::Conv2d(torch::nn::Conv2dOptions(out, out, 3).padding(1).bias(bias)));
  } else {
    c3a = register_module("ca", torch::nn::Conv3d(torch::nn::Conv3dOptions(in, out, 3).padding(1).bias(bias)));
    c3b = register_module("cb", torch::nn::Conv3d(torch::nn::Conv3dOptions(out, out, 3).padding(1).bias(bias)));
  }
  na = register_module("na", Norm(norm, out, dim));
  nb = register_module("nb", Norm(norm, out, dim));
}

torch::Tensor ConvBlockImpl::forward(torch::Tensor x) {
  x = torch::relu(na(dim == 2 ? c2a(x) : c3a(x)));
  return torch::relu(nb(dim == 2 ? c2b(x) : c3b(x)));
}

UNetImpl::UNetImpl(int d, int in, int base, int dep, const std::string& norm, double drop)
    : dim(d), depth(dep), dropout(drop) {
  auto ch = [&](int i) { return base << std::min(i, 3); };
  for (int i = 0; i <= depth; ++i)
    enc.push_back(register_module("enc" + std::to_string(i), ConvBlock(dim, i == 0 ? in : ch(i - 1), ch(i), norm)));
  for (int i = 0; i < depth; ++i) {
    if (dim == 2)
      up2.push_back(register_module("up" + std::to_string(i),
                                    torch::nn::ConvTranspose2d(torch::nn::ConvTranspose2dOptions(ch(i + 1), ch(i), 2).stride(2))));
    else
      up3.push_back(register_module("up" + std::to_string(i),
                                    torch::nn::ConvTranspose3d(torch::nn::ConvTranspose3dOptions(ch(i + 1), ch(i), 2).stride(2))));
    dec.push_back(register_module("dec" + std::to_string(i), ConvBlock(dim, 2 * ch(i), ch(i), norm)));
  }
}

torch::Tensor UNetImpl::forward(torch::Tensor x) {
  const int64_t m = int64_t(1) << depth;
  std::vector<int64_t> size, pad;
  for (int k = x.dim() - 1; k >= 2; --k) {  // last dim first, as F::pad wants
    int64_t s = x.size(k);
    size.insert(size.begin(), s);
    pad.push_back(0);
    pad.push_back((m - s % m) % m);
  }
  x = F::pad(x, F::PadFuncOptions(pad));
  std::vector<torch::Tensor> skips;
  for (int i = 0; i < depth; ++i) {
    x = enc[static_cast<size_t>(i)](x);
    skips.push_back(x);
    x = dim == 2 ? torch::max_pool2d(x, 2) : torch::max_pool3d(x, 2);
  }
  x = enc[static_cast<size_t>(depth)](x);
  if (dropout > 0) x = torch::dropout(x, dropout, is_training());
  for (int i = depth - 1; i >= 0; --i) {
    x = dim == 2 ? up2[static_cast<size_t>(i)](x) : up3[static_cast<size_t>(i)](x);
    x = dec[static_cast<size_t>(i)](torch::cat({x, skips[static_cast<size_t>(i)]}, 1));
  }
  for (size_t k = 0; k < size.size(); ++k) x = x.narrow(static_cast<int64_t>(k) + 2, 0, size[k]);
  return x;
}

SegNetImpl::SegNetImpl(const NetConfig& c, int in_feat, int tz, int num_classes)
    : cfg(c), in_features(in_feat), tile_z(tz) {
  const int base = cfg.base_channels;
  if (cfg.arch == "pillar2d") {
    const int P = cfg.point_channels;
    nzb = (tile_z + cfg.z_bin - 1) / cfg.z_bin;
    p1 = register_module("p1", torch::nn::Linear(torch::nn::LinearOptions(in_features, P).bias(cfg.norm == "none")));
    pn1 = register_module("pn1", Norm(cfg.norm, P, 1));
    p2 = register_module("p2", torch::nn::Linear(torch::nn::LinearOptions(P, P).bias(cfg.norm == "none")));
    pn2 = register_module("pn2", Norm(cfg.norm, P, 1));
    zproj = register_module("zproj", torch::nn::Linear(P, cfg.z_embed));
    stem = register_module("stem", torch::nn::Conv2d(torch::nn::Conv2dOptions(nzb * (cfg.z_embed + 1) + P, base, 1)
                                                          .bias(cfg.norm == "none")));
    stem_norm = register_module("stem_norm", Norm(cfg.norm, base, 2));
    unet = register_module("unet", UNet(2, base, base, cfg.depth, cfg.norm, cfg.dropout));
    if (cfg.z_out > 0) zout = register_module("zout", torch::nn::Conv2d(torch::nn::Conv2dOptions(base, nzb * cfg.z_out, 1)));
    h1 = register_module("h1", torch::nn::Linear(P + base + 1 + cfg.z_out, cfg.head_channels));
  } else if (cfg.arch == "unet3d") {
    zc = std::min(cfg.unet3d_z_max, tile_z);
    unet = register_module("unet", UNet(3, in_features + 1, base, cfg.depth, cfg.norm, cfg.dropout));
    h1 = register_module("h1", torch::nn::Linear(in_features + base, cfg.head_channels));
  } else {
    throw Error("model", "unknown architecture '" + cfg.arch + "'");
  }
  hdrop = register_module("hdrop", torch::nn::Dropout(cfg.dropout));
  h2 = register_module("h2", torch::nn::Linear(cfg.head_channels, num_classes));
}

torch::Tensor SegNetImpl::forward(const Batch& b) {
  const int64_t N = b.feats.size(0);
  const int64_t ncol = b.B * b.nx * b.ny;
  const int base = cfg.base_channels;
  auto ones = torch::ones({N, 1});
  torch::Tensor hin;
  if (cfg.arch == "pillar2d") {
    const int64_t P = cfg.point_channels, E = cfg.z_embed;
    auto h = torch::relu(pn1(p1(b.feats)));
    h = torch::relu(pn2(p2(h)));
    auto e = zproj(h);
    auto zb = torch::div(b.z, cfg.z_bin, "floor").clamp_max(nzb - 1);
    auto cells = b.col * nzb + zb;
    auto grid = torch::zeros({ncol * nzb, E + 1}).index_add(0, cells, torch::cat({e, ones}, 1));
    auto cnt = grid.narrow(1, E, 1);
    auto zf = torch::cat({grid.narrow(1, 0, E) / cnt.clamp_min(1.0), torch::log1p(cnt)}, 1).view({ncol, nzb * (E + 1)});
    auto colsum = torch::zeros({ncol, P}).index_add(0, b.col, h);
    auto colcnt = torch::zeros({ncol, 1}).index_add(0, b.col, ones);
    auto bev = torch::cat({zf, colsum / colcnt.clamp_min(1.0)}, 1)
                   .view({b.B, b.nx, b.ny, -1})
                   .permute({0, 3, 1, 2})
                   .contiguous();
    auto u = unet(torch::relu(stem_norm(stem(bev))));
    auto g = u.permute({0, 2, 3, 1}).reshape({ncol, base}).index_select(0, b.col);
    hin = torch::cat({h, g, b.feats.narrow(1, in_features - 1, 1)}, 1);
    if (cfg.z_out > 0) {
      auto zo = zout(u).permute({0, 2, 3, 1}).reshape({ncol * nzb, cfg.z_out}).index_select(0, cells);
      hin = torch::cat({hin, zo}, 1);
    }
  } else {
    const int64_t C = in_features;
    auto cells = b.col * zc + b.z.clamp_max(zc - 1);
    auto grid = torch::zeros({ncol * zc, C + 1}).index_add(0, cells, torch::cat({b.feats, ones}, 1));
    auto cnt = grid.narrow(1, C, 1);
    auto dense = torch::cat({grid.narrow(1, 0, C) / cnt.clamp_min(1.0), cnt.clamp_max(1.0)}, 1)
                     .view({b.B, b.nx, b.ny, zc, C + 1})
                     .permute({0, 4, 3, 1, 2})
                     .contiguous();
    auto u = unet(dense);  // [B, base, zc, nx, ny]
    auto g = u.permute({0, 3, 4, 2, 1}).reshape({ncol * zc, base}).index_select(0, cells);
    hin = torch::cat({b.feats, g}, 1);
  }
  return h2(hdrop(torch::relu(h1(hin))));
}

void SegNetImpl::zero_feature_inputs(const std::vector<int64_t>& cols) {
  if (cols.empty()) return;
  torch::NoGradGuard no_grad;
  auto idx = torch::tensor(cols, torch::kLong);
  if (cfg.arch == "pillar2d") {
    p1->weight.index_fill_(1, idx, 0.0);
  } else {
    unet->enc.front()->c3a->weight.index_fill_(1, idx, 0.0);
    h1->weight.index_fill_(1, idx, 0.0);
  }
}

// ---------------------------------------------------------------- batches
Batch make_batch(const std::vector<const VoxelTile*>& tiles, const CheckpointMeta& meta,
                 const std::vector<std::vector<uint8_t>>* masks) {
  Batch b;
  if (tiles.empty()) throw Error("model", "empty batch");
  b.B = static_cast<int64_t>(tiles.size());
  b.nx = tiles[0]->nx;
  b.ny = tiles[0]->ny;
  const size_t C = meta.norm.size();
  const int tile_z = meta.voxel.tile_z;
  size_t total = 0;
  for (const auto* t : tiles) total += t->num_voxels();
  std::vector<float> feats;
  feats.reserve(total * (C + 1));
  std::vector<int64_t> col, zz, lab;
  col.reserve(total);
  zz.reserve(total);
  lab.reserve(total);
  for (size_t ti = 0; ti < tiles.size(); ++ti) {
    const VoxelTile& t = *tiles[ti];
    std::string where = "tile (" + std::to_string(t.tile_ix) + ", " + std::to_string(t.tile_iy) + ")";
    if (t.nx != b.nx || t.ny != b.ny) throw Error(where, "tiles of one batch must have the same nx, ny");
    if (t.nx <= 0 || t.ny <= 0) throw Error(where, "tile has no extent");
    if (std::none_of(meta.voxel_scales.begin(), meta.voxel_scales.end(), [&](double s) {
          return std::abs(t.voxel_size - s * meta.voxel.voxel_size) <= 1e-6 * s * meta.voxel.voxel_size;
        }))
      throw Error(where, "voxel size " + std::to_string(t.voxel_size) + " differs from the model's " +
                             std::to_string(meta.voxel.voxel_size));
    if (!t.labels.empty() && t.labels.size() != t.num_voxels()) throw Error(where, "labels do not match voxels");
    const std::vector<uint8_t>* mask = masks ? &(*masks)[ti] : nullptr;
    if (mask && !mask->empty() && mask->size() != t.num_voxels()) throw Error(where, "mask does not match voxels");
    std::vector<float> nf = meta.norm.apply(t, where);
    b.offsets.push_back(static_cast<int64_t>(col.size()));
    std::vector<int64_t> ids;
    for (size_t i = 0; i < t.num_voxels(); ++i) {
      if (mask && !mask->empty() && !(*mask)[i]) continue;
      const auto& c = t.coords[i];
      if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= t.nx || c[1] >= t.ny)
        throw Error(where, "voxel coordinate outside the tile");
      feats.insert(feats.end(), nf.begin() + static_cast<std::ptrdiff_t>(i * C),
                   nf.begin() + static_cast<std::ptrdiff_t>((i + 1) * C));
      feats.push_back(static_cast<float>(c[2] * t.voxel_size / meta.height_scale));
      col.push_back(static_cast<int64_t>(ti) * b.nx * b.ny + int64_t(c[0]) * b.ny + c[1]);
      zz.push_back(std::min<int64_t>(c[2], tile_z - 1));
      lab.push_back(t.labels.empty() ? static_cast<uint8_t>(kIgnore) : t.labels[i]);
      ids.push_back(static_cast<int64_t>(i));
    }
    b.voxel_ids.push_back(std::move(ids));
  }
  b.offsets.push_back(static_cast<int64_t>(col.size()));
  const int64_t N = static_cast<int64_t>(col.size());
  b.feats = torch::from_blob(feats.data(), {N, static_cast<int64_t>(C + 1)}, torch::kFloat32).clone();
  b.col = torch::from_blob(col.data(), {N}, torch::kInt64).clone();
  b.z = torch::from_blob(zz.data(), {N}, torch::kInt64).clone();
  b.label = torch::from_blob(lab.data(), {N}, torch::kInt64).clone();
  return b;
}

torch::Tensor ground_target(const torch::Tensor& label) {
  auto t = torch::full_like(label, kIgnoreIndex);
  t.masked_fill_(label == kGround, 0);
  t.masked_fill_((label == kBuilding).logical_or(label == kTree), 1);
  return t;
}

torch::Tensor split_target(const torch::Tensor& label) {
  auto t = torch::full_like(label, kIgnoreIndex);
  t.masked_fill_(label == kBuilding, 0);
  t.masked_fill_(label == kTree, 1);
  return t;
}

}  // namespace net

// ---------------------------------------------------------------- Hierarchy
Hierarchy::Hierarchy(CheckpointMeta meta, uint64_t seed) : impl_(std::make_shared<net::HierarchyImpl>()) {
  if (meta.norm.size() == 0) throw Error("model", "the feature list is empty");
  torch::manual_seed(seed);
  const int in = static_cast<int>(meta.norm.size()) + 1;
  impl_->ground = net::SegNet(meta.ground_net, in, meta.voxel.tile_z);
  impl_->split = net::SegNet(meta.split_net, in, meta.voxel.tile_z);
  impl_->ground->eval();  // inference mode; the trainer switches to train() itself
  impl_->split->eval();
  impl_->meta = std::move(meta);
}

Hierarchy Hierarchy::load(const std::string& dir) {
  if (!fs::is_directory(dir)) throw Error(dir, "checkpoint folder not found");
  Hierarchy h(read_meta(dir + "/model.yaml"));
  for (const char* name : {"ground", "split"}) {
    std::string p = dir + "/" + name + ".pt";
    if (!fs::is_regular_file(p)) throw Error(p, "checkpoint weights not found");
    try {
      if (std::string(name) == "ground")
        torch::load(h.impl_->ground, p);
      else
        torch::load(h.impl_->split, p);
    } catch (const c10::Error& e) {
      throw Error(p, "cannot read weights (does model.yaml match them?)");
    }
  }
  h.impl_->ground->eval();
  h.impl_->split->eval();
  return h;
}

void Hierarchy::save(const std::string& dir) const { save(dir, nullptr); }

void Hierarchy::save(const std::string& dir, const std::function<void(const std::string&)>& extra) const {
  write_folder_atomically(dir, [&](const std::string& tmp) {
    write_meta(impl_->meta, tmp + "/model.yaml");
    try {
      torch::save(impl_->ground, tmp + "/ground.pt");
      torch::save(impl_->split, tmp + "/split.pt");
    } catch (const c10::Error& e) {
      throw Error(dir, "cannot write weights");
    }
    if (extra) extra(tmp);
  });
}

const CheckpointMeta& Hierarchy::meta() const { return impl_->meta; }
CheckpointMeta& Hierarchy::meta() { return impl_->meta; }

size_t Hierarchy::num_parameters() const {
  size_t n = 0;
  for (const auto& p : impl_->ground->parameters()) n += static_cast<size_t>(p.numel());
  for (const auto& p : impl_->split->parameters()) n += static_cast<size_t>(p.numel());
  return n;
}

void Hierarchy::zero_feature_inputs(const std::vector<size_t>& features) {
  std::vector<int64_t> cols;
  for (size_t j : features) {
    if (j >= impl_->meta.norm.size()) throw Error("model", "feature index " + std::to_string(j) + " out of range");
    cols.push_back(static_cast<int64_t>(j));
  }
  impl_->ground->zero_feature_inputs(cols);
  impl_->split->zero_feature_inputs(cols);
}

TilePrediction Hierarchy::predict(const VoxelTile& tile) const {
  if (tile.num_voxels() == 0) return {};
  return predict(std::vector<const VoxelTile*>{&tile}).front();
}

namespace {
// The batch with its x/y grid mapped by symmetry k of the square (bit 0 mirror x,
// bit 1 mirror y, bit 2 swap x and y). Voxel features are orientation-free
// (heights, counts, covariance eigen-features, colour), so only the columns move.
net::Batch grid_symmetry(const net::Batch& b, int k) {
  net::Batch t;  // only what SegNet::forward reads (no per-tile bookkeeping copies)
  t.B = b.B, t.nx = b.nx, t.ny = b.ny;
  t.feats = b.feats, t.z = b.z, t.label = b.label;
  const int64_t plane = b.nx * b.ny;
  auto bi = torch::div(b.col, plane, "floor");
  auto r = b.col - bi * plane;
  auto x = torch::div(r, b.ny, "floor");
  auto y = r - x * b.ny;
  if (k & 1) x = (b.nx - 1) - x;
  if (k & 2) y = (b.ny - 1) - y;
  if (k & 4) std::swap(x, y);
  t.col = bi * plane + x * b.ny + y;
  return t;
}

// Mean softmax of `net` over the symmetries `ks` of batch b.
torch::Tensor mean_softmax(net::SegNet& net, const net::Batch& b, const std::vector<int>& ks) {
  torch::Tensor acc;
  for (int k : ks) {
    auto p = torch::softmax(k == 0 ? net->forward(b) : net->forward(grid_symmetry(b, k)), 1);
    acc = acc.defined() ? acc + p : p;
  }
  return ks.size() > 1 ? (acc / static_cast<double>(ks.size())).contiguous() : acc.contiguous();
}
}  // namespace

std::vector<TilePrediction> Hierarchy::predict(const std::vector<const VoxelTile*>& tiles, int tta,
                                               double voxel_scale) const {
  if (tta < 1 || tta > 8) throw Error("model", "test-time augmentation count must be 1 to 8, got " + std::to_string(tta));
  std::vector<TilePrediction> out(tiles.size());
  std::vector<const VoxelTile*> nonempty;
  std::vector<size_t> where;
  for (size_t i = 0; i < tiles.size(); ++i)
    if (tiles[i]->num_voxels() > 0) {
      nonempty.push_back(tiles[i]);
      where.push_back(i);
    }
  if (nonempty.empty()) return out;
  torch::NoGradGuard no_grad;
  CheckpointMeta scaled;
  if (voxel_scale != 1.0) {
    if (!(voxel_scale > 0)) throw Error("model", "voxel scale must be > 0");
    scaled = impl_->meta;
    scaled.voxel.voxel_size *= voxel_scale;
  }
  const auto& meta = voxel_scale != 1.0 ? scaled : impl_->meta;
  net::Batch b = net::make_batch(nonempty, meta);
  const int64_t N = b.feats.size(0);
  std::vector<int> ks;
  for (int k = 0; k < tta; ++k)
    if (!(k & 4) || b.nx == b.ny) ks.push_back(k);
  auto pg = mean_softmax(impl_->ground, b, ks);
  torch::Tensor ps;
  if (meta.split_input == "all") {
    ps = mean_softmax(impl_->split, b, ks);
  } else {
    ps = torch::full({N, 2}, 0.5f);
    auto ng = (pg.select(1, 1) > pg.select(1, 0)).to(torch::kUInt8).contiguous();
    const uint8_t* ngp = ng.data_ptr<uint8_t>();
    std::vector<std::vector<uint8_t>> masks(nonempty.size());
    std::vector<int64_t> gidx;
    for (size_t t = 0; t < nonempty.size(); ++t) {
      masks[t].assign(ngp + b.offsets[t], ngp + b.offsets[t + 1]);
      for (int64_t i = b.offsets[t]; i < b.offsets[t + 1]; ++i)
        if (ngp[i]) gidx.push_back(i);
    }
    if (!gidx.empty()) {
      net::Batch bs = net::make_batch(nonempty, meta, &masks);
      auto sub = mean_softmax(impl_->split, bs, ks);
      auto idx = torch::from_blob(gidx.data(), {static_cast<int64_t>(gidx.size())}, torch::kInt64).clone();
      ps.index_copy_(0, idx, sub);
    }
  }
  const float* g = pg.data_ptr<float>();
  const float* s = ps.data_ptr<float>();
  for (size_t t = 0; t < nonempty.size(); ++t) {
    TilePrediction& p = out[where[t]];
    const int64_t n = b.offsets[t + 1] - b.offsets[t];
    p.labels.resize(static_cast<size_t>(n));
    p.probs.resize(static_cast<size_t>(n) * 3);
    for (int64_t i = 0; i < n; ++i) {
      const int64_t k = b.offsets[t] + i;
      const float g0 = g[2 * k], g1 = g[2 * k + 1], s0 = s[2 * k], s1 = s[2 * k + 1];
      p.probs[static_cast<size_t>(3 * i)] = g0;
      p.probs[static_cast<size_t>(3 * i + 1)] = g1 * s0;
      p.probs[static_cast<size_t>(3 * i + 2)] = g1 * s1;
      p.labels[static_cast<size_t>(i)] = g0 >= g1 ? kGround : (s0 >= s1 ? kBuilding : kTree);
    }
  }
  return out;
}

void set_model_threads(int n) {
  if (n <= 0) n = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  torch::set_num_threads(n);
}

}  // namespace terraseg
