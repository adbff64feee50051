#include "fusion/ground_model.hpp"

#include <stdlib.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "data/core/subprocess.hpp"
#include "data/io/io.hpp"

namespace terraseg::fusion {
namespace {

// A private folder under $TMPDIR (else /tmp), removed with everything in it.
class ScratchFolder {
 public:
  ScratchFolder() {
    const char* t = std::getenv("TMPDIR");
    std::string tmpl = std::string(t && *t ? t : "/tmp") + "/terraseg-fuse-ground-XXXXXX";
    if (!mkdtemp(tmpl.data())) throw Error(tmpl, std::string("cannot create a scratch folder: ") + std::strerror(errno));
    path_ = tmpl;
  }
  ~ScratchFolder() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// The last non-empty line of a program's stderr, the scratch path replaced by `name`.
std::string last_line(std::string err, const std::string& scratch, const std::string& name) {
  while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
  std::string line = err.substr(err.find_last_of('\n') == std::string::npos ? 0 : err.find_last_of('\n') + 1);
  for (size_t at; (at = line.find(scratch)) != std::string::npos;) line.replace(at, scratch.size(), name);
  return line.empty() ? std::string("no message") : line;
}

}  // namespace

GroundModel infer_ground_model(const std::string& infer_binary, const std::string& checkpoint, int ground_class) {
  return [=](const PointCloud& cloud, const std::string& name) -> GroundMask {
    log::info(name + ": ground from the model (" + (checkpoint.empty() ? std::string("default checkpoint") : checkpoint) +
              ", through terraseg-infer)");
    ScratchFolder dir;
    const std::string in = dir.file("cloud.las"), out = dir.file("labelled.las");
    write_cloud(cloud, in);
    std::vector<std::string> args{"--quiet", "--input", in, "--output", out};
    if (!checkpoint.empty()) args.insert(args.end(), {"--checkpoint", checkpoint});
    const ProcessResult r = run_process(infer_binary, args, dir.file("stderr.txt"));
    if (r.exit_code != 0)
      throw Error(name, "ground by the model failed (terraseg-infer exit " + std::to_string(r.exit_code) +
                            "): " + last_line(r.err, in, name));
    const PointCloud labelled = read_cloud(out);
    if (labelled.size() != cloud.size() || !labelled.has_classification())
      throw Error(name, "ground by the model: terraseg-infer returned " + std::to_string(labelled.size()) +
                            " labelled points for " + std::to_string(cloud.size()));
    GroundMask mask(cloud.size());
    for (size_t i = 0; i < mask.size(); ++i) mask[i] = labelled.classification[i] == ground_class;
    return mask;
  };
}

}  // namespace terraseg::fusion
