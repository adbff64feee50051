#include "data/core/output_paths.hpp"

#include <filesystem>
#include <system_error>

#include "data/core/error.hpp"

namespace fs = std::filesystem;

namespace terraseg {

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ea, eb;
  if (fs::exists(a, ea) && fs::exists(b, eb)) {
    std::error_code ec;
    const bool eq = fs::equivalent(a, b, ec);
    if (!ec) return eq;
  }
  std::error_code ec1, ec2;
  const fs::path pa = fs::weakly_canonical(fs::absolute(a), ec1), pb = fs::weakly_canonical(fs::absolute(b), ec2);
  return !ec1 && !ec2 && pa == pb;
}

void require_output_folder(const std::string& path) {
  const fs::path dir = fs::path(path).parent_path();
  if (!dir.empty() && !fs::is_directory(dir)) throw Error(path, "output folder does not exist: " + dir.string());
}

void check_outputs(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs,
                   bool allow_in_place, const std::string& in_place_flag) {
  for (const auto& out : outputs) {
    if (out.empty()) continue;
    if (!allow_in_place)
      for (const auto& in : inputs)
        if (!in.empty() && same_file(out, in))
          throw Error(out, "is also an input (" + in + "); inputs are never overwritten" +
                               (in_place_flag.empty() ? std::string()
                                                      : " (pass " + in_place_flag + " to replace it)"));
    require_output_folder(out);
  }
}

}  // namespace terraseg
