#include "data/core/atomic_file.hpp"

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "data/core/error.hpp"

namespace terraseg {
namespace {
std::atomic<unsigned> g_counter{0};
}

AtomicFile::AtomicFile(std::string final_path) : final_(std::move(final_path)) {
  if (final_.empty()) throw Error("output", "empty output path");
  temp_ = final_ + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(g_counter++);
  auto dir = std::filesystem::path(final_).parent_path();
  if (!dir.empty() && !std::filesystem::is_directory(dir))
    throw Error(final_, "output folder does not exist: " + dir.string());
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove_all(temp_, ec);
  }
}

void AtomicFile::commit() {
  if (committed_) return;
  if (std::rename(temp_.c_str(), final_.c_str()) != 0) {
    std::string why = std::strerror(errno);
    std::error_code ec;
    std::filesystem::remove_all(temp_, ec);
    throw Error(final_, "cannot write output: " + why);
  }
  committed_ = true;
}

}  // namespace terraseg
