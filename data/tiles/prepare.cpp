#include "data/tiles/prepare.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "data/core/log.hpp"
#include "data/tiles/tiles_h5.hpp"

namespace terraseg {

namespace {
inline uint64_t mix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
inline double unit(uint64_t h) { return double(h >> 11) * (1.0 / 9007199254740992.0); }

// Points in scene form: world metres, mapped classes, 16-bit colour.
struct Points {
  std::vector<double> x, y;
  std::vector<float> z;  // metres relative to the scene's z_ref
  std::vector<uint8_t> cls;
  std::vector<std::array<uint16_t, 3>> rgb;
  std::vector<uint8_t> has_rgb;
  std::vector<uint8_t> ret;  // return_bits() per point (0 without return information)
  std::vector<uint64_t> gidx;
  size_t size() const { return x.size(); }
  void clear() {
    x.clear(), y.clear(), z.clear(), cls.clear(), rgb.clear(), has_rgb.clear(), ret.clear(), gidx.clear();
  }
  void reserve(size_t n) {
    x.reserve(n), y.reserve(n), z.reserve(n), cls.reserve(n), rgb.reserve(n), has_rgb.reserve(n), ret.reserve(n),
        gidx.reserve(n);
  }
};

struct FileInfo {
  std::string path;
  uint64_t first_index = 0, count = 0;
  bool colour = false;      // some RGB value non-zero
  double rgb_mul = 1.0;     // 257 for 8-bit values in 16-bit fields
  double mx = 1, mz = 1;    // metres per unit
};

class Scene {
 public:
  Scene(const std::vector<std::string>& inputs, const PrepareConfig& cfg) : cfg_(cfg) {
    lut_ = load_class_map(cfg.class_map).make_lut();
    for (const auto& p : inputs) files_.push_back(FileInfo{p});
  }

  // Pass 1: bounds, colour info, counts; keeps the points in memory when they fit.
  void scan() {
    Eigen::Vector3d mn = Eigen::Vector3d::Constant(std::numeric_limits<double>::max()), mx = -mn;
    uint64_t index = 0;
    bool keep = true;
    std::vector<Points> kept(files_.size());
    for (size_t f = 0; f < files_.size(); ++f) {
      FileInfo& fi = files_[f];
      auto reader = open_reader(fi.path);
      const CloudHeader& h = reader->header();
      if (f == 0) crs_ = h.crs;
      fi.mx = metres_per_unit(h.crs.horizontal_units);
      fi.mz = metres_per_unit(h.crs.vertical_units);
      fi.first_index = index;
      PointCloud chunk;
      uint16_t rgb_max = 0;
      while (size_t n = reader->read(chunk, size_t(cfg_.chunk_points))) {
        for (size_t i = 0; i < n; ++i) {
          Eigen::Vector3d w = chunk.world(i);
          w.x() *= fi.mx, w.y() *= fi.mx, w.z() *= fi.mz;
          mn = mn.cwiseMin(w), mx = mx.cwiseMax(w);
        }
        if (chunk.has_rgb())
          for (const auto& c : chunk.rgb) rgb_max = std::max({rgb_max, c[0], c[1], c[2]});
        fi.count += n;
        index += n;
        if (keep && index * 1.6 > double(cfg_.max_points_in_memory)) {
          keep = false;
          kept.clear();
          kept.shrink_to_fit();
        }
        if (keep) append(kept[f], chunk, fi, /*colour decided later*/ true);
      }
      if (fi.count == 0) throw Error(fi.path, "no points");
      fi.colour = rgb_max > 0;
      fi.rgb_mul = rgb_max <= 255 ? 257.0 : 1.0;
      if (keep) {  // apply the file's colour decision now that the whole file was seen
        Points& k = kept[f];
        for (size_t i = 0; i < k.size(); ++i) {
          k.has_rgb[i] = fi.colour;
          for (int c = 0; c < 3; ++c)
            k.rgb[i][c] = fi.colour ? uint16_t(std::min(65535.0, k.rgb[i][c] * fi.rgb_mul)) : 0;
        }
      }
    }
    total_ = index;
    min_ = mn, max_ = mx;
    z_ref_ = std::floor(mn.z());
    // z was stored relative to 0 in append (z_ref unknown then); shift now.
    if (keep) {
      in_memory_ = true;
      for (auto& k : kept) {
        for (auto& z : k.z) z = float(double(z) - z_ref_);
        memory_.x.insert(memory_.x.end(), k.x.begin(), k.x.end());
        memory_.y.insert(memory_.y.end(), k.y.begin(), k.y.end());
        memory_.z.insert(memory_.z.end(), k.z.begin(), k.z.end());
        memory_.cls.insert(memory_.cls.end(), k.cls.begin(), k.cls.end());
        memory_.rgb.insert(memory_.rgb.end(), k.rgb.begin(), k.rgb.end());
        memory_.has_rgb.insert(memory_.has_rgb.end(), k.has_rgb.begin(), k.has_rgb.end());
        memory_.ret.insert(memory_.ret.end(), k.ret.begin(), k.ret.end());
        memory_.gidx.insert(memory_.gidx.end(), k.gidx.begin(), k.gidx.end());
        k = Points();
      }
    }
  }

  // Calls fn(points) for chunks of the whole scene (from memory or streamed).
  template <class Fn>
  void for_each_chunk(Fn&& fn) {
    if (in_memory_) {
      fn(memory_);
      return;
    }
    Points p;
    for (const FileInfo& fi : files_) {
      auto reader = open_reader(fi.path);
      PointCloud chunk;
      uint64_t index = fi.first_index;
      while (size_t n = reader->read(chunk, size_t(cfg_.chunk_points))) {
        p.clear();
        append(p, chunk, fi, false, index);
        for (auto& z : p.z) z = float(double(z) - z_ref_);
        index += n;
        fn(p);
      }
    }
  }

  const Crs& crs() const { return crs_; }
  uint64_t total() const { return total_; }
  Eigen::Vector3d min() const { return min_; }
  Eigen::Vector3d max() const { return max_; }
  double z_ref() const { return z_ref_; }
  bool in_memory() const { return in_memory_; }
  const std::vector<FileInfo>& files() const { return files_; }

 private:
  void append(Points& p, const PointCloud& chunk, const FileInfo& fi, bool raw_colour, uint64_t first = 0) {
    size_t n = chunk.size();
    size_t base = p.size();
    p.x.resize(base + n), p.y.resize(base + n), p.z.resize(base + n), p.cls.resize(base + n);
    p.rgb.resize(base + n), p.has_rgb.resize(base + n), p.ret.resize(base + n), p.gidx.resize(base + n);
    const bool returns = chunk.number_of_returns.size() == n && chunk.return_number.size() == n;
    uint64_t g0 = raw_colour ? fi.first_index + fi.count - n : first;
    for (size_t i = 0; i < n; ++i) {
      const auto& q = chunk.xyz[i];
      p.x[base + i] = (chunk.origin.x() + q.x()) * fi.mx;
      p.y[base + i] = (chunk.origin.y() + q.y()) * fi.mx;
      p.z[base + i] = float((chunk.origin.z() + q.z()) * fi.mz - (raw_colour ? 0.0 : 0.0));
      p.cls[base + i] = chunk.has_classification() ? lut_[chunk.classification[i]] : uint8_t(kIgnore);
      if (raw_colour) {
        p.rgb[base + i] = chunk.has_rgb() ? chunk.rgb[i] : std::array<uint16_t, 3>{0, 0, 0};
        p.has_rgb[base + i] = 0;
      } else {
        std::array<uint16_t, 3> c{0, 0, 0};
        if (fi.colour && chunk.has_rgb())
          for (int k = 0; k < 3; ++k) c[k] = uint16_t(std::min(65535.0, chunk.rgb[i][k] * fi.rgb_mul));
        p.rgb[base + i] = c;
        p.has_rgb[base + i] = fi.colour;
      }
      p.ret[base + i] = returns ? return_bits(chunk.return_number[i], chunk.number_of_returns[i]) : uint8_t(0);
      p.gidx[base + i] = g0 + i;
    }
  }

  const PrepareConfig& cfg_;
  std::array<uint8_t, 256> lut_{};
  std::vector<FileInfo> files_;
  Crs crs_;
  uint64_t total_ = 0;
  Eigen::Vector3d min_{0, 0, 0}, max_{0, 0, 0};
  double z_ref_ = 0;
  bool in_memory_ = false;
  Points memory_;
};

struct Frame {  // one rotation
  int index = 0;
  double deg = 0, c = 1, s = 0;
  Eigen::Vector2d centre{0, 0};
  Tiling tiling;
  void rot(double x, double y, double& rx, double& ry) const {
    double dx = x - centre.x(), dy = y - centre.y();
    rx = centre.x() + c * dx - s * dy;
    ry = centre.y() + s * dx + c * dy;
  }
};

double thin_fraction(const PrepareConfig& cfg, int rot, int ix, int iy) {
  if (cfg.thin_probability <= 0) return 1.0;
  uint64_t h = mix64(uint64_t(cfg.seed) * 0x100000001b3ULL ^ mix64(uint64_t(rot) << 40 ^ uint64_t(uint32_t(ix)) << 20 ^
                                                                     uint64_t(uint32_t(iy))));
  if (unit(h) >= cfg.thin_probability) return 1.0;
  double lo = std::log(std::min(cfg.thin_keep_min, cfg.thin_keep_max)),
         hi = std::log(std::max(cfg.thin_keep_min, cfg.thin_keep_max));
  return std::exp(lo + (hi - lo) * unit(mix64(h)));
}
}  // namespace

PrepareStats prepare_tiles(const std::vector<std::string>& inputs, const std::string& output,
                           const PrepareConfig& cfg) {
  auto t0 = std::chrono::steady_clock::now();
  if (inputs.empty()) throw Error("terraseg-prepare", "no input files");
  PrepareStats st;
  Scene scene(inputs, cfg);
  scene.scan();
  st.passes = 1;
  st.input_points = int64_t(scene.total());
  log::info("prepare: " + std::to_string(scene.total()) + " points in " + std::to_string(inputs.size()) +
            " file(s)" + (scene.in_memory() ? " (held in memory)" : " (streamed in bands)"));

  const VoxelConfig& vc = cfg.voxel;
  Eigen::Vector2d centre = 0.5 * (scene.min().head<2>() + scene.max().head<2>());
  std::vector<Frame> frames(size_t(cfg.rotations));
  for (int r = 0; r < cfg.rotations; ++r) {
    Frame& f = frames[r];
    f.index = r;
    f.deg = 360.0 * r / cfg.rotations;
    double a = f.deg * M_PI / 180.0;
    f.c = std::cos(a), f.s = std::sin(a);
    f.centre = centre;
    Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
    for (int k = 0; k < 4; ++k) {
      double x = (k & 1) ? scene.max().x() : scene.min().x(), y = (k & 2) ? scene.max().y() : scene.min().y(), rx, ry;
      f.rot(x, y, rx, ry);
      lo = lo.cwiseMin(Eigen::Vector2d(rx, ry)), hi = hi.cwiseMax(Eigen::Vector2d(rx, ry));
    }
    f.tiling = make_tiling(vc, lo, hi);
  }

  // Row bands: count points per tile row (incl. halo copies) unless everything fits.
  std::vector<std::vector<std::pair<int, int>>> bands(frames.size());
  if (scene.in_memory()) {
    for (auto& f : frames) bands[f.index].push_back({0, f.tiling.ny_tiles});
  } else {
    std::vector<std::vector<int64_t>> rows(frames.size());
    for (auto& f : frames) rows[f.index].assign(size_t(f.tiling.ny_tiles), 0);
    scene.for_each_chunk([&](const Points& p) {
      for (auto& f : frames)
        for (size_t i = 0; i < p.size(); ++i) {
          double rx, ry;
          f.rot(p.x[i], p.y[i], rx, ry);
          int ix, y0, y1;
          f.tiling.tile_of(rx, ry - f.tiling.halo, ix, y0);
          f.tiling.tile_of(rx, ry + f.tiling.halo, ix, y1);
          for (int y = std::max(0, y0); y <= std::min(f.tiling.ny_tiles - 1, y1); ++y) rows[f.index][y]++;
        }
    });
    st.passes++;
    for (auto& f : frames) {
      int start = 0;
      int64_t acc = 0;
      for (int y = 0; y < f.tiling.ny_tiles; ++y) {
        // halo copies of the x direction add up to (1 + 2 halo / tile)
        int64_t n = int64_t(double(rows[f.index][y]) * (1.0 + 2.0 * f.tiling.halo / f.tiling.tile_size));
        if (y > start && acc + n > cfg.max_points_in_memory) {
          bands[f.index].push_back({start, y});
          start = y, acc = 0;
        }
        acc += n;
      }
      bands[f.index].push_back({start, f.tiling.ny_tiles});
    }
  }

  TileStoreMeta meta;
  meta.voxel = vc;
  meta.crs_wkt = scene.crs().wkt;
  meta.crs_epsg = scene.crs().epsg;
  meta.class_map = load_class_map(cfg.class_map);
  meta.config_yaml = config::to_yaml(cfg);
  meta.sources = inputs;
  TileStoreWriter writer(output, meta);
  st.class_voxels.assign(frames.size(), {0, 0, 0, 0});

  log::Progress progress("prepare", uint64_t(scene.total()) * frames.size());
  Points band;
  for (auto& f : frames) {
    const Tiling& tl = f.tiling;
    for (auto [r0, r1] : bands[f.index]) {
      const double ylo = tl.core_min(0, r0).y() - tl.halo, yhi = tl.core_min(0, r1).y() + tl.halo;
      band.clear();
      uint64_t seen = 0;
      scene.for_each_chunk([&](const Points& p) {
        for (size_t i = 0; i < p.size(); ++i) {
          double rx, ry;
          f.rot(p.x[i], p.y[i], rx, ry);
          if (ry < ylo || ry >= yhi) continue;
          band.x.push_back(rx), band.y.push_back(ry), band.z.push_back(p.z[i]), band.cls.push_back(p.cls[i]);
          band.rgb.push_back(p.rgb[i]), band.has_rgb.push_back(p.has_rgb[i]), band.gidx.push_back(p.gidx[i]);
          band.ret.push_back(p.ret[i]);
        }
        seen += p.size();
      });
      if (!scene.in_memory()) st.passes++;
      // Tile membership (core + halo) within the band's rows.
      const int nxt = tl.nx_tiles, nrows = r1 - r0;
      std::vector<std::vector<uint32_t>> members(size_t(nxt) * nrows);
      std::vector<std::vector<uint8_t>> is_core(members.size());
      for (size_t i = 0; i < band.size(); ++i) {
        int cx, cy, x0, y0, x1, y1;
        tl.tile_of(band.x[i], band.y[i], cx, cy);
        tl.tile_of(band.x[i] - tl.halo, band.y[i] - tl.halo, x0, y0);
        tl.tile_of(band.x[i] + tl.halo, band.y[i] + tl.halo, x1, y1);
        for (int iy = std::max(r0, y0); iy <= std::min(r1 - 1, y1); ++iy)
          for (int ix = std::max(0, x0); ix <= std::min(nxt - 1, x1); ++ix) {
            size_t k = size_t(iy - r0) * nxt + ix;
            members[k].push_back(uint32_t(i));
            is_core[k].push_back(ix == cx && iy == cy);
          }
      }
      // Voxelize tiles in parallel batches, write in order.
      const size_t T = members.size();
      const size_t batch = 32;
      for (size_t b0 = 0; b0 < T; b0 += batch) {
        size_t b1 = std::min(T, b0 + batch);
        std::vector<VoxelTile> out(b1 - b0);
        std::vector<uint8_t> valid(b1 - b0, 0);
        std::vector<std::array<int64_t, 2>> agree(b1 - b0, {0, 0});
        std::vector<int64_t> core_pts(b1 - b0, 0);
#pragma omp parallel for schedule(dynamic, 1)
        for (long kk = long(b0); kk < long(b1); ++kk) {
          size_t k = size_t(kk);
          const int iy = r0 + int(k / nxt), ix = int(k % nxt);
          const auto& mem = members[k];
          int64_t ncore = 0;
          for (uint8_t c : is_core[k]) ncore += c;
          if (ncore < cfg.min_core_points) continue;
          const double frac = thin_fraction(cfg, f.index, ix, iy);
          const uint64_t thin_salt = mix64(uint64_t(cfg.seed) ^ (uint64_t(f.index) << 56));
          Eigen::Vector2d cm = tl.core_min(ix, iy);
          std::vector<float> x, y, z;
          std::vector<uint8_t> cls, core, ret;
          std::vector<std::array<uint16_t, 3>> rgb;
          x.reserve(mem.size()), y.reserve(mem.size()), z.reserve(mem.size()), cls.reserve(mem.size());
          bool colour = false;
          for (size_t j = 0; j < mem.size(); ++j) {
            uint32_t i = mem[j];
            if (frac < 1.0 && unit(mix64(band.gidx[i] ^ thin_salt)) >= frac) continue;
            x.push_back(float(band.x[i] - cm.x()));
            y.push_back(float(band.y[i] - cm.y()));
            z.push_back(band.z[i]);
            cls.push_back(band.cls[i]);
            core.push_back(is_core[k][j]);
            rgb.push_back(band.rgb[i]);
            ret.push_back(band.ret[i]);
            colour |= band.has_rgb[i] != 0;
          }
          int64_t kept_core = 0;
          for (uint8_t c : core) kept_core += c;
          if (kept_core < cfg.min_core_points) continue;
          TilePoints tp;
          tp.n = x.size();
          tp.x = x.data(), tp.y = y.data(), tp.z = z.data(), tp.cls = cls.data();
          tp.rgb = colour ? rgb.data() : nullptr;
          tp.rgb_scale = 1.0 / 65535.0;
          tp.returns = ret.data();
          std::vector<int32_t> pv;
          VoxelTile t = voxelize_points(tp, vc, cm, scene.z_ref(), &pv);
          t.tile_ix = ix, t.tile_iy = iy, t.rotation = f.index, t.rotation_deg = f.deg, t.scene_centre = centre;
          int64_t tot = 0, ok = 0;
          for (size_t j = 0; j < pv.size(); ++j) {
            if (!core[j] || cls[j] >= kNumClasses) continue;
            ++tot;
            ok += pv[j] >= 0 && t.labels[size_t(pv[j])] == cls[j];
          }
          agree[k - b0] = {tot, ok};
          core_pts[k - b0] = kept_core;
          out[k - b0] = std::move(t);
          valid[k - b0] = 1;
        }
        for (size_t k = 0; k < out.size(); ++k) {
          if (!valid[k]) continue;
          writer.write(out[k]);
          st.tiles++;
          st.voxels += int64_t(out[k].num_voxels());
          st.tile_points += core_pts[k];
          st.backproject_total += agree[k][0];
          st.backproject_agree += agree[k][1];
          for (size_t v = 0; v < out[k].num_voxels(); ++v) {
            if (!out[k].in_core(out[k].coords[v][0], out[k].coords[v][1])) continue;
            uint8_t l = out[k].labels[v];
            st.class_voxels[f.index][l < kNumClasses ? l : 3]++;
          }
        }
      }
      progress.add(seen / std::max<size_t>(1, bands[f.index].size()));
    }
  }
  progress.finish();
  writer.close();
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

}  // namespace terraseg
