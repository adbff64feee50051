// Mesh fusion: city faces clipped to the outside of the UAV footprint (no city
// surface left inside), UAV vertices moved by the fusion result, seam gap of
// the fused mesh, and terraseg-fuse-mesh end to end.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "data/core/error.hpp"
#include "data/mesh/mesh.hpp"
#include "fusion/mesh_fusion.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::fusion;

namespace {
double height(double x, double y) { return 3 * std::sin(x / 15) + 2 * std::cos(y / 11) + 0.02 * x; }

// Grid mesh over [x0, x0 + w] x [y0, y0 + h] with cell `c`, z = height + dz, at a georeferenced origin.
Mesh grid(double x0, double y0, double w, double h, double c, double dz = 0, Eigen::Vector2d shift = {0, 0}) {
  Mesh m;
  m.origin = Eigen::Vector3d(650000, 6860000, 40);
  const int nx = int(std::round(w / c)), ny = int(std::round(h / c));
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      double x = x0 + i * c, y = y0 + j * c;
      m.vertices.emplace_back(float(x + shift.x()), float(y + shift.y()), float(height(x, y) + dz));
    }
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      uint32_t a = uint32_t(j * (nx + 1) + i), b = a + 1, cc = a + uint32_t(nx + 1), d = cc + 1;
      m.faces.push_back({a, b, d});
      m.faces.push_back({a, d, cc});
    }
  m.colors.assign(m.vertices.size(), Eigen::Vector4f(0.5f, 0.6f, 0.7f, 1));
  return m;
}

double xy_area(const Mesh& m, size_t f) {
  const auto& t = m.faces[f];
  Eigen::Vector2f a = m.vertices[t[0]].head<2>(), b = m.vertices[t[1]].head<2>(), c = m.vertices[t[2]].head<2>();
  return 0.5 * std::abs(double((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x()));
}

// Largest signed distance (> 0 = inside) of any vertex of the faces of `m` whose source is 0.
double deepest_city_vertex(const Mesh& m, const std::vector<int32_t>* source, const Footprint& fp) {
  double worst = -1e9;
  for (size_t f = 0; f < m.faces.size(); ++f) {
    if (source && (*source)[f] != 0) continue;
    for (uint32_t v : m.faces[f]) {
      Eigen::Vector3d w = m.world(v);
      worst = std::max(worst, fp.signed_distance(w.x(), w.y()));
    }
    Eigen::Vector3d c = m.origin + m.face_centroid(f).cast<double>();
    worst = std::max(worst, fp.signed_distance(c.x(), c.y()));
  }
  return worst;
}
}  // namespace

TEST(MeshFusion, NoCityFaceInsideFootprint) {
  Mesh city = grid(0, 0, 60, 60, 2.0);
  // a rotated square footprint that cuts faces at arbitrary angles
  std::vector<Eigen::Vector2d> sq;
  const double cx = 650000 + 30.3, cy = 6860000 + 29.1, r = 12, a0 = 0.35;
  for (int k = 0; k < 4; ++k)
    sq.emplace_back(cx + r * std::cos(a0 + k * M_PI / 2), cy + r * std::sin(a0 + k * M_PI / 2));
  Footprint fp = Footprint::from_polygon(sq);
  MeshFuseStats st;
  Mesh kept = remove_inside_footprint(city, fp, &st);
  EXPECT_GT(st.city_clipped, 0u);
  EXPECT_GT(st.city_removed, 0u);
  EXPECT_EQ(st.max_inside_vertices, 0u);
  EXPECT_LE(deepest_city_vertex(kept, nullptr, fp), 1e-3);
  // the xy area removed is exactly the footprint's
  double before = 0, after = 0;
  for (size_t f = 0; f < city.face_count(); ++f) before += xy_area(city, f);
  for (size_t f = 0; f < kept.face_count(); ++f) after += xy_area(kept, f);
  EXPECT_NEAR(before - after, fp.area(), 1e-3 * fp.area());
  EXPECT_NEAR(fp.area(), 2 * r * r, 1e-2);
  // clipped pieces keep the surface (z on the original faces) and colours
  ASSERT_EQ(kept.colors.size(), kept.vertices.size());
  for (size_t v = 0; v < kept.vertices.size(); v += 7) {
    Eigen::Vector3d w = kept.world(v);
    EXPECT_NEAR(kept.colors[v][1], 0.6f, 1e-5);
    // the grid interpolates height() linearly: within the curvature error of 2 m cells
    EXPECT_NEAR(w.z() - 40, height(w.x() - 650000, w.y() - 6860000), 0.1);
  }
  // normals still point up (winding restored)
  for (size_t f = 0; f < kept.face_count(); ++f) ASSERT_GT(kept.face_normal(f).z(), 0.5f) << f;
}

TEST(MeshFusion, FusedMeshRegistersAndRemovesCity) {
  Mesh city = grid(0, 0, 100, 100, 2.0);
  // UAV capture of the middle, finer, 0.8 m too high and shifted 0.4 / -0.3 m
  Mesh uav = grid(35, 35, 30, 30, 0.5, 0.8, Eigen::Vector2d(0.4, -0.3));
  MeshFuseConfig cfg;
  cfg.sample.density = 2.0;
  cfg.fuse.border.band_width = 5.0;
  MeshFusion f = fuse_meshes(uav, city, cfg);
  // UAV moved down onto the city: its vertices follow the terrain again
  double err = 0;
  for (size_t v = 0; v < f.uav_corrected.vertex_count(); v += 11) {
    Eigen::Vector3d w = f.uav_corrected.world(v);
    err = std::max(err, std::abs(w.z() - 40 - height(w.x() - 650000, w.y() - 6860000)));
  }
  EXPECT_LT(err, 0.35) << "largest vertical error of the corrected UAV mesh";
  // no city face inside the footprint
  ASSERT_EQ(f.face_source.size(), f.fused.face_count());
  EXPECT_LE(deepest_city_vertex(f.fused, &f.face_source, f.footprint), 1e-3);
  EXPECT_EQ(f.stats.max_inside_vertices, 0u);
  EXPECT_EQ(f.stats.fused_faces, f.fused.face_count());
  size_t uav_faces = 0;
  for (int32_t s : f.face_source) uav_faces += s == 1;
  EXPECT_EQ(uav_faces, uav.face_count());
  // seam gap of the fused mesh is measured and small after registration
  ASSERT_TRUE(f.stats.mesh_seam.valid());
  EXPECT_LT(f.stats.mesh_seam.median, 0.2);
  ASSERT_TRUE(f.stats.seam_step.valid());
  EXPECT_LT(std::abs(f.stats.seam_step.median), 0.2);
  std::string js = mesh_fusion_report_json(f, "u.obj", "c.obj", "out.obj");
  EXPECT_NE(js.find("\"seam_gap\""), std::string::npos);
  EXPECT_NE(js.find("\"registration\""), std::string::npos);
}

namespace {
// terraseg-fuse-mesh on a city grid and a UAV grid 0.5 m too high, written in `d`; output d/`output`, report d/r.json.
test::RunResult run_fuse_mesh(const test::TempDir& d, const std::string& output) {
  write_mesh_obj(grid(0, 0, 80, 80, 2.0), d.file("city.obj"));
  write_mesh_obj(grid(30, 30, 20, 20, 0.5, 0.5), d.file("uav.obj"));
  return test::run_binary("terraseg-fuse-mesh",
                          {"--uav-mesh", d.file("uav.obj"), "--city-mesh", d.file("city.obj"), "--output", d.file(output),
                           "--report", d.file("r.json"), "--set", "sample.density=2", "-q"});
}
}  // namespace

TEST(MeshFusion, CliFuseMesh) {
  test::TempDir d;
  auto r = run_fuse_mesh(d, "fused.ply");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("city vertices inside footprint: 0"), std::string::npos) << r.out;
  Mesh fused = read_mesh(d.file("fused.ply"));
  EXPECT_GT(fused.face_count(), 0u);
  std::ifstream in(d.file("r.json"));
  std::stringstream s;
  s << in.rdbuf();
  const nlohmann::json js = nlohmann::json::parse(s.str(), nullptr, false);
  ASSERT_FALSE(js.is_discarded()) << s.str().substr(0, 400);
  EXPECT_TRUE(js["mesh"]["seam_gap"].contains("cells")) << s.str().substr(0, 400);
  EXPECT_TRUE(js["registration"].contains("quality"));
  // bad input: wrong output extension, missing mesh
  r = test::run_binary("terraseg-fuse-mesh",
                       {"--uav-mesh", d.file("uav.obj"), "--city-mesh", d.file("nope.obj"), "--output", d.file("f.obj")});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("nope.obj"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(d.file("f.obj")));
}

// Deliver 6 of issue 18: the fused mesh as GLB, per-vertex _SOURCE / _CLASS
// attributes (one primitive per source and class), read back with tinygltf.
TEST(MeshFusion, CliFuseMeshWritesGlbWithSourceAndClass) {
  test::TempDir d;
  auto r = run_fuse_mesh(d, "fused.glb");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(d.file("r.json"));
  std::stringstream s;
  s << in.rdbuf();
  const nlohmann::json js = nlohmann::json::parse(s.str());
  const size_t fused_faces = js["mesh"]["fused_faces"].get<size_t>(), uav_faces = js["mesh"]["uav_faces"].get<size_t>();
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&model, &err, &warn, d.file("fused.glb"))) << err;
  auto values = [&](int accessor) {
    const tinygltf::Accessor& a = model.accessors[size_t(accessor)];
    const tinygltf::BufferView& v = model.bufferViews[size_t(a.bufferView)];
    EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
    const float* p = reinterpret_cast<const float*>(model.buffers[size_t(v.buffer)].data.data() + v.byteOffset + a.byteOffset);
    return std::vector<float>(p, p + a.count);
  };
  size_t faces[2] = {0, 0};
  std::set<int> classes;
  for (const auto& m : model.meshes) {
    ASSERT_TRUE(m.name == "city" || m.name == "uav") << m.name;
    const int source = m.name == "uav" ? 1 : 0;
    for (const auto& p : m.primitives) {
      ASSERT_TRUE(p.attributes.count("_SOURCE") && p.attributes.count("_CLASS")) << m.name;
      const size_t n = model.accessors[size_t(p.attributes.at("POSITION"))].count;
      const std::vector<float> src = values(p.attributes.at("_SOURCE")), cls = values(p.attributes.at("_CLASS"));
      ASSERT_EQ(src.size(), n);
      ASSERT_EQ(cls.size(), n);
      for (size_t i = 0; i < n; ++i) {
        ASSERT_EQ(src[i], float(source));
        ASSERT_EQ(cls[i], cls[0]);
      }
      EXPECT_EQ(p.extras.Get("source").GetNumberAsInt(), source);
      EXPECT_EQ(p.extras.Get("class").GetNumberAsInt(), int(cls[0]));
      classes.insert(int(cls[0]));
      faces[source] += model.accessors[size_t(p.indices)].count / 3;
    }
  }
  EXPECT_EQ(faces[1], uav_faces);
  EXPECT_EQ(faces[0] + faces[1], fused_faces);
  EXPECT_TRUE(classes.count(2)) << "no ground faces";  // the terrain grids are ground for the cloth filter
}
