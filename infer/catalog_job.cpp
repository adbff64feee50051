#include "infer/catalog_job.hpp"

#include <chrono>
#include <filesystem>
#include <map>
#include <sstream>

#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "infer/manifest.hpp"
#include "model/checkpoint.hpp"
#include "model/hierarchy.hpp"

namespace fs = std::filesystem;

namespace terraseg {

namespace {
using clk = std::chrono::steady_clock;

// Entries of earlier runs found in the folder's manifests (an ok one wins).
std::map<std::string, ManifestEntry> earlier_entries(const std::string& dir) {
  std::map<std::string, ManifestEntry> out;
  for (const auto& p : find_manifests(dir)) {
    Manifest m;
    try {
      m = read_manifest(p);
    } catch (const Error& e) {
      log::warn(std::string("resume: ignoring ") + e.what());
      continue;
    }
    for (const auto& e : m.files)
      if (e.status == "ok" || !out.count(e.name)) out[e.name] = e;
  }
  return out;
}

Manifest manifest_header(const Catalog& cat, const std::vector<int>& shards, const CatalogJob& job) {
  Manifest m;
  m.shard = job.shard.index;
  m.shards = job.shard.count;
  m.catalog_digest = cat.digest();
  m.catalog_points = cat.points();
  m.model_digest = job.model_digest;
  for (const auto& f : cat.files) m.catalog.push_back(f.name);
  m.catalog_shard = shards;
  return m;
}

// Labels one catalog file into the output folder; the manifest entry says how it went.
ManifestEntry label_file(const Catalog& cat, size_t i, const Tiling& tiling, const CatalogJob& job,
                         const Hierarchy& model, const InferConfig& cfg, CatalogJobReport& rep) {
  const CatalogFile& f = cat.files[i];
  ManifestEntry e;
  e.name = f.name;
  e.input = f.path;
  e.output = (fs::path(job.output_dir) / f.name).string();
  e.points = f.points;
  e.input_bytes = f.bytes;
  e.model_digest = job.model_digest;
  const auto t0 = clk::now();
  try {
    CatalogScope scope;
    scope.min_m = cat.min_m;
    scope.max_m = cat.max_m;
    scope.grid = cat.grid;
    if (job.context)
      for (size_t j : context_files(cat, i, tiling)) {
        scope.context.push_back(cat.files[j].path);
        scope.context_before += j < i;
      }
    const InferReport r = run_inference(f.path, e.output, model, cfg, &scope);
    e.status = "ok";
    e.output_bytes = fs::file_size(e.output);
    e.output_digest = file_digest(e.output);
    rep.points += r.points;
    rep.context_read += r.context_read;
    rep.seconds_context += r.seconds_context;
    ++rep.done;
  } catch (const std::exception& ex) {
    e.status = "failed";
    e.error = ex.what();
    log::warn(f.path + ": failed: " + e.error);
    ++rep.failed;
  }
  e.seconds = std::chrono::duration<double>(clk::now() - t0).count();
  return e;
}

void check_output_dir(const Catalog& cat, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) throw Error(dir, "cannot create the output folder");
  for (const auto& f : cat.files)
    if (fs::equivalent(fs::path(f.path).parent_path().empty() ? "." : fs::path(f.path).parent_path(), dir, ec))
      throw Error(dir, "output folder holds the inputs (" + f.name + "); outputs would replace them");
}
}  // namespace

std::string CatalogJobReport::summary() const {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << "catalog: " << files << " files, shard share " << assigned << ": labelled " << done << ", resumed "
    << resumed << ", failed " << failed << "; " << points << " points in " << seconds << " s (context: "
    << context_read << " neighbour points read in " << seconds_context << " s); manifest " << manifest;
  return s.str();
}

std::string checkpoint_digest(const std::string& folder) {
  std::vector<std::string> files;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec))
    if (it->is_regular_file(ec)) files.push_back(it->path().string());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw Error(folder, "empty checkpoint folder");
  return digest_files(files);
}

CatalogJobReport run_catalog(const CatalogJob& job, const Hierarchy& model, const InferConfig& cfg) {
  const auto t0 = clk::now();
  const Catalog cat = build_catalog(expand_inputs(job.inputs));
  check_output_dir(cat, job.output_dir);
  const std::vector<int> shards = assign_shards(cat, job.shard.count);
  const Tiling tiling = make_tiling(inference_voxel_config(model, cfg), cat.min_m.head<2>(), cat.max_m.head<2>());
  CatalogJobReport rep;
  rep.files = cat.files.size();
  rep.manifest = manifest_path(job.output_dir, job.shard.index, job.shard.count);
  log::info("catalog: " + std::to_string(cat.files.size()) + " files, " + std::to_string(cat.points()) +
            " points; shard " + std::to_string(job.shard.index) + "/" + std::to_string(job.shard.count));
  const auto earlier = job.resume ? earlier_entries(job.output_dir) : std::map<std::string, ManifestEntry>{};
  Manifest m = manifest_header(cat, shards, job);
  write_manifest(m, rep.manifest);
  for (size_t i = 0; i < cat.files.size(); ++i) {
    if (shards[i] != job.shard.index) continue;
    ++rep.assigned;
    const CatalogFile& f = cat.files[i];
    auto it = earlier.find(f.name);
    if (it != earlier.end() && entry_complete(it->second, job.model_digest, f.bytes)) {
      ManifestEntry e = it->second;
      e.resumed = true;
      m.files.push_back(e);
      ++rep.resumed;
      log::info(f.name + ": complete (resume)");
    } else {
      log::info(f.name + ": labelling");
      m.files.push_back(label_file(cat, i, tiling, job, model, cfg, rep));
    }
    write_manifest(m, rep.manifest);
  }
  rep.seconds = std::chrono::duration<double>(clk::now() - t0).count();
  return rep;
}

}  // namespace terraseg
