// PLY reader/writer: ASCII and both binary byte orders, float/double x/y/z,
// uchar/ushort colour, label names, extra properties, faces, bad inputs.
#include <gtest/gtest.h>

#include <filesystem>

#include "data/io/ply_io.hpp"
#include "data/test_io_util.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::test;
namespace fs = std::filesystem;

namespace {

std::string one_line_error(const std::string& path) {
  std::string m = error_of([&] { read_cloud(path); });
  EXPECT_FALSE(m.empty()) << path << " was read without error";
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  EXPECT_NE(m.find(path), std::string::npos) << "error does not name the file: " << m;
  return m;
}

template <class T>
void put_be(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  for (size_t i = 0; i < sizeof(T); ++i) s.push_back(b[sizeof(T) - 1 - i]);
}
template <class T>
void put_le(std::string& s, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  s.append(b, sizeof(T));
}

}  // namespace

TEST(PlyIo, AsciiWithCommentsLabelsAndExtras) {
  TempDir t;
  spit_file(t.file("a.ply"),
            "ply\r\nformat ascii 1.0\ncomment made by hand\nobj_info test\nelement vertex 3\n"
            "property float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
            "property uchar blue\nproperty float nx\nproperty int scalar_Classification\nelement face 1\n"
            "property list uchar int vertex_indices\nend_header\n"
            "1.5 2.5 3.5 255 0 10 0.25 2\n-1 -2 -3 1 2 3 -0.5 6\n100 200 300 0 0 0 1 5\n3 0 1 2\n");
  // With faces, read_cloud samples the mesh (data/mesh_sample.hpp); the PLY
  // reader itself returns the vertices.
  PointCloud c = ply::read_ply(t.file("a.ply"));
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c.world(0), Eigen::Vector3d(1.5, 2.5, 3.5));
  EXPECT_EQ(c.world(2), Eigen::Vector3d(100, 200, 300));
  ASSERT_TRUE(c.has_rgb());
  EXPECT_EQ(c.rgb[0], (std::array<uint16_t, 3>{65535, 0, 2570}));
  EXPECT_EQ(c.rgb[1], (std::array<uint16_t, 3>{257, 514, 771}));
  EXPECT_EQ(c.classification, (std::vector<uint8_t>{2, 6, 5}));
  ASSERT_NE(c.find_extra("nx"), nullptr);
  EXPECT_DOUBLE_EQ(c.find_extra("nx")->values[1], -0.5);
  EXPECT_EQ(ply::ply_face_count(t.file("a.ply")), 1u);
  auto r = ply::open_ply_reader(t.file("a.ply"));
  EXPECT_EQ(r->header().version, "ascii 1.0");
  EXPECT_TRUE(r->header().bounds_valid);
  EXPECT_EQ(r->header().max, Eigen::Vector3d(100, 200, 300));
  // uchar colour is written back as uchar.
  write_cloud(c, t.file("b.ply"));
  EXPECT_NE(slurp_file(t.file("b.ply")).find("property uchar red"), std::string::npos);
  PointCloud b = read_cloud(t.file("b.ply"));
  EXPECT_EQ(b.rgb, c.rgb);
  EXPECT_EQ(b.classification, c.classification);
}

TEST(PlyIo, EveryLabelName) {
  TempDir t;
  for (const char* name : {"class", "label", "classification", "scalar_Classification", "Classification"}) {
    spit_file(t.file("l.ply"), std::string("ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
                                           "property double z\nproperty uchar ") +
                                   name + "\nend_header\n0 0 0 6\n1 1 1 2\n");
    PointCloud c = read_cloud(t.file("l.ply"));
    EXPECT_EQ(c.classification, (std::vector<uint8_t>{6, 2})) << name;
    EXPECT_TRUE(c.extra.empty()) << name;
  }
}

TEST(PlyIo, BinaryBigEndianDoubleUshort) {
  TempDir t;
  std::string s =
      "ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\n"
      "property ushort red\nproperty ushort green\nproperty ushort blue\nproperty uchar label\nproperty short pid\n"
      "end_header\n";
  double xyz[2][3] = {{770512.345, 6277550.125, 41.5}, {770400.001, 6277650.999, 12.25}};
  for (int i = 0; i < 2; ++i) {
    for (int a = 0; a < 3; ++a) put_be(s, xyz[i][a]);
    put_be<uint16_t>(s, 1000 + i);
    put_be<uint16_t>(s, 2000);
    put_be<uint16_t>(s, 65535);
    s.push_back(static_cast<char>(i ? 6 : 2));
    put_be<int16_t>(s, -7);
  }
  spit_file(t.file("be.ply"), s);
  PointCloud c = read_cloud(t.file("be.ply"));
  ASSERT_EQ(c.size(), 2u);
  for (int i = 0; i < 2; ++i)
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(c.world(i)[a], xyz[i][a], 1e-4);
  EXPECT_EQ(c.rgb[1], (std::array<uint16_t, 3>{1001, 2000, 65535}));
  EXPECT_EQ(c.classification, (std::vector<uint8_t>{2, 6}));
  ASSERT_NE(c.find_extra("pid"), nullptr);
  EXPECT_EQ(c.find_extra("pid")->values[0], -7);
  EXPECT_EQ(c.find_extra("pid")->las_type, 4);
  // Written back as binary little endian: same values, ushort colour.
  write_cloud(c, t.file("le.ply"));
  const std::string w = slurp_file(t.file("le.ply"));
  EXPECT_NE(w.find("binary_little_endian"), std::string::npos);
  EXPECT_NE(w.find("property ushort red"), std::string::npos);
  EXPECT_NE(w.find("property double x"), std::string::npos);
  PointCloud d = read_cloud(t.file("le.ply"));
  for (int i = 0; i < 2; ++i)
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(d.world(i)[a], xyz[i][a], 1e-4);
  EXPECT_EQ(d.rgb, c.rgb);
  EXPECT_EQ(d.find_extra("pid")->values, c.find_extra("pid")->values);
}

TEST(PlyIo, WriterOptionsAsciiFloatAndStreaming) {
  TempDir t;
  PointCloud c = make_cloud(2000, 4);
  for (bool binary : {true, false})
    for (bool dbl : {true, false}) {
      WriteOptions o;
      o.ply_binary = binary;
      o.ply_double = dbl;
      const std::string p = t.file(std::string("w") + (binary ? "b" : "a") + (dbl ? "d" : "f") + ".ply");
      write_cloud(c, p, o);
      PointCloud r = read_cloud(p);
      ASSERT_EQ(r.size(), c.size());
      for (size_t i = 0; i < c.size(); ++i)
        for (int a = 0; a < 3; ++a) ASSERT_NEAR(r.world(i)[a], c.world(i)[a], 1e-4) << p;
      if (!dbl) EXPECT_EQ(r.origin, c.origin);
      EXPECT_EQ(r.classification, c.classification);
      EXPECT_EQ(r.rgb, c.rgb);
      EXPECT_EQ(r.intensity, c.intensity);
      EXPECT_EQ(r.gps_time, c.gps_time);
      EXPECT_EQ(r.scan_angle, c.scan_angle);
      EXPECT_EQ(r.flags, c.flags);
    }
  // Streaming writer with a patched count.
  {
    auto w = open_writer(t.file("s.ply"), c.empty_like());
    w->write(c.subset({0, 1, 2}));
    w->write(c.subset({3, 4}));
    EXPECT_FALSE(fs::exists(t.file("s.ply")));
    w->close();
  }
  auto r = open_reader(t.file("s.ply"));
  EXPECT_EQ(r->header().point_count, 5u);
  // Destroyed before close: nothing left.
  {
    auto w = open_writer(t.file("u.ply"), c);
    w->write(c);
  }
  EXPECT_FALSE(fs::exists(t.file("u.ply")));
  for (const auto& e : fs::directory_iterator(t.path()))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos);
}

TEST(PlyIo, BadInputsGiveOneLineErrors) {
  TempDir t;
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  auto variant = [&](const std::string& name, const std::string& bytes) {
    spit_file(t.file(name), bytes);
    return t.file(name);
  };
  EXPECT_NE(one_line_error(variant("nan.ply", head + "1 2 3\nnan 2 3\n4 5 6\n")).find("NaN"), std::string::npos);
  EXPECT_NE(one_line_error(variant("inf.ply", head + "1 2 3\n1 inf 3\n4 5 6\n")).find("NaN"), std::string::npos);
  {
    std::string s = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\nend_header\n";
    for (double v : {1.0, 2.0, 3.0, 4.0, std::nan(""), 6.0}) put_le(s, v);
    EXPECT_NE(one_line_error(variant("nanb.ply", s)).find("NaN"), std::string::npos);
    std::string f = "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    for (float v : {1.f, 2.f, 3.f, 4.f, 5.f, std::nanf("")}) put_le(f, v);
    EXPECT_NE(one_line_error(variant("nanf.ply", f)).find("NaN"), std::string::npos);
    // Truncated binary body: the count contradicts the size.
    EXPECT_NE(one_line_error(variant("truncb.ply", f.substr(0, f.size() - 5))).find("header says 2 vertices"), std::string::npos);
  }
  EXPECT_NE(one_line_error(variant("count.ply", head + "1 2 3\n")).find("header says 3 vertices"), std::string::npos);
  EXPECT_NE(one_line_error(variant("trunc.ply", head + "1.000000000 2.000000000 3.0000000\n")).find("truncated"),
            std::string::npos);
  EXPECT_NE(one_line_error(variant("trunch.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty fl")).find("truncated"),
            std::string::npos);
  EXPECT_NE(one_line_error(variant("sig.ply", "plx\nformat ascii 1.0\nend_header\n")).find("signature"), std::string::npos);
  EXPECT_NE(one_line_error(variant("zero.ply", "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n")).find("no points"),
            std::string::npos);
  EXPECT_NE(one_line_error(variant("type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n1\n")).find("type"),
            std::string::npos);
  EXPECT_NE(one_line_error(variant("noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n")).find("x/y/z"),
            std::string::npos);
  EXPECT_NE(one_line_error(variant("word.ply", head + "1 2 3\n1 two 3\n4 5 6\n")).find("bad number"), std::string::npos);
  EXPECT_NE(one_line_error(variant("fmt.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n")).find("format"), std::string::npos);
}

TEST(PlyIo, VerticesAfterOtherElementsAndListsInBinary) {
  TempDir t;
  std::string s =
      "ply\nformat binary_little_endian 1.0\nelement camera 1\nproperty list uchar float k\nelement vertex 2\n"
      "property float x\nproperty float y\nproperty float z\nproperty list uchar int idx\nend_header\n";
  s.push_back(2);
  put_le(s, 1.f);
  put_le(s, 2.f);
  for (int i = 0; i < 2; ++i) {
    put_le(s, 1.f * i);
    put_le(s, 2.f * i);
    put_le(s, 3.f * i);
    s.push_back(1);
    put_le<int32_t>(s, 9);
  }
  spit_file(t.file("c.ply"), s);
  PointCloud c = read_cloud(t.file("c.ply"));
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.world(1), Eigen::Vector3d(1, 2, 3));
}

TEST(PlyIo, StreamingFromLasHeaderPrototypeKeepsColumns) {
  TempDir t;
  PointCloud c = make_cloud(3000, 8, true, false, true);
  write_cloud(c, t.file("a.las"));
  auto r = open_reader(t.file("a.las"));
  auto w = open_writer(t.file("a.ply"), r->header().prototype);
  PointCloud chunk;
  while (r->read(chunk, 1000)) w->write(chunk);
  w->close();
  PointCloud p = read_cloud(t.file("a.ply"));
  PointCloud l = read_cloud(t.file("a.las"));
  ASSERT_EQ(p.size(), 3000u);
  EXPECT_EQ(p.classification, l.classification);
  EXPECT_EQ(p.rgb, l.rgb);
  EXPECT_EQ(p.gps_time, l.gps_time);
  EXPECT_EQ(p.intensity, l.intensity);
}

TEST(PlyIo, StreamingFromEmptyPrototypeTakesFirstChunkColumns) {
  TempDir t;
  PointCloud c = make_cloud(500, 9, true, true, false);
  for (const char* ext : {".ply", ".las"}) {
    const std::string p = t.file(std::string("e") + ext);
    auto w = open_writer(p, PointCloud{});  // no columns, origin 0
    w->write(c.subset({0, 1, 2}));
    w->write(c.subset({3, 4}));
    w->close();
    PointCloud r = read_cloud(p);
    ASSERT_EQ(r.size(), 5u) << ext;
    EXPECT_EQ(r.rgb, c.subset({0, 1, 2, 3, 4}).rgb) << ext;
    EXPECT_EQ(r.nir, c.subset({0, 1, 2, 3, 4}).nir) << ext;
    EXPECT_EQ(r.classification, c.subset({0, 1, 2, 3, 4}).classification) << ext;
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(r.world(4)[a], c.world(4)[a], 1e-3) << ext;
  }
  // Closed without any chunk: a valid empty file.
  auto w = open_writer(t.file("none.ply"), PointCloud{});
  w->close();
  EXPECT_EQ(open_reader(t.file("none.ply"))->header().point_count, 0u);
}

TEST(PlyIo, HugeCoordinateSpreadIsAnError) {
  TempDir t;
  spit_file(t.file("h.ply"),
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\nproperty double z\n"
            "end_header\n1e300 0 0\n-1e300 0 0.5\n");
  std::string m = error_of([&] { read_cloud(t.file("h.ply")); });
  EXPECT_NE(m.find("too far"), std::string::npos) << m;
}
