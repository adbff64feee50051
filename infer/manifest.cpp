#include "infer/manifest.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"
#include "data/core/digest.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace terraseg {

void to_json(json& j, const ManifestEntry& e) {
  j = json{{"name", e.name},
           {"input", e.input},
           {"output", e.output},
           {"status", e.status},
           {"points", e.points},
           {"seconds", e.seconds},
           {"input_bytes", e.input_bytes},
           {"output_bytes", e.output_bytes},
           {"output_digest", e.output_digest},
           {"model_digest", e.model_digest},
           {"resumed", e.resumed}};
  if (!e.error.empty()) j["error"] = e.error;
}

void from_json(const json& j, ManifestEntry& e) {
  j.at("name").get_to(e.name);
  j.at("status").get_to(e.status);
  e.input = j.value("input", "");
  e.output = j.value("output", "");
  e.error = j.value("error", "");
  e.points = j.value("points", uint64_t(0));
  e.seconds = j.value("seconds", 0.0);
  e.input_bytes = j.value("input_bytes", uint64_t(0));
  e.output_bytes = j.value("output_bytes", uint64_t(0));
  e.output_digest = j.value("output_digest", "");
  e.model_digest = j.value("model_digest", "");
  e.resumed = j.value("resumed", false);
}

void write_manifest(const Manifest& m, const std::string& path) {
  json j{{"shard", m.shard},
         {"shards", m.shards},
         {"catalog_digest", m.catalog_digest},
         {"catalog_points", m.catalog_points},
         {"model_digest", m.model_digest},
         {"catalog", m.catalog},
         {"catalog_shard", m.catalog_shard},
         {"files", m.files}};
  AtomicFile out(path);
  {
    std::ofstream f(out.temp_path());
    f << j.dump(1) << "\n";
    if (!f) throw Error(path, "cannot write the manifest");
  }
  out.commit();
}

Manifest read_manifest(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Error(path, "cannot read the manifest");
  try {
    const json j = json::parse(f);
    Manifest m;
    j.at("shard").get_to(m.shard);
    j.at("shards").get_to(m.shards);
    j.at("catalog_digest").get_to(m.catalog_digest);
    m.catalog_points = j.value("catalog_points", uint64_t(0));
    m.model_digest = j.value("model_digest", "");
    j.at("catalog").get_to(m.catalog);
    m.catalog_shard = j.value("catalog_shard", std::vector<int>{});
    j.at("files").get_to(m.files);
    return m;
  } catch (const json::exception& e) {
    throw Error(path, std::string("not a terraseg manifest: ") + e.what());
  }
}

std::string manifest_path(const std::string& dir, int shard, int shards) {
  return (fs::path(dir) / ("manifest-" + std::to_string(shard) + "-of-" + std::to_string(shards) + ".json")).string();
}

std::vector<std::string> find_manifests(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string n = it->path().filename().string();
    if (n.rfind("manifest-", 0) == 0 && it->path().extension() == ".json") out.push_back(it->path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string file_digest(const std::string& path) { return digest_files({path}); }

bool entry_complete(const ManifestEntry& e, const std::string& model_digest, uint64_t input_bytes) {
  if (e.status != "ok" || e.model_digest != model_digest || e.input_bytes != input_bytes || e.output.empty())
    return false;
  std::error_code ec;
  if (!fs::is_regular_file(e.output, ec) || fs::file_size(e.output, ec) != e.output_bytes || ec) return false;
  return file_digest(e.output) == e.output_digest;
}

namespace {
bool output_present(const ManifestEntry& e, bool verify_digests) {
  std::error_code ec;
  if (!fs::is_regular_file(e.output, ec) || fs::file_size(e.output, ec) != e.output_bytes || ec) return false;
  return !verify_digests || file_digest(e.output) == e.output_digest;
}
}  // namespace

MergeReport merge_manifests(const std::vector<std::string>& paths, bool verify_digests) {
  if (paths.empty()) throw Error("manifests", "none given (no manifest-*.json found)");
  MergeReport r;
  std::map<std::string, ManifestEntry> by_name;
  for (size_t k = 0; k < paths.size(); ++k) {
    const Manifest m = read_manifest(paths[k]);
    if (k == 0) {
      r.merged.catalog_digest = m.catalog_digest;
      r.merged.catalog_points = m.catalog_points;
      r.merged.model_digest = m.model_digest;
      r.merged.catalog = m.catalog;
      r.merged.catalog_shard = m.catalog_shard;
    } else if (m.catalog_digest != r.merged.catalog_digest) {
      throw Error(paths[k], "describes another catalog than " + paths[0] + " (catalog digests differ)");
    }
    for (const auto& e : m.files) {
      auto it = by_name.find(e.name);
      if (it == by_name.end() || (it->second.status != "ok" && e.status == "ok")) by_name[e.name] = e;
    }
  }
  r.merged.catalog_shard.assign(r.merged.catalog.size(), 0);
  for (const auto& name : r.merged.catalog) {
    auto it = by_name.find(name);
    if (it == by_name.end()) {
      r.missing.push_back(name);
      continue;
    }
    if (it->second.status != "ok")
      r.failed.push_back(name);
    else if (!output_present(it->second, verify_digests))
      r.broken.push_back(name);
    r.merged.files.push_back(it->second);
  }
  return r;
}

}  // namespace terraseg
