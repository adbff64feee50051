// Writes a small seed corpus for the fuzzers: LAS files of every supported
// point format and version (extra bytes, WKT, EVLR), PLY files in every
// encoding, LAZ files of every point format (several chunks), and, when the
// real data is given, the first points of each real file re-written small
// and the small real LAZ files.
// Usage: make_seeds LAS_DIR PLY_DIR LAZ_DIR [REAL_DATA_DIR]
#include <cstdio>
#include <filesystem>
#include <string>

#include "data/core/error.hpp"
#include "data/io/las_io.hpp"
#include "data/io/ply_io.hpp"

using namespace terraseg;
namespace fs = std::filesystem;

static PointCloud small_cloud(size_t n, bool rgb, bool nir) {
  PointCloud c;
  c.origin = {770500, 6277550, 40};
  c.resize(n);
  c.classification.resize(n);
  c.intensity.resize(n);
  c.return_number.assign(n, 1);
  c.number_of_returns.assign(n, 1);
  c.gps_time.resize(n);
  if (rgb) c.rgb.resize(n);
  if (nir) c.nir.resize(n);
  for (size_t i = 0; i < n; ++i) {
    c.xyz[i] = {float(i) * 0.5f, float(i % 3), float(i) * 0.01f};
    c.classification[i] = static_cast<uint8_t>(1 + i % 6);
    c.intensity[i] = static_cast<uint16_t>(i * 100);
    c.gps_time[i] = 1000.0 + i;
    if (rgb) c.rgb[i] = {uint16_t(i * 257), uint16_t(65535 - i), 7};
    if (nir) c.nir[i] = uint16_t(i);
  }
  return c;
}

static void las_out(const PointCloud& c, const std::string& path, int fmt, int minor) {
  WriteOptions o;
  o.las_point_format = fmt;
  o.las_version_minor = static_cast<uint8_t>(minor);
  o.laz_chunk_size = 3;
  auto w = las::open_las_writer(path, c, o);
  w->write(c);
  w->close();
}

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: make_seeds LAS_DIR PLY_DIR LAZ_DIR [REAL_DATA_DIR]\n");
    return 2;
  }
  const std::string ld = argv[1], pd = argv[2], zd = argv[3];
  fs::create_directories(ld);
  fs::create_directories(pd);
  fs::create_directories(zd);
  try {
    for (int fmt : {0, 1, 2, 3, 6, 7, 8})
      for (int minor : {2, 3, 4}) {
        if (fmt >= 6 && minor < 4) continue;
        PointCloud c = small_cloud(5, fmt == 2 || fmt == 3 || fmt >= 7, fmt == 8);
        las_out(c, ld + "/f" + std::to_string(fmt) + "_1" + std::to_string(minor) + ".las", fmt, minor);
        las_out(c, zd + "/f" + std::to_string(fmt) + "_1" + std::to_string(minor) + ".laz", fmt, minor);
      }
    PointCloud x = small_cloud(4, true, false);
    x.add_extra("hag", 4, "height").scale = 0.01;
    x.add_extra("conf", 9);
    x.crs.wkt = "PROJCS[\"NAD83 / Oregon GIC Lambert (ft)\",UNIT[\"foot\",0.3048],AUTHORITY[\"EPSG\",\"2992\"]]";
    LasVlr ev;
    ev.user_id = "seed";
    ev.record_id = 1;
    ev.extended = true;
    ev.data.assign(10, 1);
    x.las.vlrs.push_back(ev);
    las_out(x, ld + "/extra_wkt_evlr.las", -1, 4);
    las_out(x, zd + "/extra_wkt_evlr.laz", -1, 4);
    PointCloud p = small_cloud(6, true, false);
    p.add_extra("nx", 9);
    for (bool bin : {true, false})
      for (bool dbl : {true, false}) {
        WriteOptions o;
        o.ply_binary = bin;
        o.ply_double = dbl;
        auto w = ply::open_ply_writer(pd + "/p" + std::to_string(bin) + std::to_string(dbl) + ".ply", p, o, -1);
        w->write(p);
        w->close();
      }
    std::FILE* f = std::fopen((pd + "/faces_be.ply").c_str(), "wb");
    const char* h =
        "ply\nformat binary_big_endian 1.0\ncomment seed\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar label\n"
        "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
    std::fwrite(h, 1, std::strlen(h), f);
    const unsigned char v[3][16] = {{0x3f, 0x80, 0, 0, 0x40, 0, 0, 0, 0x40, 0x40, 0, 0, 1, 2, 3, 2},
                                    {0x40, 0x80, 0, 0, 0x40, 0xa0, 0, 0, 0x40, 0xc0, 0, 0, 4, 5, 6, 6},
                                    {0x40, 0xe0, 0, 0, 0x41, 0, 0, 0, 0x41, 0x10, 0, 0, 7, 8, 9, 5}};
    for (const auto& r : v) std::fwrite(r, 1, 16, f);
    const unsigned char face[13] = {3, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 2};
    std::fwrite(face, 1, 13, f);
    std::fclose(f);
    if (argc > 4) {
      int k = 0;
      for (const auto& e : fs::recursive_directory_iterator(argv[4])) {
        if (!e.is_regular_file()) continue;
        const std::string s = e.path().string(), ext = e.path().extension().string();
        try {
          if (ext == ".laz" && e.file_size() < 40000) {
            fs::copy_file(s, zd + "/real" + std::to_string(k++) + ".laz", fs::copy_options::overwrite_existing);
          } else if (ext == ".las") {
            auto r = las::open_las_reader(s);
            PointCloud c;
            r->read(c, 8);
            auto w = las::open_las_writer(ld + "/real" + std::to_string(k++) + ".las", c, WriteOptions{});
            w->write(c);
            w->close();
          } else if (ext == ".ply") {
            auto r = ply::open_ply_reader(s, false);
            PointCloud c;
            r->read(c, 8);
            auto w = ply::open_ply_writer(pd + "/real" + std::to_string(k++) + ".ply", c, WriteOptions{}, -1);
            w->write(c);
            w->close();
          }
        } catch (const Error& err) {
          std::fprintf(stderr, "seed skipped: %s\n", err.what());
        }
      }
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "make_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
