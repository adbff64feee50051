// Labels back to meshes (majority per face, transfer without face_index,
// writers, per-class areas), mesh routing in read_cloud/open_reader, and the
// terraseg-mesh-sample / terraseg-mesh-label binaries end to end.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_labels.hpp"
#include "data/mesh/mesh_sample.hpp"
#include "data/test_mesh_fixtures.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::test;
namespace fs = std::filesystem;

namespace {
// 10 x 4 m strip of 1 m squares (80 faces) at a georeferenced origin.
Mesh strip() {
  Mesh m;
  m.origin = Eigen::Vector3d(700000, 6600000, 30);
  for (int j = 0; j <= 4; ++j)
    for (int i = 0; i <= 10; ++i) m.vertices.emplace_back(float(i), float(j), 0.0f);
  for (uint32_t j = 0; j < 4; ++j)
    for (uint32_t i = 0; i < 10; ++i) {
      uint32_t a = j * 11 + i, b = a + 1, c = a + 11, d = c + 1;
      m.faces.push_back({a, b, d});
      m.faces.push_back({a, d, c});
    }
  return m;
}
// The code a face should get: ground (2) left of x = 6, building (6) right of it.
int32_t truth_code(const Mesh& m, size_t f) { return m.face_centroid(f).x() < 6 ? 2 : 6; }
void label_by_x(PointCloud& pc) {
  pc.classification.assign(pc.size(), 0);
  for (size_t i = 0; i < pc.size(); ++i) pc.classification[i] = pc.xyz[i].x() < 6 ? 2 : 6;
}
std::string slurp(const std::string& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}
}  // namespace

TEST(MeshLabels, MajorityByFaceIndexAndByTransfer) {
  Mesh m = strip();
  MeshLabelConfig cfg;
  cfg.sample.density = 30;
  PointCloud pc = sample_mesh(m, cfg.sample);
  label_by_x(pc);
  // a few wrong labels on face 0 must not flip its majority
  const ExtraDim* fi = pc.find_extra("face_index");
  int flipped = 0;
  for (size_t i = 0; i < pc.size() && flipped < 3; ++i)
    if (fi->values[i] == 0) {
      pc.classification[i] = 5;
      ++flipped;
    }
  FaceLabelStats st;
  auto lab = face_majority_labels(m, pc, cfg, &st);
  EXPECT_TRUE(st.used_face_index);
  EXPECT_EQ(st.voted, m.face_count());
  for (size_t f = 0; f < m.face_count(); ++f) EXPECT_EQ(lab[f], truth_code(m, f)) << "face " << f;

  // without face_index (e.g. points from another sampling): nearest-point transfer
  PointCloud other = sample_mesh(m, [&] {
    MeshSampleConfig c = cfg.sample;
    c.seed = 99;
    c.face_index = false;
    return c;
  }());
  label_by_x(other);
  other.set_origin(other.origin + Eigen::Vector3d(3, -2, 1));  // a different origin must not matter
  FaceLabelStats st2;
  auto lab2 = face_majority_labels(m, other, cfg, &st2);
  EXPECT_FALSE(st2.used_face_index);
  for (size_t f = 0; f < m.face_count(); ++f) EXPECT_EQ(lab2[f], truth_code(m, f)) << "face " << f;

  // areas: ground 6 x 4 = 24, building 4 x 4 = 16
  auto areas = class_areas(m, lab, cfg.classes);
  ASSERT_EQ(areas.size(), 2u);
  EXPECT_EQ(areas[0].name, "ground");
  EXPECT_NEAR(areas[0].area, 24.0, 1e-6);
  EXPECT_EQ(areas[1].name, "building");
  EXPECT_NEAR(areas[1].area, 16.0, 1e-6);
}

TEST(MeshLabels, CompareFaceLabels) {
  Mesh m = strip();
  std::vector<int32_t> truth(m.face_count()), pred(m.face_count());
  for (size_t f = 0; f < truth.size(); ++f) {
    truth[f] = truth_code(m, f);
    pred[f] = m.face_centroid(f).x() < 5 ? 2 : 6;  // one column of ground (4 m2) called building
  }
  LabelAgreement a = compare_face_labels(m, pred, truth, ClassMap());
  EXPECT_NEAR(a.area, 40.0, 1e-6);
  EXPECT_NEAR(a.accuracy(), 36.0 / 40.0, 1e-9);
  ASSERT_EQ(a.classes.size(), 2u);
  EXPECT_NEAR(a.classes[0].iou(), 20.0 / 24.0, 1e-9);  // ground: truth 24, pred 20, inter 20
  EXPECT_NEAR(a.classes[1].iou(), 16.0 / 20.0, 1e-9);  // building: truth 16, pred 20, inter 16
}

TEST(MeshLabels, UnsampledFacesAreFilled) {
  Mesh m = strip();
  // one sliver face far too small to receive a point at this density
  const uint32_t base = uint32_t(m.vertices.size());
  m.vertices.emplace_back(9.5f, 3.5f, 0.0f);
  m.vertices.emplace_back(9.501f, 3.5f, 0.0f);
  m.vertices.emplace_back(9.5f, 3.501f, 0.0f);
  m.faces.push_back({base, base + 1, base + 2});
  MeshLabelConfig cfg;
  cfg.sample.density = 20;
  PointCloud pc = sample_mesh(m, cfg.sample);
  label_by_x(pc);
  FaceLabelStats st;
  auto lab = face_majority_labels(m, pc, cfg, &st);
  EXPECT_EQ(st.filled, 1u);
  EXPECT_EQ(lab.back(), 6);
  cfg.fill_unsampled = false;
  lab = face_majority_labels(m, pc, cfg, &st);
  EXPECT_EQ(lab.back(), -1);
  EXPECT_EQ(st.unlabelled, 1u);
}

TEST(MeshLabels, WritersPerClassPlyGroups) {
  Mesh m = strip();
  std::vector<int32_t> lab(m.face_count());
  for (size_t f = 0; f < lab.size(); ++f) lab[f] = truth_code(m, f);
  TempDir d;
  MeshLabelConfig cfg;
  FaceLabelStats st;
  st.faces = m.face_count();
  auto files = write_labelled_mesh(m, lab, d.file("out"), cfg, st);
  ASSERT_EQ(files.size(), 3u);  // two OBJs + areas
  Mesh g = read_mesh(d.file("out_ground.obj")), b = read_mesh(d.file("out_building.obj"));
  EXPECT_NEAR(g.total_area(), 24.0, 1e-4);
  EXPECT_NEAR(b.total_area(), 16.0, 1e-4);
  Eigen::Vector3d lo, hi;
  b.bounds(lo, hi);
  EXPECT_NEAR(lo.x(), 700006, 1e-3);  // world coordinates kept
  std::string js = slurp(d.file("out_areas.json"));
  EXPECT_NE(js.find("\"name\": \"building\", \"faces\": 32, \"area_m2\": 16.0000"), std::string::npos) << js;

  cfg.output = "ply";
  files = write_labelled_mesh(m, lab, d.file("p"), cfg, st);
  EXPECT_TRUE(fs::exists(d.file("p.ply")));
  std::string head = slurp(d.file("p.ply")).substr(0, 400);
  EXPECT_NE(head.find("property int label"), std::string::npos);
  EXPECT_EQ(read_mesh(d.file("p.ply")).face_count(), m.face_count());

  cfg.output = "obj_groups";
  write_labelled_mesh(m, lab, d.file("g"), cfg, st);
  std::string obj = slurp(d.file("g.obj"));
  EXPECT_NE(obj.find("\ng ground\n"), std::string::npos);
  EXPECT_NE(obj.find("\ng building\n"), std::string::npos);
}

TEST(MeshLabels, ReadCloudSamplesMeshes) {
  // Without the mesh library's handlers a mesh is refused, naming the file ...
  set_mesh_input_handlers({});
  try {
    read_cloud(asset("textured_quad.obj"));
    ADD_FAILURE() << "a mesh was read without mesh inputs enabled";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("textured_quad.obj"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("terraseg-mesh-sample"), std::string::npos) << e.what();
  }
  // ... and with them read_cloud / open_reader accept meshes (sampled with the process-wide options)
  enable_mesh_inputs();
  PointCloud pc = read_cloud(asset("textured_quad.obj"));
  EXPECT_NEAR(double(pc.size()), 16 * mesh_sample_defaults().density, 1);
  EXPECT_TRUE(pc.has_rgb());
  MeshSampleConfig saved = mesh_sample_defaults(), c = saved;
  c.density = 50;
  set_mesh_sample_defaults(c);
  EXPECT_NEAR(double(read_cloud(asset("textured_quad.obj")).size()), 800, 1);
  TempDir d;
  write_file(d.file("q.glb"), quad_glb(10.0f));
  auto r = open_reader(d.file("q.glb"));
  EXPECT_NEAR(double(r->header().point_count), 5000, 1);
  PointCloud chunk;
  size_t total = 0, n;
  while ((n = r->read(chunk, 1000)) > 0) total += n;
  EXPECT_EQ(total, r->header().point_count);
  // a PLY with faces is a mesh; without faces a point cloud
  Mesh m = strip();
  write_mesh_ply(m, d.file("m.ply"));
  EXPECT_NEAR(double(read_cloud(d.file("m.ply")).size()), 40 * 50, 1);
  set_mesh_sample_defaults(saved);
  // a bad mesh through read_cloud is still a one-line error naming the file
  write_file(d.file("bad.b3dm"), make_b3dm(quad_glb(1.0f), "{}", "XXXX"));
  try {
    read_cloud(d.file("bad.b3dm"));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.b3dm"), std::string::npos) << e.what();
  }
}

TEST(MeshLabels, CliSampleThenLabel) {
  TempDir d;
  Mesh m = strip();
  write_mesh_obj(m, d.file("strip.obj"));
  auto r = run_binary("terraseg-mesh-sample", {d.file("strip.obj"), d.file("pts.las"), "--density", "25", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("points 1000"), std::string::npos) << r.out;
  PointCloud pc = read_cloud(d.file("pts.las"));
  ASSERT_NE(pc.find_extra("face_index"), nullptr);
  ASSERT_NE(pc.find_extra("normal_z"), nullptr);
  pc.set_origin(m.origin);
  label_by_x(pc);
  write_cloud(pc, d.file("labelled.las"));
  r = run_binary("terraseg-mesh-label", {d.file("strip.obj"), d.file("labelled.las"), d.file("out/strip"), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("face_index"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(d.file("out/strip_ground.obj")));
  EXPECT_TRUE(fs::exists(d.file("out/strip_building.obj")));
  std::string js = slurp(d.file("out/strip_areas.json"));
  EXPECT_NE(js.find("\"name\": \"ground\", \"faces\": 48, \"area_m2\": 24.0000"), std::string::npos) << js;
  // --truth: face-area agreement with labels transferred from truth points
  r = run_binary("terraseg-mesh-label", {d.file("strip.obj"), d.file("labelled.las"), d.file("out2/strip"), "--truth",
                                         d.file("labelled.las"), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const size_t at = r.out.find("face-area agreement ");
  ASSERT_NE(at, std::string::npos) << r.out;
  EXPECT_GE(std::stod(r.out.substr(at + 20)), 99.0) << r.out;
  // bad inputs: one line, non-zero, nothing written
  r = run_binary("terraseg-mesh-sample", {source_dir() + "/tests/data/assets/missing_texture.obj", d.file("x.las")});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("does_not_exist.png"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(d.file("x.las")));
  std::ofstream(d.file("broken.glb")) << "glTF\x02garbage";
  r = run_binary("terraseg-mesh-sample", {d.file("broken.glb"), d.file("y.las")});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("corrupt GLB"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d.file("y.las")));
  std::ofstream(d.file("bad.yaml")) << "density: 0\n";
  r = run_binary("terraseg-mesh-sample", {d.file("strip.obj"), d.file("z.las"), "--config", d.file("bad.yaml")});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("density"), std::string::npos) << r.err;
}
