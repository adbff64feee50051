#include "infer/catalog.hpp"

#include <glob.h>

#include <algorithm>
#include <cmath>
#include <cctype>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numeric>

#include "data/core/error.hpp"
#include "data/io/crs.hpp"
#include "data/io/io.hpp"
#include "infer/tile_planner.hpp"

namespace fs = std::filesystem;

namespace terraseg {

namespace {
bool is_cloud_file(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e == ".las" || e == ".laz" || e == ".ply";
}

void add_folder(const std::string& dir, std::vector<std::string>& out) {
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->is_regular_file(ec) && is_cloud_file(it->path())) out.push_back(it->path().string());
}

void add_glob(const std::string& pattern, std::vector<std::string>& out) {
  glob_t g{};
  const int rc = ::glob(pattern.c_str(), 0, nullptr, &g);
  if (rc == GLOB_NOMATCH) throw Error(pattern, "no file matches this pattern");
  if (rc != 0) throw Error(pattern, "cannot expand this pattern");
  for (size_t i = 0; i < g.gl_pathc; ++i) out.push_back(g.gl_pathv[i]);
  ::globfree(&g);
}

std::string crs_label(const Crs& c) {
  std::string s = c.epsg ? "EPSG:" + std::to_string(c.epsg) : (c.name.empty() ? "no CRS" : c.name);
  return s + " (" + to_string(c.horizontal_units) + "/" + to_string(c.vertical_units) + ")";
}

bool same_crs(const Crs& a, const Crs& b) {
  if (a.horizontal_units != b.horizontal_units || a.vertical_units != b.vertical_units) return false;
  if (a.epsg != 0 || b.epsg != 0) return a.epsg == b.epsg;
  return a.wkt == b.wkt;
}

CatalogFile index_file(const std::string& path, Crs& crs) {
  auto reader = open_reader(path);
  const CloudHeader& h = reader->header();
  if (h.point_count == 0) throw Error(path, "no points");
  las::require_metric_crs(h.crs, path, "terraseg-infer");
  if (!h.bounds_valid) throw Error(path, "no extent in the header (catalogs need LAS files, or PLY with bounds)");
  crs = h.crs;
  const double mxy = metres_per_unit(h.crs.horizontal_units), mz = metres_per_unit(h.crs.vertical_units);
  CatalogFile f;
  f.path = path;
  f.name = fs::path(path).filename().string();
  f.points = h.point_count;
  f.bytes = fs::file_size(path);
  f.min_m = Eigen::Vector3d(h.min.x() * mxy, h.min.y() * mxy, h.min.z() * mz);
  f.max_m = Eigen::Vector3d(h.max.x() * mxy, h.max.y() * mxy, h.max.z() * mz);
  f.min_u = h.min;
  f.max_u = h.max;
  f.las = h.prototype.las.valid;
  f.scale = h.prototype.las.scale;
  f.offset = h.prototype.las.offset;
  return f;
}

bool whole_steps(double d) { return std::abs(d - std::round(d)) < 1e-6 && std::abs(d) < 4e18; }

// The grid of the first file when every file is on it (see CoordinateGrid).
CoordinateGrid shared_grid(const std::vector<CatalogFile>& files) {
  CoordinateGrid g;
  if (files.empty() || !files[0].las) return g;
  g.scale = files[0].scale;
  g.offset = files[0].offset;
  Eigen::Vector3d lo = files[0].min_u, hi = files[0].max_u;
  for (const auto& f : files) {
    if (!f.las || f.scale != g.scale) return g;
    for (int a = 0; a < 3; ++a)
      if (!whole_steps((f.offset[a] - g.offset[a]) / g.scale[a])) return g;
    lo = lo.cwiseMin(f.min_u);
    hi = hi.cwiseMax(f.max_u);
  }
  for (int a = 0; a < 3; ++a) {  // as the LAS reader picks a file's origin (data/io/las_io.cpp)
    double c = (0.5 * (lo[a] + hi[a]) - g.offset[a]) / g.scale[a];
    c = std::max(-2147483648.0, std::min(2147483647.0, c));
    g.o[a] = static_cast<int64_t>(std::llround(c));
    g.origin[a] = g.offset[a] + g.scale[a] * static_cast<double>(g.o[a]);
  }
  g.valid = true;
  return g;
}
}  // namespace

bool rebase_chunk(PointCloud& c, const CoordinateGrid& g) {
  if (!g.valid || !c.las.valid || c.las.scale != g.scale) return false;
  int64_t shift[3], steps[3];  // file steps -> catalog steps; chunk origin in file steps
  for (int a = 0; a < 3; ++a) {
    const double d = (c.las.offset[a] - g.offset[a]) / g.scale[a];
    const double oc = (c.origin[a] - c.las.offset[a]) / g.scale[a];
    if (!whole_steps(d) || !whole_steps(oc)) return false;
    shift[a] = std::llround(d);
    steps[a] = std::llround(oc);
  }
  const bool stored = c.las_grid.size() == c.size();
  // Without the stored integers, float coordinates give the steps back exactly below 2^22 steps.
  if (!stored)
    for (const auto& p : c.xyz)
      for (int a = 0; a < 3; ++a)
        if (std::abs(p[a] / g.scale[a]) >= 4194304.0) return false;
  for (size_t i = 0; i < c.size(); ++i)
    for (int a = 0; a < 3; ++a) {
      const int64_t x = stored ? int64_t(c.las_grid[i][a]) : std::llround(double(c.xyz[i][a]) / g.scale[a]) + steps[a];
      // As the LAS reader converts: float((X - o) * scale), X on the catalog's grid.
      c.xyz[i][a] = static_cast<float>((x + shift[a] - g.o[a]) * g.scale[a]);
    }
  c.origin = g.origin;
  c.las_grid.clear();  // no longer this origin's
  return true;
}

uint64_t Catalog::points() const {
  uint64_t n = 0;
  for (const auto& f : files) n += f.points;
  return n;
}

std::string Catalog::digest() const {
  uint64_t h = 1469598103934665603ULL;
  auto mix = [&h](const std::string& s) {
    for (unsigned char c : s) {
      h ^= c;
      h *= 1099511628211ULL;
    }
  };
  for (const auto& f : files) mix(f.name + "\n" + std::to_string(f.points) + "\n" + std::to_string(f.bytes) + "\n");
  char out[32];
  std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(h));
  return std::string("fnv1a64:") + out;
}

std::vector<std::string> expand_inputs(const std::vector<std::string>& args) {
  std::vector<std::string> out;
  for (const auto& a : args) {
    std::error_code ec;
    if (fs::is_directory(a, ec))
      add_folder(a, out);
    else if (a.find_first_of("*?[") != std::string::npos && !fs::exists(a, ec))
      add_glob(a, out);
    else if (fs::is_regular_file(a, ec))
      out.push_back(a);
    else
      throw Error(a, "no such file, folder or pattern");
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  if (out.empty()) throw Error(args.empty() ? "--input" : args.front(), "no .las/.laz/.ply input found");
  return out;
}

Catalog build_catalog(const std::vector<std::string>& paths) {
  Catalog cat;
  std::map<std::string, std::string> by_name;
  std::string first_path;
  for (const auto& p : paths) {
    Crs crs;
    CatalogFile f = index_file(p, crs);
    if (auto [it, fresh] = by_name.emplace(f.name, p); !fresh)
      throw Error(p, "same file name as " + it->second + " (outputs are named after the inputs)");
    if (cat.files.empty()) {
      cat.crs = crs;
      first_path = p;
      cat.min_m = f.min_m;
      cat.max_m = f.max_m;
    } else if (!same_crs(cat.crs, crs)) {
      throw Error(p, "mixed CRS in the catalog: " + crs_label(crs) + " here, " + crs_label(cat.crs) + " in " +
                         first_path);
    }
    cat.min_m = cat.min_m.cwiseMin(f.min_m);
    cat.max_m = cat.max_m.cwiseMax(f.max_m);
    cat.files.push_back(std::move(f));
  }
  std::sort(cat.files.begin(), cat.files.end(),
            [](const CatalogFile& a, const CatalogFile& b) { return a.name < b.name; });
  cat.grid = shared_grid(cat.files);
  return cat;
}

std::vector<size_t> context_files(const Catalog& cat, size_t i, const Tiling& tiling) {
  const CatalogFile& f = cat.files[i];
  Eigen::Vector2d lo, hi;
  tiles_covering(tiling, f.min_m.head<2>(), f.max_m.head<2>()).extent(tiling, lo, hi);
  std::vector<size_t> out;
  for (size_t j = 0; j < cat.files.size(); ++j) {
    if (j == i) continue;
    const CatalogFile& g = cat.files[j];
    if (g.max_m.x() >= lo.x() && g.min_m.x() < hi.x() && g.max_m.y() >= lo.y() && g.min_m.y() < hi.y())
      out.push_back(j);
  }
  return out;
}

Shard parse_shard(const std::string& s) {
  Shard sh;
  int used = 0;
  if (std::sscanf(s.c_str(), "%d/%d%n", &sh.index, &sh.count, &used) != 2 || used != int(s.size()) ||
      sh.count < 1 || sh.index < 0 || sh.index >= sh.count)
    throw Error("--shard " + s, "expected I/N with 0 <= I < N");
  return sh;
}

Shard shard_from_env() {
  const char* id = std::getenv("SLURM_ARRAY_TASK_ID");
  const char* count = std::getenv("SLURM_ARRAY_TASK_COUNT");
  if (!id || !count) return {};
  const char* mn = std::getenv("SLURM_ARRAY_TASK_MIN");
  const int i = std::atoi(id) - (mn ? std::atoi(mn) : 0);
  return parse_shard(std::to_string(i) + "/" + count);
}

std::vector<int> assign_shards(const Catalog& cat, int count) {
  const size_t n = cat.files.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t(0));
  // Largest first (ties by name order), each onto the shard with the fewest points (ties: lowest index).
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return cat.files[a].points > cat.files[b].points; });
  std::vector<uint64_t> load(size_t(std::max(1, count)), 0);
  std::vector<int> shard(n, 0);
  for (size_t k : order) {
    const size_t s = size_t(std::min_element(load.begin(), load.end()) - load.begin());
    shard[k] = int(s);
    load[s] += cat.files[k].points;
  }
  return shard;
}

}  // namespace terraseg
