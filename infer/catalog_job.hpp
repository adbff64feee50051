// One shard of a catalog job (terraseg-infer --output-dir): index the
// catalog, take this shard's files, label each with its neighbours as
// context (infer/runner.hpp CatalogScope), write "<output_dir>/<name>"
// atomically and the shard's manifest after every file (infer/manifest.hpp).
// With resume, files whose outputs are complete by any manifest of the
// folder are skipped; the others are recomputed (same bytes: the run is
// deterministic and a file's result does not depend on the sharding).
// A file that fails is recorded as failed and the shard goes on.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "infer/catalog.hpp"
#include "infer/runner.hpp"

namespace terraseg {

struct CatalogJob {
  std::vector<std::string> inputs;  // files, folders, globs (expand_inputs)
  std::string output_dir;
  Shard shard;
  bool resume = false;
  bool context = true;  // read the neighbours' points in the halo band
  std::string model_digest;
};

struct CatalogJobReport {
  size_t files = 0, assigned = 0, done = 0, resumed = 0, failed = 0;
  uint64_t points = 0;          // points of the files labelled now
  uint64_t context_read = 0;    // points streamed from neighbours for them
  double seconds = 0, seconds_context = 0;
  std::string manifest;
  std::string summary() const;
};

CatalogJobReport run_catalog(const CatalogJob& job, const Hierarchy& model, const InferConfig& cfg);

// Digest of a checkpoint folder's files (sorted by name).
std::string checkpoint_digest(const std::string& folder);

}  // namespace terraseg
