// terraseg-manifest --output-dir D | --manifest F... [--merged OUT.json] [--verify]
// Merges the manifests of a catalog job's shards (infer/manifest.hpp) and
// says what is missing: exit 0 when every file of the catalog has a complete
// output, 1 otherwise (names of the missing / failed / broken ones on stdout).
#include <iostream>

#include "data/cli/cli_util.hpp"
#include "data/core/log.hpp"
#include "data/core/output_paths.hpp"
#include "infer/manifest.hpp"

using namespace terraseg;

namespace {
void list(const char* what, const std::vector<std::string>& names) {
  for (const auto& n : names) std::cout << what << " " << n << "\n";
}
}  // namespace

int main(int argc, char** argv) {
  return cli::run("terraseg-manifest", [&]() -> int {
    CLI::App app{"Merge the manifests of a sharded catalog job and report the outputs still missing"};
    app.name("terraseg-manifest");
    std::string dir, merged;
    std::vector<std::string> manifests;
    bool verify = false, quiet = false;
    app.add_option("--output-dir", dir, "the job's output folder (its manifest-*.json files)");
    app.add_option("--manifest", manifests, "manifest files (instead of / besides --output-dir)");
    app.add_option("--merged", merged, "write the merged manifest here (JSON)");
    app.add_flag("--verify", verify, "re-read every output and compare its digest (default: sizes only)");
    app.add_flag("--quiet,-q", quiet, "no progress on stderr");
    if (int rc = cli::parse(app, argc, argv); rc >= 0) return rc;
    log::set_quiet(quiet);
    if (!dir.empty())
      for (const auto& m : find_manifests(dir)) manifests.push_back(m);
    if (manifests.empty()) throw Error(dir.empty() ? "terraseg-manifest" : dir, "no manifest-*.json to merge");
    check_outputs(manifests, {merged});
    const MergeReport r = merge_manifests(manifests, verify);
    if (!merged.empty()) write_manifest(r.merged, merged);
    size_t ok = 0;
    uint64_t points = 0;
    double seconds = 0;
    for (const auto& e : r.merged.files)
      if (e.status == "ok") {
        ++ok;
        points += e.points;
        seconds += e.seconds;
      }
    ok -= r.broken.size();
    list("missing", r.missing);
    list("failed", r.failed);
    list("broken", r.broken);
    std::cout << "catalog " << r.merged.catalog_digest << ": " << r.merged.catalog.size() << " files, " << ok
              << " complete, " << r.missing.size() << " missing, " << r.failed.size() << " failed, "
              << r.broken.size() << " broken; " << points << " points, " << seconds << " s of labelling in "
              << manifests.size() << " manifest(s)\n";
    return r.complete() ? 0 : 1;
  });
}
