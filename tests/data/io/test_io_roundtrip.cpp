// Round trips on every shared real file: LAS->LAS keeps the point records
// byte for byte (coordinates, classes, RGB, every field, extra bytes) and the
// records; LAS->PLY->LAS keeps coordinates on the file's grid, classes and RGB.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "data/io/ply_io.hpp"
#include "data/test_io_util.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::test;

namespace {
// Every real LAS file with points (a zero-point file is refused as bad input by read_cloud;
// the LAS reader tests cover that message).
std::vector<std::string> real_las_files() {
  std::vector<std::string> out;
  for (const auto& f : files_with_ext(real_data_dir(), ".las"))
    if (open_reader(f)->header().point_count > 0) out.push_back(f);
  return out;
}
// True when float local coordinates around the cloud's origin resolve the file's grid
// (extent / scale below 2^22 on every axis). PLY carries float-local points through the
// reader, so finer grids (1e-5 over 1 km) come back to within float precision only.
bool float_holds_grid(const PointCloud& a) {
  Eigen::Vector3d lo, hi;
  a.bounds(lo, hi);
  for (int k = 0; k < 3; ++k)
    if ((hi[k] - lo[k] + std::fabs(a.origin[k] - 0.5 * (lo[k] + hi[k]))) / a.las.scale[k] > 4194304.0) return false;
  return true;
}
}  // namespace

TEST(IoRoundTrip, LasToLasKeepsPointRecordsExactly) {
  TERRASEG_REQUIRE_REAL_DATA();
  auto files = real_las_files();
  ASSERT_GE(files.size(), 19u);
  TempDir t;
  for (const auto& f : files) {
    SCOPED_TRACE(f);
    PointCloud a = read_cloud(f);
    const std::string out = t.file("rt.las");
    write_cloud(a, out);
    PointCloud b = read_cloud(out);
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(b.las.point_format, a.las.point_format);
    EXPECT_EQ(b.las.version_minor, a.las.version_minor);
    EXPECT_EQ(b.las.scale, a.las.scale);
    EXPECT_EQ(b.las.offset, a.las.offset);
    EXPECT_EQ(b.xyz, a.xyz);
    EXPECT_EQ(b.origin, a.origin);
    EXPECT_EQ(b.classification, a.classification);
    EXPECT_EQ(b.rgb, a.rgb);
    EXPECT_EQ(b.crs.name, a.crs.name);
    EXPECT_EQ(b.crs.horizontal_units, a.crs.horizontal_units);
    ASSERT_EQ(b.las.vlrs.size(), a.las.vlrs.size());
    for (size_t k = 0; k < a.las.vlrs.size(); ++k) {
      EXPECT_EQ(b.las.vlrs[k].user_id, a.las.vlrs[k].user_id);
      EXPECT_EQ(b.las.vlrs[k].record_id, a.las.vlrs[k].record_id);
      EXPECT_EQ(b.las.vlrs[k].data, a.las.vlrs[k].data);
    }
    ASSERT_EQ(b.extra.size(), a.extra.size());
    for (size_t k = 0; k < a.extra.size(); ++k) EXPECT_EQ(b.extra[k].values, a.extra[k].values) << a.extra[k].name;
    // Point records byte for byte.
    const std::string sa = slurp_file(f), sb = slurp_file(out);
    const uint32_t oa = peek<uint32_t>(sa, 96), ob = peek<uint32_t>(sb, 96);
    const uint16_t ra = peek<uint16_t>(sa, 105), rb = peek<uint16_t>(sb, 105);
    ASSERT_EQ(ra, rb);
    const size_t bytes = a.size() * ra;
    ASSERT_GE(sa.size(), oa + bytes);
    ASSERT_GE(sb.size(), ob + bytes);
    EXPECT_TRUE(sa.compare(oa, bytes, sb, ob, bytes) == 0) << "point records differ";
  }
}

TEST(IoRoundTrip, LasToPlyToLasKeepsGridClassesAndRgb) {
  TERRASEG_REQUIRE_REAL_DATA();
  auto files = real_las_files();
  TempDir t;
  for (const auto& f : files) {
    SCOPED_TRACE(f);
    PointCloud a = read_cloud(f);
    write_cloud(a, t.file("a.ply"));
    PointCloud p = read_cloud(t.file("a.ply"));
    ASSERT_EQ(p.size(), a.size());
    write_cloud(p, t.file("b.las"));
    PointCloud b = read_cloud(t.file("b.las"));
    ASSERT_EQ(b.size(), a.size());
    Eigen::Vector3d lo, hi;
    a.bounds(lo, hi);
    // a's grid survives when float resolves it and b's grid (the writer's default scale for a
    // cloud from PLY) contains it (a's scale a whole multiple of b's).
    bool exact_grid = float_holds_grid(a);
    for (int k = 0; k < 3; ++k) {
      const double r = a.las.scale[k] / b.las.scale[k];
      if (r < 0.999 || std::fabs(r - std::round(r)) > 1e-6) exact_grid = false;
    }
    for (size_t i = 0; i < a.size(); ++i) {
      if (exact_grid)
        ASSERT_EQ(grid(b, i, a.las.scale, a.las.offset), grid(a, i, a.las.scale, a.las.offset)) << "point " << i;
      for (int k = 0; k < 3; ++k) {
        const double float_step = (hi[k] - lo[k] + std::fabs(a.origin[k] - lo[k])) * 1.2e-7;
        // Off the float-resolved grids, b is on the writer's default grid (scale of b.las).
        const double tol = exact_grid ? 0.5 * a.las.scale[k] : 0.5 * b.las.scale[k] + 2 * float_step;
        ASSERT_NEAR(b.world(i)[k], a.world(i)[k], tol + 1e-6);
      }
    }
    EXPECT_EQ(b.classification, a.classification);
    EXPECT_EQ(b.rgb, a.rgb);
    EXPECT_EQ(b.intensity, a.intensity);
    EXPECT_EQ(b.return_number, a.return_number);
    if (a.gps_time.empty())  // written as format 6-8, which always stores a GPS time: zero
      EXPECT_TRUE(std::all_of(b.gps_time.begin(), b.gps_time.end(), [](double t) { return t == 0; }));
    else
      EXPECT_EQ(b.gps_time, a.gps_time);
    ASSERT_EQ(b.extra.size(), a.extra.size());
    for (size_t k = 0; k < a.extra.size(); ++k) {
      std::string ply_name = a.extra[k].name;  // PLY property names have no spaces: '_' instead
      std::replace(ply_name.begin(), ply_name.end(), ' ', '_');
      const ExtraDim* e = b.find_extra(ply_name);
      ASSERT_NE(e, nullptr) << a.extra[k].name;
      for (size_t i = 0; i < a.size(); ++i) ASSERT_NEAR(e->values[i], a.extra[k].values[i], 1e-6 * (1 + std::fabs(a.extra[k].values[i])));
    }
  }
}

TEST(IoRoundTrip, RealPlyToPlyAndLas) {
  TERRASEG_REQUIRE_REAL_DATA();
  const std::string f = real_file("rgb/redrocks_drone_photogrammetry.ply");
  PointCloud a = read_cloud(f);
  ASSERT_GT(a.size(), 0u);
  ASSERT_TRUE(a.has_rgb());
  TempDir t;
  write_cloud(a, t.file("a.ply"));
  PointCloud b = read_cloud(t.file("a.ply"));
  ASSERT_EQ(b.size(), a.size());
  for (size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 3; ++k) ASSERT_EQ(b.world(i)[k], a.world(i)[k]);
  EXPECT_EQ(b.rgb, a.rgb);
  // Same RGB property type as the source (uchar stays uchar).
  const std::string h = slurp_file(f).substr(0, 600), h2 = slurp_file(t.file("a.ply")).substr(0, 600);
  EXPECT_EQ(h.find("uchar red") != std::string::npos, h2.find("uchar red") != std::string::npos);
  write_cloud(a, t.file("a.las"));
  PointCloud c = read_cloud(t.file("a.las"));
  EXPECT_EQ(c.rgb, a.rgb);
  for (size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 3; ++k) ASSERT_NEAR(c.world(i)[k], a.world(i)[k], 0.0005 + 1e-4);  // grid + float local
}
