// libFuzzer target for the LAS reader (and, for inputs it accepts, the writer):
// any input must either read or throw terraseg::Error; never crash, hang or
// leak. Also checks that what was read writes back and reads identically.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "data/core/error.hpp"
#include "data/io/las_io.hpp"
#include "fuzz_common.hpp"

using namespace terraseg;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string& path = fuzz::input_path(".las");
  if (!fuzz::write_input(path, data, size)) return 0;
  try {
    auto r = las::open_las_reader(path);
    PointCloud chunk;
    size_t total = 0;
    while (size_t n = r->read(chunk, 7)) {
      total += n;
      chunk.validate("fuzz");
    }
    if (total != r->header().point_count) std::abort();
    if (total == 0 || total > 5000) return 0;
    PointCloud c = las::read_las(path);
    if (c.size() != total) std::abort();
    // Write back and re-read: same integer grid and classes.
    const std::string out = path + ".out.las";
    try {
      auto w = las::open_las_writer(out, c, WriteOptions{});
      w->write(c);
      w->close();
    } catch (const Error&) {
      return 0;  // e.g. a class above 31 kept in a legacy format by a crafted file
    }
    PointCloud b = las::read_las(out);
    std::remove(out.c_str());
    if (b.size() != c.size() || b.classification != c.classification || b.rgb != c.rgb) std::abort();
    // Same integer grid (the origin may differ: it follows the new header bounds),
    // wherever the float local coordinate is exact: |local| < 2^23 grid steps
    // (the PointCloud contract; a crafted file can put points anywhere).
    for (size_t i = 0; i < c.size(); ++i)
      for (int a = 0; a < 3; ++a) {
        if (std::fabs(double(c.xyz[i][a]) / c.las.scale[a]) >= 8388608.0) continue;
        if (std::fabs(double(b.xyz[i][a]) / c.las.scale[a]) >= 8388608.0) continue;
        auto g = [&](const PointCloud& p) {
          return std::llround((p.origin[a] - c.las.offset[a]) / c.las.scale[a] + double(p.xyz[i][a]) / c.las.scale[a]);
        };
        if (g(b) != g(c)) std::abort();
      }
  } catch (const Error&) {
  }
  // The WKT parser on raw text.
  (void)las::crs_from_wkt(std::string(reinterpret_cast<const char*>(data), size));
  return 0;
}
