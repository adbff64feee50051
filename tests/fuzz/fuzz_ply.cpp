// libFuzzer target for the PLY reader (and, for inputs it accepts, the writer).
#include <cstdint>
#include <cstdlib>
#include <string>

#include "data/core/error.hpp"
#include "data/io/ply_io.hpp"
#include "fuzz_common.hpp"

using namespace terraseg;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string& path = fuzz::input_path(".ply");
  if (!fuzz::write_input(path, data, size)) return 0;
  try {
    auto r = ply::open_ply_reader(path, true);
    PointCloud chunk;
    size_t total = 0;
    while (size_t n = r->read(chunk, 5)) {
      total += n;
      chunk.validate("fuzz");
    }
    if (total != r->header().point_count) std::abort();
    (void)ply::ply_face_count(path);
    if (total == 0 || total > 5000) return 0;
    PointCloud c = ply::read_ply(path);
    if (c.size() != total) std::abort();
    const std::string out = path + ".out.ply";
    auto w = ply::open_ply_writer(out, c, WriteOptions{}, static_cast<int64_t>(c.size()));
    w->write(c);
    w->close();
    PointCloud b = ply::read_ply(out);
    std::remove(out.c_str());
    if (b.size() != c.size() || b.classification != c.classification || b.rgb != c.rgb) std::abort();
  } catch (const Error&) {
  }
  return 0;
}
