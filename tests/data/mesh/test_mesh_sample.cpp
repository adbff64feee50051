// Mesh sampling: density, texture colours, vertex colours, normals,
// face_index, determinism, Poisson-disk spacing, config checks.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "data/core/config.hpp"
#include "data/core/error.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_sample.hpp"
#include "data/geom/neighbors.hpp"
#include "data/test_mesh_fixtures.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::test;

namespace {
// A bumpy 60 x 40 m terrain with triangles of very different sizes (jittered
// grid with uneven column widths), so that area weighting matters.
Mesh terrain() {
  Mesh m;
  m.origin = Eigen::Vector3d(500000, 4000000, 50);
  std::vector<float> xs{0}, ys;
  float x = 0;
  for (int i = 0; x < 60; ++i) {
    x += (i % 3 == 0) ? 0.4f : 3.1f;
    xs.push_back(std::min(x, 60.0f));
  }
  for (int j = 0; j <= 20; ++j) ys.push_back(2.0f * j);
  for (float yy : ys)
    for (float xx : xs) m.vertices.emplace_back(xx, yy, 2.0f * std::sin(xx * 0.2f) + std::cos(yy * 0.3f));
  const uint32_t nx = uint32_t(xs.size());
  for (uint32_t j = 0; j + 1 < ys.size(); ++j)
    for (uint32_t i = 0; i + 1 < nx; ++i) {
      uint32_t a = j * nx + i, b = a + 1, c = a + nx, d = c + 1;
      m.faces.push_back({a, b, d});
      m.faces.push_back({a, d, c});
    }
  return m;
}
}  // namespace

TEST(MeshSample, UniformDensityWithinFivePercent) {
  Mesh m = terrain();
  const double area = m.total_area();
  for (double density : {2.0, 15.0}) {
    MeshSampleConfig cfg;
    cfg.density = density;
    PointCloud pc = sample_mesh(m, cfg);
    const double got = double(pc.size()) / area;
    EXPECT_NEAR(got / density, 1.0, 0.05) << "density " << density;
    EXPECT_LE(std::abs(double(pc.size()) - area * density), 1.0 + 1e-9);  // systematic allocation
    // local density too: each x-half of the terrain (by face area)
    const ExtraDim* fi = pc.find_extra("face_index");
    ASSERT_NE(fi, nullptr);
    double half_area = 0;
    for (size_t f = 0; f < m.face_count(); ++f)
      if (m.face_centroid(f).x() < 30) half_area += m.face_area(f);
    size_t half_pts = 0;
    for (size_t i = 0; i < pc.size(); ++i)
      if (m.face_centroid(size_t(fi->values[i])).x() < 30) ++half_pts;
    EXPECT_NEAR(double(half_pts) / half_area / density, 1.0, 0.05);
  }
}

TEST(MeshSample, PoissonDensityAndSpacing) {
  Mesh m = terrain();
  MeshSampleConfig cfg;
  cfg.density = 4.0;
  cfg.method = "poisson";
  PointCloud pc = sample_mesh(m, cfg);
  EXPECT_NEAR(double(pc.size()) / m.total_area() / cfg.density, 1.0, 0.05);
  cfg.method = "uniform";
  PointCloud un = sample_mesh(m, cfg);
  // Poisson-disk: the smallest nearest-neighbour distance is far larger than uniform's
  auto min_nn = [](const PointCloud& c) {
    NeighborSearch ns(c.xyz, false, SearchBackend::kdtree);
    double best = 1e9;
    std::vector<uint32_t> idx;
    std::vector<float> d2;
    for (size_t i = 0; i < c.size(); ++i) {
      ns.knn(c.xyz[i], 2, idx, &d2);
      if (d2.size() == 2) best = std::min(best, double(std::sqrt(d2[1])));
    }
    return best;
  };
  const double spacing = 1.0 / std::sqrt(cfg.density);
  const double pmin = min_nn(pc), umin = min_nn(un);
  EXPECT_GT(pmin, 0.3 * spacing) << "poisson min nn " << pmin;
  EXPECT_GT(pmin, 5 * umin) << "poisson " << pmin << " uniform " << umin;
}

TEST(MeshSample, ColoursEqualTextureLookups) {
  Mesh m = read_mesh(asset("textured_quad.obj"));
  MeshSampleConfig cfg;
  cfg.density = 400;  // 6400 points on the 4 x 4 m quad
  PointCloud pc = sample_mesh(m, cfg);
  ASSERT_TRUE(pc.has_rgb());
  EXPECT_NEAR(double(pc.size()), 6400, 1);
  double worst = 0;
  for (size_t i = 0; i < pc.size(); ++i) {
    Eigen::Vector3d w = pc.world(i);
    double want[3];
    checker_bilinear(w.x() / 4, 1 - w.y() / 4, want);  // the quad's UV is (x/4, y/4), OBJ v up
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(pc.rgb[i][k] % 257, 0) << "8-bit values stored as v * 257";
      worst = std::max(worst, std::abs(pc.rgb[i][k] / 257.0 - want[k]));
    }
  }
  EXPECT_LE(worst, 0.5 + 1e-3) << "largest difference to the independent bilinear lookup (8-bit units)";
  // exactly at a texel centre the lookup is that texel: texel (1, 2) centre = uv (0.375, 0.625)
  Eigen::Vector4f c = m.textures[0].sample_bilinear(0.375f, 0.625f);
  EXPECT_NEAR(c[0] * 255, 90, 1e-3);
  EXPECT_NEAR(c[1] * 255, 160, 1e-3);
  EXPECT_NEAR(c[2] * 255, 66, 1e-3);
}

TEST(MeshSample, VertexColoursNormalsFaceIndex) {
  Mesh m;
  m.vertices = {{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {0, 0, 2}};
  m.faces = {{0, 1, 2}, {0, 3, 1}};  // normals +z and +y... (0,3,1): (0,0,2)x(2,0,0) -> +y
  m.colors = {{1, 0, 0, 1}, {0, 1, 0, 1}, {0, 0, 1, 1}, {1, 1, 1, 1}};
  MeshSampleConfig cfg;
  cfg.density = 200;
  PointCloud pc = sample_mesh(m, cfg);
  ASSERT_TRUE(pc.has_rgb());
  const ExtraDim *fi = pc.find_extra("face_index"), *nz = pc.find_extra("normal_z"), *ny = pc.find_extra("normal_y");
  ASSERT_TRUE(fi && nz && ny);
  size_t on[2] = {0, 0};
  for (size_t i = 0; i < pc.size(); ++i) {
    const size_t f = size_t(fi->values[i]);
    ASSERT_LT(f, 2u);
    on[f]++;
    const Eigen::Vector3f p = pc.xyz[i];
    if (f == 0) {
      EXPECT_NEAR(p.z(), 0, 1e-6);
      EXPECT_NEAR(nz->values[i], 1, 1e-6);
      // colour = barycentric blend: r = 1 - x/2 - y/2, g = x/2, b = y/2
      EXPECT_NEAR(pc.rgb[i][0] / 65535.0, 1 - p.x() / 2 - p.y() / 2, 0.003);
      EXPECT_NEAR(pc.rgb[i][1] / 65535.0, p.x() / 2, 0.003);
      EXPECT_NEAR(pc.rgb[i][2] / 65535.0, p.y() / 2, 0.003);
    } else {
      EXPECT_NEAR(p.y(), 0, 1e-6);
      EXPECT_NEAR(ny->values[i], 1, 1e-6);
    }
  }
  EXPECT_NEAR(double(on[0]), 400, 1);
  EXPECT_NEAR(double(on[1]), 400, 1);
  // no colour source -> no rgb column; an explicit source that is absent -> error
  m.colors.clear();
  EXPECT_FALSE(sample_mesh(m, cfg).has_rgb());
  cfg.color = "texture";
  EXPECT_THROW(sample_mesh(m, cfg), Error);
}

TEST(MeshSample, DeterministicBySeed) {
  Mesh m = terrain();
  MeshSampleConfig cfg;
  cfg.density = 3;
  PointCloud a = sample_mesh(m, cfg), b = sample_mesh(m, cfg);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a.xyz[i], b.xyz[i]);
  cfg.seed = 2;
  PointCloud c = sample_mesh(m, cfg);
  size_t same = 0;
  for (size_t i = 0; i < std::min(a.size(), c.size()); ++i) same += a.xyz[i] == c.xyz[i];
  EXPECT_LT(same, a.size() / 100);
  cfg.method = "poisson";
  PointCloud p1 = sample_mesh(m, cfg), p2 = sample_mesh(m, cfg);
  ASSERT_EQ(p1.size(), p2.size());
  for (size_t i = 0; i < p1.size(); ++i) ASSERT_EQ(p1.xyz[i], p2.xyz[i]);
}

TEST(MeshSample, GuardsAndConfig) {
  Mesh m = terrain();
  MeshSampleConfig cfg;
  cfg.density = 1e6;
  try {
    sample_mesh(m, cfg, "big.obj");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("max_points"), std::string::npos) << e.what();
  }
  // config: strict and checked
  TempDir d;
  std::ofstream(d.file("m.yaml")) << "density: -1\n";
  EXPECT_THROW(config::load<MeshSampleConfig>(d.file("m.yaml")), Error);
  std::ofstream(d.file("m2.yaml")) << "method: random\n";
  EXPECT_THROW(config::load<MeshSampleConfig>(d.file("m2.yaml")), Error);
  std::ofstream(d.file("m3.yaml")) << "density: 5\nmethod: poisson\nseed: 7\n";
  MeshSampleConfig c3 = config::load<MeshSampleConfig>(d.file("m3.yaml"));
  EXPECT_EQ(c3.seed, 7u);
  EXPECT_EQ(c3.method, "poisson");
}

TEST(MeshSample, SampleMeshFileGlbKeepsOrigin) {
  TempDir d;
  write_file(d.file("q.glb"), quad_glb(10.0f, 1000, 0, -2000));
  MeshSampleConfig cfg;
  cfg.density = 5;
  PointCloud pc = sample_mesh_file(d.file("q.glb"), cfg);
  EXPECT_NEAR(double(pc.size()), 500, 1);
  Eigen::Vector3d lo, hi;
  pc.bounds(lo, hi);
  EXPECT_GE(lo.x(), 1000 - 1e-4);
  EXPECT_LE(hi.x(), 1010 + 1e-4);
  EXPECT_GE(lo.y(), 2000 - 1e-4);
  EXPECT_FALSE(pc.has_rgb());
}
