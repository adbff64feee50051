#include "infer/tile_planner.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "data/core/error.hpp"
#include "data/tiles/voxel.hpp"

namespace terraseg {

void TileBucketer::owner(double x, double y, int& ix, int& iy) const {
  ix = static_cast<int>(std::floor((x - plan_.grid_origin.x()) / plan_.tile_size));
  iy = static_cast<int>(std::floor((y - plan_.grid_origin.y()) / plan_.tile_size));
  ix = std::clamp(ix, wx0_, wx1_);
  iy = std::clamp(iy, wy0_, wy1_);
}

TileWindow tiles_covering(const Tiling& t, const Eigen::Vector2d& min_m, const Eigen::Vector2d& max_m) {
  TileWindow w;
  t.tile_of(min_m.x(), min_m.y(), w.ix0, w.iy0);
  t.tile_of(max_m.x(), max_m.y(), w.ix1, w.iy1);
  w.ix0 = std::clamp(w.ix0, 0, t.nx_tiles - 1);
  w.iy0 = std::clamp(w.iy0, 0, t.ny_tiles - 1);
  w.ix1 = std::clamp(w.ix1, w.ix0, t.nx_tiles - 1);
  w.iy1 = std::clamp(w.iy1, w.iy0, t.ny_tiles - 1);
  return w;
}

void TileWindow::extent(const Tiling& t, Eigen::Vector2d& lo, Eigen::Vector2d& hi) const {
  lo = t.core_min(ix0, iy0) - Eigen::Vector2d(t.halo, t.halo);
  hi = t.core_min(ix1, iy1) + Eigen::Vector2d(t.tile_size + t.halo, t.tile_size + t.halo);
}

void TileBucketer::set_window(const TileWindow& w) {
  if (w.ix0 < 0 || w.iy0 < 0 || w.ix1 >= plan_.nx_tiles || w.iy1 >= plan_.ny_tiles || w.ix0 > w.ix1 ||
      w.iy0 > w.iy1)
    throw Error("tile bucketer", "window outside the tiling");
  wx0_ = w.ix0;
  wy0_ = w.iy0;
  wx1_ = w.ix1;
  wy1_ = w.iy1;
}

size_t TileBatch::num_core() const {
  size_t n = 0;
  for (uint8_t c : core) n += c;
  return n;
}

TileBucketer::TileBucketer(Tiling plan, double z_ref, std::string temp_dir, bool keep_rgb, size_t buffer_bytes)
    : plan_(plan), dir_(std::move(temp_dir)), keep_rgb_(keep_rgb), z_ref_(z_ref) {
  if (plan_.nx_tiles <= 0 || plan_.ny_tiles <= 0) throw Error("tile bucketer", "empty tiling");
  budget_records_ = std::max<size_t>(1024, buffer_bytes / sizeof(Record));
  const size_t n = plan_.num_tiles();
  buf_.resize(n);
  records_.assign(n, 0);
  owned_.assign(n, 0);
  created_.assign(n, 0);
  wx1_ = plan_.nx_tiles - 1;
  wy1_ = plan_.ny_tiles - 1;
}

TileBucketer::~TileBucketer() {
  for (size_t id = 0; id < created_.size(); ++id)
    if (created_[id]) std::remove(path(static_cast<int>(id)).c_str());
}

std::string TileBucketer::path(int id) const { return dir_ + "/tile_" + std::to_string(id) + ".bin"; }

void TileBucketer::add(const PointCloud& c, uint64_t first_index, bool context) {
  if (finished_) throw Error("tile bucketer", "add() after finish()");
  if (c.empty()) return;
  const bool rgb = keep_rgb_ && c.has_rgb();
  const bool returns = c.number_of_returns.size() == c.size() && c.return_number.size() == c.size();
  const double t = plan_.tile_size, h = plan_.halo;
  for (size_t i = 0; i < c.size(); ++i) {
    const double x = c.origin.x() + c.xyz[i].x(), y = c.origin.y() + c.xyz[i].y();
    const double z = c.origin.z() + c.xyz[i].z();
    int own[2];
    owner(x, y, own[0], own[1]);
    Record r{};  // zeroed: no colour, no return information, zero padding
    r.index = context ? kContextIndex : first_index + i;
    r.z = static_cast<float>(z - z_ref_);
    if (returns) r.ret = return_bits(c.return_number[i], c.number_of_returns[i]);
    if (rgb) {
      r.r = c.rgb[i][0];
      r.g = c.rgb[i][1];
      r.b = c.rgb[i][2];
    }
    // Tiles whose extended square [core_min - h, core_min + t + h) contains the point.
    const double fx = (x - plan_.grid_origin.x()) / t, fy = (y - plan_.grid_origin.y()) / t;
    int x0 = static_cast<int>(std::floor(fx - h / t)), x1 = static_cast<int>(std::floor(fx + h / t));
    int y0 = static_cast<int>(std::floor(fy - h / t)), y1 = static_cast<int>(std::floor(fy + h / t));
    x0 = std::max(x0, wx0_);
    y0 = std::max(y0, wy0_);
    x1 = std::min(x1, wx1_);
    y1 = std::min(y1, wy1_);
    if (context) {
      own[0] = own[1] = -1;  // owned by no tile here
    } else {  // the owner is always included (clamping puts out-of-grid points there)
      x0 = std::min(x0, own[0]);
      y0 = std::min(y0, own[1]);
      x1 = std::max(x1, own[0]);
      y1 = std::max(y1, own[1]);
    }
    for (int ty = y0; ty <= y1; ++ty)
      for (int tx = x0; tx <= x1; ++tx) {
        const Eigen::Vector2d cm = plan_.core_min(tx, ty);
        r.x = static_cast<float>(x - cm.x());
        r.y = static_cast<float>(y - cm.y());
        r.core = (tx == own[0] && ty == own[1]) ? 1 : 0;
        const size_t id = this->id(tx, ty);
        buf_[id].push_back(r);
        ++records_[id];
        owned_[id] += r.core;
        context_records_ += context;
        ++buffered_;
      }
    if (buffered_ >= budget_records_) flush_all();
  }
}

void TileBucketer::flush_all() {
  for (size_t id = 0; id < buf_.size(); ++id) {
    auto& b = buf_[id];
    if (b.empty()) continue;
    const std::string p = path(static_cast<int>(id));
    FILE* f = std::fopen(p.c_str(), created_[id] ? "ab" : "wb");
    if (!f) throw Error(p, "cannot open temporary tile file for writing");
    created_[id] = 1;
    const size_t w = std::fwrite(b.data(), sizeof(Record), b.size(), f);
    const bool ok = std::fclose(f) == 0 && w == b.size();
    if (!ok) throw Error(p, "cannot write temporary tile file (disk full?)");
    bytes_written_ += b.size() * sizeof(Record);
    b.clear();
    b.shrink_to_fit();
  }
  buffered_ = 0;
}

void TileBucketer::finish() {
  flush_all();
  finished_ = true;
}

uint64_t TileBucketer::total_owned() const {
  uint64_t n = 0;
  for (auto o : owned_) n += o;
  return n;
}

TileBatch TileBucketer::load(int ix, int iy) const {
  if (!finished_) throw Error("tile bucketer", "load() before finish()");
  const size_t id = this->id(ix, iy);
  TileBatch tp;
  tp.ix = ix;
  tp.iy = iy;
  const Eigen::Vector2d cm = plan_.core_min(ix, iy);
  tp.cloud.origin = Eigen::Vector3d(cm.x(), cm.y(), z_ref_);
  tp.cloud.crs.horizontal_units = tp.cloud.crs.vertical_units = LinearUnit::metre;
  const size_t n = records_[id];
  if (n == 0) return tp;
  std::vector<Record> recs(n);
  const std::string p = path(static_cast<int>(id));
  FILE* f = std::fopen(p.c_str(), "rb");
  if (!f) throw Error(p, "cannot open temporary tile file");
  const size_t got = std::fread(recs.data(), sizeof(Record), n, f);
  std::fclose(f);
  if (got != n) throw Error(p, "temporary tile file is truncated");
  tp.cloud.xyz.resize(n);
  if (keep_rgb_) tp.cloud.rgb.resize(n);
  tp.index.resize(n);
  tp.core.resize(n);
  tp.ret.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const Record& r = recs[i];
    tp.cloud.xyz[i] = Eigen::Vector3f(r.x, r.y, r.z);
    if (keep_rgb_) tp.cloud.rgb[i] = {r.r, r.g, r.b};
    tp.index[i] = r.index;
    tp.core[i] = r.core;
    tp.ret[i] = r.ret;
  }
  return tp;
}

void TileBucketer::remove(int ix, int iy) {
  const size_t id = this->id(ix, iy);
  if (created_[id]) std::remove(path(static_cast<int>(id)).c_str());
  created_[id] = 0;
}

}  // namespace terraseg
