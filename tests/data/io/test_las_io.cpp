// LAS reader/writer: formats, versions, fields, extra bytes, CRS/units,
// streaming, failing writes and every bad-input case (corrupt files are made
// in a TempDir from generated files or the real LAZ sample).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "data/io/las_io.hpp"
#include "data/test_io_util.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::test;
namespace fs = std::filesystem;

namespace {

void expect_same_points(const PointCloud& a, const PointCloud& b, const Eigen::Vector3d& scale,
                        const Eigen::Vector3d& offset) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(grid(a, i, scale, offset), grid(b, i, scale, offset)) << "point " << i;
  }
}

std::string one_line_error(const std::string& path) {
  std::string m = error_of([&] { read_cloud(path); });
  EXPECT_FALSE(m.empty()) << path << " was read without error";
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  EXPECT_NE(m.find(path), std::string::npos) << "error does not name the file: " << m;
  return m;
}

}  // namespace

TEST(LasIo, RoundTripEveryFormatAndVersion) {
  TempDir t;
  for (int fmt : {0, 1, 2, 3, 6, 7, 8}) {
    for (int minor : {2, 3, 4}) {
      if (fmt >= 6 && minor < 4) continue;
      PointCloud c = make_cloud(1000, 7 + fmt, fmt == 2 || fmt == 3 || fmt >= 7, fmt == 8, fmt != 0 && fmt != 2);
      if (fmt < 6)
        for (auto& k : c.classification) k &= 31;
      for (auto& r : c.return_number) r = std::min<uint8_t>(r, 7);
      WriteOptions o;
      o.las_point_format = fmt;
      o.las_version_minor = static_cast<uint8_t>(minor);
      const std::string p = t.file("f" + std::to_string(fmt) + "_" + std::to_string(minor) + ".las");
      write_cloud(c, p, o);
      PointCloud r = read_cloud(p);
      ASSERT_TRUE(r.las.valid);
      EXPECT_EQ(r.las.point_format, fmt);
      EXPECT_EQ(r.las.version_minor, minor);
      EXPECT_DOUBLE_EQ(r.las.scale.x(), 0.001);
      expect_same_points(c, r, r.las.scale, r.las.offset);
      EXPECT_EQ(r.classification, c.classification);
      EXPECT_EQ(r.intensity, c.intensity);
      EXPECT_EQ(r.return_number, c.return_number);
      EXPECT_EQ(r.point_source_id, c.point_source_id);
      EXPECT_EQ(r.user_data, c.user_data);
      if (fmt >= 6) {
        EXPECT_EQ(r.flags, c.flags);
        EXPECT_EQ(r.number_of_returns, c.number_of_returns);
        EXPECT_EQ(r.scan_angle, c.scan_angle);
      } else {
        // Legacy formats: 3 class flags + scan direction + edge; degrees for the scan angle.
        for (size_t i = 0; i < c.size(); ++i) ASSERT_EQ(r.flags[i], c.flags[i] & 0xC7);
      }
      EXPECT_EQ(r.has_rgb(), !c.rgb.empty());
      if (!c.rgb.empty()) EXPECT_EQ(r.rgb, c.rgb);
      if (!c.nir.empty()) EXPECT_EQ(r.nir, c.nir);
      if (!c.gps_time.empty()) EXPECT_EQ(r.gps_time, c.gps_time);
      EXPECT_TRUE(r.gps_time.empty() == c.gps_time.empty());
      // Rewriting the read cloud reproduces the file byte for byte.
      const std::string p2 = t.file("again.las");
      write_cloud(r, p2);
      EXPECT_EQ(slurp_file(p), slurp_file(p2)) << "format " << fmt << " 1." << minor;
    }
  }
}

TEST(LasIo, FormatChosenFromColumns) {
  TempDir t;
  PointCloud a = make_cloud(10, 1, false, false);
  PointCloud b = make_cloud(10, 1, true, false);
  PointCloud c = make_cloud(10, 1, true, true);
  write_cloud(a, t.file("a.las"));
  write_cloud(b, t.file("b.las"));
  write_cloud(c, t.file("c.las"));
  EXPECT_EQ(open_reader(t.file("a.las"))->header().point_format, 6);
  EXPECT_EQ(open_reader(t.file("b.las"))->header().point_format, 7);
  EXPECT_EQ(open_reader(t.file("c.las"))->header().point_format, 8);
  EXPECT_EQ(open_reader(t.file("c.las"))->header().version, "1.4");
}

TEST(LasIo, HeaderBoundsAndCountsByReturn) {
  TempDir t;
  PointCloud c = make_cloud(500, 3);
  write_cloud(c, t.file("a.las"));
  std::string s = slurp_file(t.file("a.las"));
  EXPECT_EQ(peek<uint64_t>(s, 247), 500u);
  uint64_t by_ret = 0;
  for (int r = 0; r < 15; ++r) by_ret += peek<uint64_t>(s, 255 + 8 * r);
  EXPECT_EQ(by_ret, 500u);
  EXPECT_EQ(peek<uint32_t>(s, 107), 0u);  // format 6: legacy count must be 0
  Eigen::Vector3d mn, mx;
  c.bounds(mn, mx);
  EXPECT_NEAR(peek<double>(s, 179), mx.x(), 0.001);
  EXPECT_NEAR(peek<double>(s, 187), mn.x(), 0.001);
  EXPECT_NEAR(peek<double>(s, 219), mn.z(), 0.001);
  // A legacy format in 1.4 keeps the legacy counts.
  WriteOptions o;
  o.las_point_format = 1;
  for (auto& k : c.classification) k &= 31;
  write_cloud(c, t.file("b.las"), o);
  s = slurp_file(t.file("b.las"));
  EXPECT_EQ(peek<uint32_t>(s, 107), 500u);
  CloudHeader h = open_reader(t.file("b.las"))->header();
  EXPECT_TRUE(h.bounds_valid);
  EXPECT_NEAR(h.min.y(), mn.y(), 0.001);
}

TEST(LasIo, ExtraBytesAndVlrsCarriedThrough) {
  TempDir t;
  PointCloud c = make_cloud(200, 5);
  c.add_extra("height_above_ground", 4, "HAG in cm").scale = 0.01;
  c.add_extra("confidence", 9);
  c.add_extra("id", 5);
  auto& e1 = c.extra[0];
  auto& e2 = c.extra[1];
  auto& e3 = c.extra[2];
  for (size_t i = 0; i < c.size(); ++i) {
    e1.values[i] = std::round((i * 0.37 - 20) * 100) / 100;
    e2.values[i] = static_cast<float>(i / 200.0);
    e3.values[i] = static_cast<double>(i * 1000);
  }
  c.crs.wkt = "PROJCS[\"RGF93 v1 / Lambert-93\",UNIT[\"metre\",1],AUTHORITY[\"EPSG\",\"2154\"]]";
  write_cloud(c, t.file("x.las"));
  PointCloud r = read_cloud(t.file("x.las"));
  ASSERT_EQ(r.extra.size(), 3u);
  EXPECT_EQ(r.extra[0].name, "height_above_ground");
  EXPECT_EQ(r.extra[0].description, "HAG in cm");
  EXPECT_EQ(r.extra[0].las_type, 4);
  EXPECT_DOUBLE_EQ(r.extra[0].scale, 0.01);
  for (size_t i = 0; i < c.size(); ++i) {
    ASSERT_NEAR(r.extra[0].values[i], e1.values[i], 1e-9);
    ASSERT_EQ(r.extra[1].values[i], e2.values[i]);
    ASSERT_EQ(r.extra[2].values[i], e3.values[i]);
  }
  EXPECT_EQ(r.crs.epsg, 2154);
  EXPECT_EQ(r.crs.name, "RGF93 v1 / Lambert-93");
  // The WKT went into a LASF_Projection VLR, the extra-bytes VLR is not in las.vlrs.
  ASSERT_EQ(r.las.vlrs.size(), 1u);
  EXPECT_EQ(r.las.vlrs[0].record_id, 2112);
  EXPECT_TRUE(r.las.global_encoding & 16);
  // An added EVLR survives a second round trip.
  LasVlr ev;
  ev.user_id = "terraseg_test";
  ev.record_id = 42;
  ev.description = "big";
  ev.extended = true;
  ev.data.assign(70000, 7);
  r.las.vlrs.push_back(ev);
  write_cloud(r, t.file("y.las"));
  PointCloud r2 = read_cloud(t.file("y.las"));
  ASSERT_EQ(r2.las.vlrs.size(), 2u);
  EXPECT_TRUE(r2.las.vlrs[1].extended);
  EXPECT_EQ(r2.las.vlrs[1].data, ev.data);
  EXPECT_EQ(r2.las.vlrs[1].user_id, "terraseg_test");
  EXPECT_EQ(r2.extra.size(), 3u);
}

TEST(LasIo, ClassAbove31RefusedForLegacyFormats) {
  TempDir t;
  PointCloud c = make_cloud(10, 2);
  c.classification[3] = 64;
  WriteOptions o;
  o.las_point_format = 1;
  std::string m = error_of([&] { write_cloud(c, t.file("a.las"), o); });
  EXPECT_NE(m.find("classification 64"), std::string::npos) << m;
  EXPECT_FALSE(fs::exists(t.file("a.las")));
  EXPECT_EQ(std::distance(fs::directory_iterator(t.path()), fs::directory_iterator()), 0);
}

TEST(LasIo, StreamingReaderChunksMatchWholeRead) {
  TempDir t;
  PointCloud c = make_cloud(10007, 11);
  write_cloud(c, t.file("a.las"));
  PointCloud whole = read_cloud(t.file("a.las"));
  auto r = open_reader(t.file("a.las"));
  EXPECT_EQ(r->header().point_count, 10007u);
  for (int pass = 0; pass < 2; ++pass) {
    PointCloud all = r->header().prototype;
    PointCloud chunk;
    size_t chunks = 0;
    while (size_t n = r->read(chunk, 1000)) {
      EXPECT_LE(n, 1000u);
      EXPECT_EQ(chunk.origin, whole.origin);
      all.append(chunk);
      ++chunks;
    }
    EXPECT_EQ(chunks, 11u);
    ASSERT_EQ(all.size(), whole.size());
    EXPECT_EQ(all.xyz, whole.xyz);
    EXPECT_EQ(all.classification, whole.classification);
    EXPECT_EQ(all.rgb, whole.rgb);
    r->rewind();
  }
}

TEST(LasIo, StreamingWriterPatchesHeaderAndIsAtomic) {
  TempDir t;
  PointCloud c = make_cloud(3000, 12);
  const std::string p = t.file("s.las");
  {
    auto w = open_writer(p, c.empty_like());
    for (size_t s = 0; s < 3000; s += 700) {
      std::vector<size_t> idx;
      for (size_t i = s; i < std::min<size_t>(3000, s + 700); ++i) idx.push_back(i);
      w->write(c.subset(idx));
      EXPECT_FALSE(fs::exists(p)) << "final file must appear only on close";
    }
    w->close();
  }
  PointCloud r = read_cloud(p);
  ASSERT_EQ(r.size(), 3000u);
  expect_same_points(c, r, r.las.scale, r.las.offset);
  EXPECT_EQ(r.classification, c.classification);
  // Destroyed before close: nothing is left behind.
  const std::string q = t.file("unclosed.las");
  {
    auto w = open_writer(q, c);
    w->write(c);
  }
  EXPECT_FALSE(fs::exists(q));
  size_t files = std::distance(fs::directory_iterator(t.path()), fs::directory_iterator());
  EXPECT_EQ(files, 1u);  // only s.las
}

TEST(LasIo, FailingWriteLeavesNoOutput) {
  TempDir t;
  PointCloud c = make_cloud(20000, 13);
  // 1. Output folder missing / not writable.
  EXPECT_FALSE(error_of([&] { write_cloud(c, t.file("missing/a.las")); }).empty());
  EXPECT_FALSE(error_of([&] { write_cloud(c, "/proc/terraseg-io-test.las"); }).empty());
  EXPECT_FALSE(fs::exists("/proc/terraseg-io-test.las"));
  fs::create_directory(t.file("ro"));
  fs::permissions(t.file("ro"), fs::perms::owner_read | fs::perms::owner_exec);
  if (geteuid() != 0) {
    EXPECT_FALSE(error_of([&] { write_cloud(c, t.file("ro/a.las")); }).empty());
    EXPECT_FALSE(fs::exists(t.file("ro/a.las")));
  }
  fs::permissions(t.file("ro"), fs::perms::owner_all);
  // 2. A point that does not fit the scale/offset: error mid-write, no file.
  PointCloud bad = c;
  bad.xyz[15000].x() = 4e6f;
  std::string m = error_of([&] { write_cloud(bad, t.file("b.las")); });
  EXPECT_NE(m.find("does not fit"), std::string::npos) << m;
  EXPECT_FALSE(fs::exists(t.file("b.las")));
  // 3. The disk fills up mid-write (file size limit in a child process).
  pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    signal(SIGXFSZ, SIG_IGN);
    struct rlimit rl = {100000, 100000};
    setrlimit(RLIMIT_FSIZE, &rl);
    int code = 3;
    try {
      write_cloud(c, t.file("full.las"));
      code = 1;  // should not succeed
    } catch (const Error& e) {
      code = std::string(e.what()).find("full.las") != std::string::npos ? 0 : 2;
    }
    _exit(code);
  }
  int st = 0;
  waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 0);
  EXPECT_FALSE(fs::exists(t.file("full.las")));
  for (const auto& e : fs::directory_iterator(t.path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

TEST(LasIo, BadInputsGiveOneLineErrors) {
  TempDir t;
  PointCloud c = make_cloud(100, 21);
  write_cloud(c, t.file("good.las"));
  const std::string good = slurp_file(t.file("good.las"));
  const uint32_t data_off = peek<uint32_t>(good, 96);

  auto variant = [&](const std::string& name, std::string bytes) {
    spit_file(t.file(name), bytes);
    return t.file(name);
  };
  // Truncated in the header, and in the points.
  EXPECT_NE(one_line_error(variant("trunc_header.las", good.substr(0, 100))).find("truncated"), std::string::npos);
  EXPECT_NE(one_line_error(variant("trunc_points.las", good.substr(0, data_off + 30 * 50 + 7))).find("header says 100 points"),
            std::string::npos);
  EXPECT_NE(one_line_error(variant("empty.las", "")).find("truncated"), std::string::npos);
  // Wrong signature.
  {
    std::string s = good;
    s[3] = 'X';
    EXPECT_NE(one_line_error(variant("sig.las", s)).find("signature"), std::string::npos);
  }
  // Count contradicted by the size.
  {
    std::string s = good;
    patch<uint64_t>(s, 247, 1000000);
    std::string m = one_line_error(variant("count.las", s));
    EXPECT_NE(m.find("header says 1000000 points"), std::string::npos) << m;
  }
  // Unsupported point formats.
  for (int f : {4, 5, 9, 10, 11, 31}) {
    std::string s = good;
    s[104] = static_cast<char>(f);
    std::string m = one_line_error(variant("fmt" + std::to_string(f) + ".las", s));
    EXPECT_NE(m.find("unsupported point format " + std::to_string(f)), std::string::npos) << m;
  }
  // Absurd scale (float local coordinates could not hold such a grid).
  {
    std::string s = good;
    patch<double>(s, 131, 1e-47);
    EXPECT_NE(one_line_error(variant("scale.las", s)).find("scale"), std::string::npos);
  }
  // Unsupported version.
  {
    std::string s = good;
    s[25] = 9;
    EXPECT_NE(one_line_error(variant("ver.las", s)).find("version"), std::string::npos);
  }
  // Record length shorter than the format.
  {
    std::string s = good;
    patch<uint16_t>(s, 105, 20);
    EXPECT_NE(one_line_error(variant("reclen.las", s)).find("record length"), std::string::npos);
  }
  // VLR running into the points.
  {
    std::string s = good;
    patch<uint32_t>(s, 100, 5);
    EXPECT_NE(one_line_error(variant("vlr.las", s)).find("VLR"), std::string::npos);
  }
  // Zero points: read_cloud refuses, the streaming reader reports 0.
  {
    PointCloud z = c.empty_like();
    write_cloud(z, t.file("zero.las"));
    EXPECT_NE(one_line_error(t.file("zero.las")).find("no points"), std::string::npos);
    auto r = open_reader(t.file("zero.las"));
    EXPECT_EQ(r->header().point_count, 0u);
    PointCloud ch;
    EXPECT_EQ(r->read(ch, 100), 0u);
  }
  // LAZ: compressed format bit, and the .laz extension.
  {
    std::string s = good;
    s[104] = static_cast<char>(6 | 0x80);
    std::string m = one_line_error(variant("compressed.las", s));
    EXPECT_NE(m.find("LAZ"), std::string::npos) << m;
    EXPECT_NE(m.find("laszip"), std::string::npos) << m;
    // A plain LAS named .laz is read as what it is.
    EXPECT_EQ(detect_format(variant("plain.laz", good)), FileFormat::laz);
    EXPECT_EQ(read_cloud(t.file("plain.laz")).size(), read_cloud(t.file("good.las")).size());
  }
  // Not a file at all.
  EXPECT_NE(one_line_error(t.file("nothing.las")).find("not found"), std::string::npos);
}

TEST(LasIo, RealLazReadsLikeItsLasTwin) {
  TERRASEG_REQUIRE_REAL_DATA();
  const std::string p = real_file("laz/77050_627755.laz");
  EXPECT_EQ(detect_format(p), FileFormat::laz);
  const PointCloud z = read_cloud(p), l = read_cloud(real_file("montpellier/77050_627755.las"));
  ASSERT_EQ(z.size(), l.size());
  EXPECT_EQ(z.origin, l.origin);
  EXPECT_EQ(z.xyz, l.xyz);
  EXPECT_EQ(z.classification, l.classification);
  EXPECT_EQ(z.rgb, l.rgb);
  EXPECT_EQ(z.nir, l.nir);
  EXPECT_EQ(z.gps_time, l.gps_time);
  EXPECT_EQ(z.crs.epsg, l.crs.epsg);
  // Renamed to .las, the laszip record still says how to decode it.
  TempDir t;
  fs::copy_file(p, t.file("x.las"));
  EXPECT_EQ(read_cloud(t.file("x.las")).xyz, z.xyz);
}

TEST(LasIo, CrsUnitsFromWktAndGeoTiff) {
  using las::crs_from_wkt;
  Crs a = crs_from_wkt(
      "PROJCS[\"NAD83 / Oregon GIC Lambert (ft)\",GEOGCS[\"NAD83\",UNIT[\"degree\",0.0174532925199433]],"
      "UNIT[\"foot\",0.3048,AUTHORITY[\"EPSG\",\"9002\"]],AUTHORITY[\"EPSG\",\"2992\"]]");
  EXPECT_EQ(a.horizontal_units, LinearUnit::foot_international);
  EXPECT_EQ(a.vertical_units, LinearUnit::foot_international);
  EXPECT_EQ(a.epsg, 2992);
  Crs b = crs_from_wkt(
      "COMPD_CS[\"x\",PROJCS[\"NAD83 / Texas North (ftUS)\",UNIT[\"US survey foot\",0.304800609601219]],"
      "VERT_CS[\"NAVD88\",UNIT[\"metre\",1]]]");
  EXPECT_EQ(b.horizontal_units, LinearUnit::foot_us);
  EXPECT_EQ(b.vertical_units, LinearUnit::metre);
  EXPECT_EQ(b.name, "x");
  Crs c = crs_from_wkt(
      "PROJCRS[\"RGF93 / Lambert-93\",BASEGEOGCRS[\"RGF93\",ELLIPSOID[\"GRS 1980\",6378137,298.25,"
      "LENGTHUNIT[\"metre\",1]]],CS[Cartesian,2],AXIS[\"easting\",east,LENGTHUNIT[\"metre\",1]],ID[\"EPSG\",2154]]");
  EXPECT_EQ(c.epsg, 2154);
  EXPECT_EQ(c.horizontal_units, LinearUnit::metre);
  // EPSG code alone (no unit in the WKT).
  Crs d = crs_from_wkt("PROJCS[\"x\",AUTHORITY[\"EPSG\",\"2994\"]]");
  EXPECT_EQ(d.horizontal_units, LinearUnit::foot_international);
  // GeoTIFF keys: ProjectedCSType 26917, linear units 9003 (US survey foot), vertical 9001.
  std::vector<uint16_t> keys = {1, 1, 0, 3, 3072, 0, 1, 26917, 3076, 0, 1, 9003, 4099, 0, 1, 9001};
  LasVlr v;
  v.user_id = "LASF_Projection";
  v.record_id = 34735;
  v.data.resize(keys.size() * 2);
  std::memcpy(v.data.data(), keys.data(), v.data.size());
  Crs g = las::crs_from_vlrs({v}, 0);
  EXPECT_EQ(g.epsg, 26917);
  EXPECT_EQ(g.horizontal_units, LinearUnit::foot_us);
  EXPECT_EQ(g.vertical_units, LinearUnit::metre);
  // Garbage WKT never crashes.
  for (const char* w : {"", "[", "PROJCS[", "PROJCS[\"a\",UNIT[", "COMPD_CS[[[[", "\"\"\"", "X[Y[Z[\"]]]"})
    (void)crs_from_wkt(w);
}

TEST(LasIo, FeetFileConvertsToMetresOnTheSameGrid) {
  TERRASEG_REQUIRE_REAL_DATA();
  const std::string p = real_file("rgb/autzen_trim.las");
  PointCloud ft = read_cloud(p);
  EXPECT_EQ(ft.crs.horizontal_units, LinearUnit::foot_international);
  EXPECT_EQ(ft.crs.vertical_units, LinearUnit::foot_international);
  ReadOptions o;
  o.to_metres = true;
  PointCloud m = read_cloud(p, o);
  EXPECT_EQ(m.crs.horizontal_units, LinearUnit::metre);
  ASSERT_EQ(m.size(), ft.size());
  Eigen::Vector3d a0, a1, b0, b1;
  ft.bounds(a0, a1);
  m.bounds(b0, b1);
  EXPECT_NEAR((b1 - b0).x(), (a1 - a0).x() * 0.3048, 1e-3);
  EXPECT_NEAR(b0.z(), a0.z() * 0.3048, 1e-3);
  // Same integers: the metre file's grid is the feet grid scaled.
  for (size_t i = 0; i < m.size(); i += 97)
    ASSERT_EQ(grid(m, i, m.las.scale, m.las.offset), grid(ft, i, ft.las.scale, ft.las.offset));
  TempDir t;
  write_cloud(m, t.file("m.las"));
  PointCloud back = read_cloud(t.file("m.las"));
  EXPECT_EQ(back.crs.horizontal_units, LinearUnit::metre);
  for (size_t i = 0; i < m.size(); i += 97) ASSERT_EQ(grid(back, i, m.las.scale, m.las.offset), grid(m, i, m.las.scale, m.las.offset));
}

namespace {
long status_kb(const char* key) {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key, 0) == 0) return std::atol(line.c_str() + std::strlen(key));
  return -1;
}
}  // namespace

TEST(LasIo, WholeReadPeakMemoryStaysNearFileSize) {
  TempDir t;
  const std::string p = t.file("m.las");
  {
    PointCloud c = make_cloud(600000, 31, false, false, true);
    write_cloud(c, p);
  }
  const double file_kb = static_cast<double>(fs::file_size(p)) / 1024.0;
  {
    std::ofstream clear("/proc/self/clear_refs");
    if (!clear) GTEST_SKIP() << "cannot reset the peak RSS (/proc/self/clear_refs)";
    clear << "5";
  }
  const long base = status_kb("VmRSS:");
  const long hwm0 = status_kb("VmHWM:");
  if (base < 0 || hwm0 < 0 || hwm0 > base + 1024) GTEST_SKIP() << "peak RSS reset not supported";
  PointCloud r = read_cloud(p);
  const long peak = status_kb("VmHWM:");
  ASSERT_EQ(r.size(), 600000u);
  const double added = static_cast<double>(peak - base);
  std::printf("file %.0f KB, peak RSS added by read_cloud %.0f KB (%.2fx)\n", file_kb, added, added / file_kb);
  EXPECT_LT(added, 2.0 * file_kb);
}

TEST(LasIo, UndescribedExtraBytes) {
  TempDir t;
  PointCloud c = make_cloud(20, 41, false, false, true);
  write_cloud(c, t.file("a.las"));  // format 6, 30-byte records
  const std::string s = slurp_file(t.file("a.las"));
  const uint32_t off = peek<uint32_t>(s, 96);
  // Re-pack the records with k trailing bytes the header does not describe.
  for (int k : {3, 40}) {
    std::string v = s.substr(0, off);
    patch<uint16_t>(v, 105, static_cast<uint16_t>(30 + k));
    for (size_t i = 0; i < 20; ++i) {
      v += s.substr(off + 30 * i, 30);
      v += std::string(k, static_cast<char>(i));
    }
    const std::string p = t.file("k" + std::to_string(k) + ".las");
    spit_file(p, v);
    PointCloud r = read_cloud(p);
    ASSERT_EQ(r.size(), 20u);
    EXPECT_EQ(r.classification, c.classification);
    if (k == 3) {  // kept as u8 dims and written back
      ASSERT_EQ(r.extra.size(), 3u);
      EXPECT_EQ(r.extra[2].values[7], 7.0);
      write_cloud(r, t.file("back.las"));
      EXPECT_EQ(read_cloud(t.file("back.las")).extra.size(), 3u);
    } else {
      EXPECT_TRUE(r.extra.empty());  // too many: ignored (with a warning)
    }
  }
}
