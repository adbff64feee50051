#include "data/core/digest.hpp"

#include <cstdint>
#include <cstdio>
#include <fstream>

#include "data/core/error.hpp"

namespace terraseg {

std::string digest_files(const std::vector<std::string>& paths) {
  uint64_t h = 1469598103934665603ULL;
  std::vector<char> buf(1 << 16);
  for (const auto& p : paths) {
    std::ifstream f(p, std::ios::binary);
    if (!f) throw Error(p, "cannot read file to digest");
    while (f) {
      f.read(buf.data(), static_cast<std::streamsize>(buf.size()));
      std::streamsize n = f.gcount();
      for (std::streamsize i = 0; i < n; ++i) {
        h ^= static_cast<uint8_t>(buf[static_cast<size_t>(i)]);
        h *= 1099511628211ULL;
      }
    }
  }
  char out[32];
  std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(h));
  return std::string("fnv1a64:") + out;
}

}  // namespace terraseg
