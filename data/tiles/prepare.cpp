#include "data/tiles/prepare.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include <unistd.h>

#include "data/core/error.hpp"
#include "data/io/crs.hpp"
#include "data/io/io.hpp"
#include "data/core/log.hpp"
#include "data/tiles/tiles_h5.hpp"

namespace fs = std::filesystem;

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
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::max());  // xy footprint, metres
  Eigen::Vector2d hi = -lo;
};

// Two inputs whose xy footprints overlap by more than half of the smaller one are overlaid in the one
// scene of a call: right for pieces of one capture (ground and objects of one area), wrong for two
// captures of a place or for synthetic scenes, which share local coordinates. Says so on stderr.
void warn_overlapping_inputs(const std::vector<FileInfo>& files) {
  int warned = 0;
  for (size_t j = 1; j < files.size(); ++j)
    for (size_t i = 0; i < j; ++i) {
      const Eigen::Vector2d ei = files[i].hi - files[i].lo, ej = files[j].hi - files[j].lo;
      const double smaller = std::min(ei.prod(), ej.prod());
      const Eigen::Vector2d ov = (files[i].hi.cwiseMin(files[j].hi) - files[i].lo.cwiseMax(files[j].lo)).cwiseMax(0.0);
      if (!(smaller > 0) || ov.prod() <= 0.5 * smaller) continue;
      if (++warned > 3) {
        log::warn("prepare: more inputs overlap (only the first 3 pairs are named)");
        return;
      }
      log::warn(files[j].path + ": its footprint overlaps " + files[i].path + "'s by " +
                std::to_string(int(std::lround(100.0 * ov.prod() / smaller))) +
                "% of the smaller one; the inputs of one terraseg-prepare call are one scene, so their points are "
                "overlaid (prepare separate captures, or synthetic scenes, into separate stores)");
    }
}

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
      las::require_metric_crs(h.crs, fi.path, "terraseg-prepare");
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
          fi.lo = fi.lo.cwiseMin(w.head<2>()), fi.hi = fi.hi.cwiseMax(w.head<2>());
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
    warn_overlapping_inputs(files_);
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

// Frames of the rotations about the scene centre, each with the tiling of its rotated box.
std::vector<Frame> make_frames(const Scene& scene, const PrepareConfig& cfg, const Eigen::Vector2d& centre) {
  std::vector<Frame> frames(size_t(cfg.rotations));
  for (int r = 0; r < cfg.rotations; ++r) {
    Frame& f = frames[size_t(r)];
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
    f.tiling = make_tiling(cfg.voxel, lo, hi);
  }
  return frames;
}

// Rows [r0, r1) of tiles of one rotation, produced together from the points of
// their y range (halo included).
struct Band {
  int frame = 0, r0 = 0, r1 = 0;
  double ylo = 0, yhi = 0;  // rotated y range of the band's points
};

Band make_band(const Frame& f, int r0, int r1) {
  const Tiling& tl = f.tiling;
  return Band{f.index, r0, r1, tl.core_min(0, r0).y() - tl.halo, tl.core_min(0, r1).y() + tl.halo};
}

// Bands: one per rotation when the scene is in memory; else rows grouped so that
// each band holds at most max_points_in_memory points (one counting pass).
std::vector<Band> plan_bands(Scene& scene, const std::vector<Frame>& frames, const PrepareConfig& cfg,
                             PrepareStats& st) {
  std::vector<Band> bands;
  if (scene.in_memory()) {
    for (const auto& f : frames) bands.push_back(make_band(f, 0, f.tiling.ny_tiles));
    return bands;
  }
  std::vector<std::vector<int64_t>> rows(frames.size());
  for (const auto& f : frames) rows[size_t(f.index)].assign(size_t(f.tiling.ny_tiles), 0);
  scene.for_each_chunk([&](const Points& p) {
    for (const auto& f : frames)
      for (size_t i = 0; i < p.size(); ++i) {
        double rx, ry;
        f.rot(p.x[i], p.y[i], rx, ry);
        int ix, y0, y1;
        f.tiling.tile_of(rx, ry - f.tiling.halo, ix, y0);
        f.tiling.tile_of(rx, ry + f.tiling.halo, ix, y1);
        for (int y = std::max(0, y0); y <= std::min(f.tiling.ny_tiles - 1, y1); ++y) rows[size_t(f.index)][size_t(y)]++;
      }
  });
  st.passes++;
  for (const auto& f : frames) {
    int start = 0;
    int64_t acc = 0;
    for (int y = 0; y < f.tiling.ny_tiles; ++y) {
      // halo copies of the x direction add up to (1 + 2 halo / tile)
      int64_t n = int64_t(double(rows[size_t(f.index)][size_t(y)]) * (1.0 + 2.0 * f.tiling.halo / f.tiling.tile_size));
      if (y > start && acc + n > cfg.max_points_in_memory) {
        bands.push_back(make_band(f, start, y));
        start = y, acc = 0;
      }
      acc += n;
    }
    bands.push_back(make_band(f, start, f.tiling.ny_tiles));
  }
  return bands;
}

// Appends point i of p, rotated into frame f, to `out` when it falls in the band.
inline bool take_point(const Points& p, size_t i, const Frame& f, const Band& b, Points& out) {
  double rx, ry;
  f.rot(p.x[i], p.y[i], rx, ry);
  if (ry < b.ylo || ry >= b.yhi) return false;
  out.x.push_back(rx), out.y.push_back(ry), out.z.push_back(p.z[i]), out.cls.push_back(p.cls[i]);
  out.rgb.push_back(p.rgb[i]), out.has_rgb.push_back(p.has_rgb[i]), out.gidx.push_back(p.gidx[i]);
  out.ret.push_back(p.ret[i]);
  return true;
}

// Streamed scenes: ONE pass over the inputs distributes every point to the
// scratch file of each band (of every rotation) that needs it; a band is then
// read back from its file alone. So the inputs are decoded a fixed number of
// times (scan, count, bucket) whatever the rotations and bands.
class BandBuckets {
 public:
  BandBuckets(Scene& scene, const std::vector<Frame>& frames, const std::vector<Band>& bands, int64_t buffer_points)
      : bands_(bands) {
    const char* tmp = std::getenv("TMPDIR");
    std::random_device rd;
    dir_ = fs::path(tmp && *tmp ? tmp : fs::temp_directory_path().string()) /
           (".terraseg-prepare-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
    fs::create_directories(dir_);
    std::vector<Points> buf(bands.size());
    int64_t buffered = 0;
    scene.for_each_chunk([&](const Points& p) {
      for (size_t b = 0; b < bands.size(); ++b)
        for (size_t i = 0; i < p.size(); ++i) buffered += take_point(p, i, frames[size_t(bands[b].frame)], bands[b], buf[b]);
      if (buffered < buffer_points) return;
      for (size_t b = 0; b < bands.size(); ++b) flush(b, buf[b]);
      buffered = 0;
    });
    for (size_t b = 0; b < bands.size(); ++b) flush(b, buf[b]);
  }
  ~BandBuckets() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  BandBuckets(const BandBuckets&) = delete;
  BandBuckets& operator=(const BandBuckets&) = delete;

  void read(size_t b, Points& out) const {
    out.clear();
    const std::string path = file(b);
    std::ifstream f(path, std::ios::binary);
    uint64_t n = 0;
    while (f.read(reinterpret_cast<char*>(&n), sizeof n)) {
      const size_t base = out.size();
      out.x.resize(base + n), out.y.resize(base + n), out.z.resize(base + n), out.cls.resize(base + n);
      out.rgb.resize(base + n), out.has_rgb.resize(base + n), out.ret.resize(base + n), out.gidx.resize(base + n);
      get(f, out.x, base, n), get(f, out.y, base, n), get(f, out.z, base, n), get(f, out.cls, base, n);
      get(f, out.rgb, base, n), get(f, out.has_rgb, base, n), get(f, out.ret, base, n), get(f, out.gidx, base, n);
      if (!f) throw Error(path, "scratch band file truncated");
    }
  }

 private:
  std::string file(size_t b) const { return (dir_ / ("band" + std::to_string(b) + ".bin")).string(); }
  template <class T>
  static void put(std::ofstream& f, const std::vector<T>& v) {
    f.write(reinterpret_cast<const char*>(v.data()), std::streamsize(v.size() * sizeof(T)));
  }
  template <class T>
  static void get(std::ifstream& f, std::vector<T>& v, size_t base, size_t n) {
    f.read(reinterpret_cast<char*>(v.data() + base), std::streamsize(n * sizeof(T)));
  }
  void flush(size_t b, Points& p) const {
    if (p.size() == 0) return;
    std::ofstream f(file(b), std::ios::binary | std::ios::app);
    const uint64_t n = p.size();
    f.write(reinterpret_cast<const char*>(&n), sizeof n);
    put(f, p.x), put(f, p.y), put(f, p.z), put(f, p.cls), put(f, p.rgb), put(f, p.has_rgb), put(f, p.ret), put(f, p.gidx);
    if (!f) throw Error(file(b), "cannot write scratch band file (disk full? set TMPDIR)");
    p.clear();
  }
  std::vector<Band> bands_;
  fs::path dir_;
};

// Which band points each tile of the band's rows holds (core + halo), and which are core.
struct BandMembers {
  std::vector<std::vector<uint32_t>> members;
  std::vector<std::vector<uint8_t>> is_core;
};

BandMembers band_members(const Points& band, const Tiling& tl, int r0, int r1) {
  const int nxt = tl.nx_tiles, nrows = r1 - r0;
  BandMembers m;
  m.members.resize(size_t(nxt) * size_t(nrows));
  m.is_core.resize(m.members.size());
  for (size_t i = 0; i < band.size(); ++i) {
    int cx, cy, x0, y0, x1, y1;
    tl.tile_of(band.x[i], band.y[i], cx, cy);
    tl.tile_of(band.x[i] - tl.halo, band.y[i] - tl.halo, x0, y0);
    tl.tile_of(band.x[i] + tl.halo, band.y[i] + tl.halo, x1, y1);
    for (int iy = std::max(r0, y0); iy <= std::min(r1 - 1, y1); ++iy)
      for (int ix = std::max(0, x0); ix <= std::min(nxt - 1, x1); ++ix) {
        size_t k = size_t(iy - r0) * size_t(nxt) + size_t(ix);
        m.members[k].push_back(uint32_t(i));
        m.is_core[k].push_back(ix == cx && iy == cy);
      }
  }
  return m;
}

// One voxelized tile and what the statistics need of it.
struct TileResult {
  VoxelTile tile;
  bool valid = false;
  int64_t core_points = 0, agree_total = 0, agree_ok = 0;
};

// Voxelizes tile k of the band (thinning, back-projection check); invalid when too few core points.
TileResult voxelize_member_tile(const Points& band, const BandMembers& bm, size_t k, const Frame& f, int r0,
                                const Eigen::Vector2d& centre, double z_ref, const PrepareConfig& cfg) {
  TileResult res;
  const Tiling& tl = f.tiling;
  const int nxt = tl.nx_tiles;
  const int iy = r0 + int(k / size_t(nxt)), ix = int(k % size_t(nxt));
  const auto& mem = bm.members[k];
  int64_t ncore = 0;
  for (uint8_t c : bm.is_core[k]) ncore += c;
  if (ncore < cfg.min_core_points) return res;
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
    core.push_back(bm.is_core[k][j]);
    rgb.push_back(band.rgb[i]);
    ret.push_back(band.ret[i]);
    colour |= band.has_rgb[i] != 0;
  }
  for (uint8_t c : core) res.core_points += c;
  if (res.core_points < cfg.min_core_points) return res;
  TilePoints tp;
  tp.n = x.size();
  tp.x = x.data(), tp.y = y.data(), tp.z = z.data(), tp.cls = cls.data();
  tp.rgb = colour ? rgb.data() : nullptr;
  tp.rgb_scale = 1.0 / 65535.0;
  tp.returns = ret.data();
  std::vector<int32_t> pv;
  res.tile = voxelize_points(tp, cfg.voxel, cm, z_ref, &pv);
  VoxelTile& t = res.tile;
  t.tile_ix = ix, t.tile_iy = iy, t.rotation = f.index, t.rotation_deg = f.deg, t.scene_centre = centre;
  for (size_t j = 0; j < pv.size(); ++j) {
    if (!core[j] || cls[j] >= kNumClasses) continue;
    ++res.agree_total;
    res.agree_ok += pv[j] >= 0 && t.labels[size_t(pv[j])] == cls[j];
  }
  res.valid = true;
  return res;
}

void record_tile(const TileResult& r, int rotation, TileStoreWriter& writer, PrepareStats& st) {
  writer.write(r.tile);
  st.tiles++;
  st.voxels += int64_t(r.tile.num_voxels());
  st.tile_points += r.core_points;
  st.backproject_total += r.agree_total;
  st.backproject_agree += r.agree_ok;
  for (size_t v = 0; v < r.tile.num_voxels(); ++v) {
    if (!r.tile.in_core(r.tile.coords[v][0], r.tile.coords[v][1])) continue;
    uint8_t l = r.tile.labels[v];
    st.class_voxels[size_t(rotation)][l < kNumClasses ? l : 3]++;
  }
}

// Voxelizes the band's tiles in parallel batches and writes them in order.
void write_band(const Points& band, const Frame& f, const Band& b, const Eigen::Vector2d& centre, double z_ref,
                const PrepareConfig& cfg, TileStoreWriter& writer, PrepareStats& st) {
  const BandMembers bm = band_members(band, f.tiling, b.r0, b.r1);
  const size_t T = bm.members.size(), batch = 32;
  for (size_t b0 = 0; b0 < T; b0 += batch) {
    const size_t b1 = std::min(T, b0 + batch);
    std::vector<TileResult> out(b1 - b0);
#pragma omp parallel for schedule(dynamic, 1)
    for (long kk = long(b0); kk < long(b1); ++kk)
      out[size_t(kk) - b0] = voxelize_member_tile(band, bm, size_t(kk), f, b.r0, centre, z_ref, cfg);
    for (const auto& r : out)
      if (r.valid) record_tile(r, f.index, writer, st);
  }
}

TileStoreMeta store_meta(const Scene& scene, const std::vector<std::string>& inputs, const PrepareConfig& cfg) {
  TileStoreMeta meta;
  meta.voxel = cfg.voxel;
  meta.crs_wkt = scene.crs().wkt;
  meta.crs_epsg = scene.crs().epsg;
  meta.class_map = load_class_map(cfg.class_map);
  meta.config_yaml = config::to_yaml(cfg);
  meta.sources = inputs;
  return meta;
}

}  // namespace

std::vector<std::string> shard_inputs(const std::vector<std::string>& inputs, int index, int count) {
  if (count < 1 || index < 0 || index >= count)
    throw Error("--shard", std::to_string(index) + "/" + std::to_string(count) + " is not a shard (need 0 <= I < N)");
  std::vector<double> points;
  double total = 0;
  for (const auto& p : inputs) {
    points.push_back(double(open_reader(p)->header().point_count));
    total += points.back();
  }
  std::vector<std::string> out;
  double before = 0;
  for (size_t i = 0; i < inputs.size(); ++i) {
    const double middle = total > 0 ? (before + 0.5 * points[i]) / total : (double(i) + 0.5) / double(inputs.size());
    if (std::min(count - 1, int(middle * count)) == index) out.push_back(inputs[i]);
    before += points[i];
  }
  if (out.empty())
    throw Error("--shard", "shard " + std::to_string(index) + "/" + std::to_string(count) + " gets none of the " +
                               std::to_string(inputs.size()) + " input files");
  return out;
}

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
  const Eigen::Vector2d centre = 0.5 * (scene.min().head<2>() + scene.max().head<2>());
  const std::vector<Frame> frames = make_frames(scene, cfg, centre);
  const std::vector<Band> bands = plan_bands(scene, frames, cfg, st);
  st.bands = int(bands.size());
  std::unique_ptr<BandBuckets> buckets;
  if (!scene.in_memory()) {
    buckets = std::make_unique<BandBuckets>(scene, frames, bands, cfg.chunk_points);
    st.passes++;
  }
  TileStoreWriter writer(output, store_meta(scene, inputs, cfg));
  st.class_voxels.assign(frames.size(), {0, 0, 0, 0});
  log::Progress progress("prepare", bands.size());
  Points band;
  for (size_t b = 0; b < bands.size(); ++b) {
    const Frame& f = frames[size_t(bands[b].frame)];
    if (buckets) {
      buckets->read(b, band);
    } else {
      band.clear();
      scene.for_each_chunk([&](const Points& p) {
        for (size_t i = 0; i < p.size(); ++i) take_point(p, i, f, bands[b], band);
      });
    }
    write_band(band, f, bands[b], centre, scene.z_ref(), cfg, writer, st);
    progress.add(1);
  }
  progress.finish();
  writer.close();
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

}  // namespace terraseg
