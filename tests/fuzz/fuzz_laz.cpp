// libFuzzer target for the LAZ decoder (data/io/laz_*): any input must read
// or throw terraseg::Error, never crash, hang or leak. What reads must
// re-encode to LAZ and decode back to the same records.
#include <cstdint>
#include <cstdlib>
#include <string>
#include <vector>

#include "data/core/error.hpp"
#include "data/io/las_io.hpp"
#include "data/io/las_transcode.hpp"
#include "fuzz_common.hpp"

using namespace terraseg;

namespace {
std::vector<uint8_t> records(const std::string& path) {
  las::RecordReader r(path);
  if (r.count() > 20000) return {};
  std::vector<uint8_t> b(static_cast<size_t>(r.count()) * r.record_length());
  r.read(b.data(), static_cast<size_t>(r.count()));
  return b;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string& path = fuzz::input_path(".laz");
  if (!fuzz::write_input(path, data, size)) return 0;
  try {
    auto r = las::open_las_reader(path);
    PointCloud chunk;
    uint64_t total = 0;
    while (size_t n = r->read(chunk, 7)) {
      total += n;
      chunk.validate("fuzz");
    }
    if (total != r->header().point_count) std::abort();
    if (total == 0 || total > 20000) return 0;
    const std::vector<uint8_t> a = records(path);
    const std::string out = path + ".out.laz";
    las::transcode(path, out, nullptr);
    const std::vector<uint8_t> b = records(out);
    std::remove(out.c_str());
    if (a != b) std::abort();
  } catch (const Error&) {
  }
  return 0;
}
