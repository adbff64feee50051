// The JSON manifest of a catalog shard (nlohmann-json): which outputs it
// wrote, with their points, seconds, status, size and digest, and the model
// digest. Written atomically after every file, so a killed shard leaves the
// manifest of what it completed. merge_manifests() lists what is missing.
//
// An output is complete (resume skips it) when its entry says "ok", the
// entry's model digest is the run's, the input's size is unchanged, and the
// output file exists with the recorded size and FNV-1a digest.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace terraseg {

struct ManifestEntry {
  std::string name;    // output file name (= input's)
  std::string input;   // input path
  std::string output;  // output path
  std::string status;  // "ok" or "failed"
  std::string error;   // failed: the one-line error
  uint64_t points = 0, input_bytes = 0, output_bytes = 0;
  double seconds = 0;
  std::string output_digest, model_digest;
  bool resumed = false;  // complete from an earlier run, not recomputed
};

struct Manifest {
  int shard = 0, shards = 1;
  std::string catalog_digest, model_digest;
  uint64_t catalog_points = 0;
  std::vector<std::string> catalog;    // every file name of the catalog
  std::vector<int> catalog_shard;      // shard of each (same order)
  std::vector<ManifestEntry> files;    // this shard's outputs, in processing order
};

void write_manifest(const Manifest& m, const std::string& path);  // atomic
Manifest read_manifest(const std::string& path);
// "<dir>/manifest-<I>-of-<N>.json"
std::string manifest_path(const std::string& dir, int shard, int shards);
// Every manifest-*.json of a folder, sorted.
std::vector<std::string> find_manifests(const std::string& dir);

// Digest of one file (FNV-1a 64, "fnv1a64:<hex>").
std::string file_digest(const std::string& path);
// See the header: whether `e` describes a complete output for this run.
bool entry_complete(const ManifestEntry& e, const std::string& model_digest, uint64_t input_bytes);

struct MergeReport {
  Manifest merged;                   // shard 0 of 1, every entry found
  std::vector<std::string> missing;  // catalog names without an ok entry
  std::vector<std::string> failed;   // names whose latest entry failed
  std::vector<std::string> broken;   // ok entries whose output is absent or of another size
  bool complete() const { return missing.empty() && failed.empty() && broken.empty(); }
};
// All manifests must describe the same catalog (digest); for a name found in
// several, an ok entry wins. verify_digests: re-read the outputs too.
MergeReport merge_manifests(const std::vector<std::string>& paths, bool verify_digests);

}  // namespace terraseg
