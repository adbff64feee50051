// Labelled meshes -> labelled points: face labels from PLY face properties,
// OBJ groups, glTF mesh and material names through the YAML map; face colours
// without textures; scoring by face area; require_textures: false through
// terraseg-mesh-sample and terraseg-mesh-label alike.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_face_labels.hpp"
#include "data/mesh/mesh_labels.hpp"
#include "data/mesh/mesh_sample.hpp"
#include "data/test_mesh_fixtures.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace terraseg;
using namespace terraseg::test;

namespace {
// A 4 x 1 strip of unit squares (8 faces): raw labels 1, 3, 5, 9 per square
// (SUM ground, building, vehicle, and a value the SUM map does not name).
Mesh labelled_strip() {
  Mesh m;
  for (int i = 0; i <= 4; ++i) {
    m.vertices.emplace_back(float(i), 0.f, 0.f);
    m.vertices.emplace_back(float(i), 1.f, 0.f);
  }
  const int raw[4] = {1, 3, 5, 9};
  FaceProperty lab{"label", {}};
  for (uint32_t i = 0; i < 4; ++i) {
    m.faces.push_back({2 * i, 2 * i + 2, 2 * i + 3});
    m.faces.push_back({2 * i, 2 * i + 3, 2 * i + 1});
    lab.values.insert(lab.values.end(), {raw[i], raw[i]});
    m.face_colors.insert(m.face_colors.end(), 2, Eigen::Vector4f(0.1f * i, 0.5f, 1.0f, 1.0f));
  }
  m.face_properties.push_back(lab);
  return m;
}

MeshLabelSourceConfig sum_labels() {
  MeshLabelSourceConfig c;
  c.source = "property";
  c.map = {"0=1", "1=2", "2=5", "3=6", "4=9", "5=64", "6=65"};
  return c;
}

MeshSampleConfig sum_sampling(double density) {
  MeshSampleConfig sc;
  sc.density = density;
  sc.labels = sum_labels();
  return sc;
}

std::vector<uint8_t> two_named_meshes_glb() {
  std::vector<uint8_t> bin;
  const float p[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 0, -1}, {0, 0, -1}};
  for (auto& v : p)
    for (float c : v) put(bin, c);
  const uint16_t idx[6] = {0, 1, 2, 0, 2, 3};
  for (uint16_t i : idx) put(bin, i);
  const std::string json = R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0,1]}],
"nodes":[{"mesh":0},{"mesh":1,"translation":[2,0,0]}],
"materials":[{"name":"tiles"},{"name":"asphalt"}],
"meshes":[{"name":"roof","primitives":[{"attributes":{"POSITION":0},"indices":1,"material":0}]},
{"name":"street","primitives":[{"attributes":{"POSITION":0},"indices":1,"material":1}]}],
"buffers":[{"byteLength":60}],
"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":12}],
"accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,-1],"max":[1,0,0]},
{"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"}]})";
  return make_glb(json, bin);
}

std::map<int, size_t> class_counts(const PointCloud& pc) {
  std::map<int, size_t> n;
  for (uint8_t c : pc.classification) n[c]++;
  return n;
}
}  // namespace

TEST(MeshFaceLabels, PlyPropertyThroughTheSumMap) {
  Mesh m = labelled_strip();
  auto codes = face_label_codes(m, sum_labels(), "strip");
  EXPECT_EQ(codes, (std::vector<int32_t>{2, 2, 6, 6, 64, 64, 1, 1}));  // 9 is unmapped -> 1
  MeshLabelSourceConfig c = sum_labels();
  c.unmapped = 0;
  EXPECT_EQ(face_label_codes(m, c, "strip")[7], 0);
  // no map: the property values are the codes
  c.map.clear();
  EXPECT_EQ(face_label_codes(m, c, "strip")[2], 3);
  m.face_properties[0].values[0] = 300;
  EXPECT_THROW(face_label_codes(m, c, "strip"), Error);
  // a property the mesh lacks is an error naming it; none gives no labels
  c.property = "semantic";
  try {
    face_label_codes(m, c, "strip");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("semantic"), std::string::npos) << e.what();
  }
  c.source = "none";
  EXPECT_TRUE(face_label_codes(m, c, "strip").empty());
}

TEST(MeshFaceLabels, SampledPointsCarryLabelsAndFaceColours) {
  Mesh m = labelled_strip();
  MeshSampleConfig sc = sum_sampling(400);
  PointCloud pc = sample_mesh(m, sc, "strip");
  ASSERT_TRUE(pc.has_classification());
  ASSERT_TRUE(pc.has_rgb());
  const ExtraDim* fi = pc.find_extra("face_index");
  ASSERT_NE(fi, nullptr);
  const std::vector<int> expect = {2, 2, 6, 6, 64, 64, 1, 1};
  for (size_t i = 0; i < pc.size(); ++i) {
    const size_t f = size_t(fi->values[i]);
    ASSERT_EQ(pc.classification[i], expect[f]) << "point " << i;
    // the face colour (no texture, no vertex colours): red = 0.1 * square index
    EXPECT_EQ(pc.rgb[i][0], uint16_t(std::lround(0.1f * float(f / 2) * 255.0f) * 257)) << "point " << i;
  }
  auto n = class_counts(pc);
  EXPECT_NEAR(double(n[6]), 400, 1);  // 1 m2 of building faces at 400 pts/m2
  sc.color = "face";
  EXPECT_TRUE(sample_mesh(m, sc, "strip").has_rgb());
  m.face_colors.clear();
  EXPECT_THROW(sample_mesh(m, sc, "strip"), Error);
}

TEST(MeshFaceLabels, ObjGroupsAndGltfMeshAndMaterialNames) {
  TempDir d;
  std::ofstream(d.file("g.obj")) << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n"
                                    "g building\nf 1 2 3\nf 1 3 4\ng ground\nf 2 5 6\nf 2 6 3\n";
  Mesh obj = read_mesh(d.file("g.obj"));
  MeshLabelSourceConfig c;
  c.source = "group";
  c.map = {"ground=2", "building=6"};
  auto codes = face_label_codes(obj, c, "g.obj");
  ASSERT_EQ(codes.size(), 4u);
  EXPECT_EQ(std::count(codes.begin(), codes.end(), 6), 2);
  EXPECT_EQ(std::count(codes.begin(), codes.end(), 2), 2);
  for (size_t f = 0; f < 4; ++f)  // the building faces are the ones at x < 1
    EXPECT_EQ(codes[f], obj.face_centroid(f).x() < 1 ? 6 : 2) << f;
  c.source = "auto";
  EXPECT_EQ(face_label_codes(obj, c, "g.obj"), codes);
  c.map.clear();
  c.source = "group";
  EXPECT_THROW(face_label_codes(obj, c, "g.obj"), Error);  // names need a map

  write_file(d.file("two.glb"), two_named_meshes_glb());
  Mesh g = read_mesh(d.file("two.glb"));
  ASSERT_EQ(g.face_count(), 4u);
  c.source = "group";
  c.map = {"roof=6", "street=2"};
  auto gc = face_label_codes(g, c, "two.glb");
  c.source = "material";
  c.map = {"tiles=6", "asphalt=2"};
  EXPECT_EQ(face_label_codes(g, c, "two.glb"), gc);
  for (size_t f = 0; f < 4; ++f) EXPECT_EQ(gc[f], g.face_centroid(f).x() + g.origin.x() < 1.5 ? 6 : 2) << f;
}

TEST(MeshFaceLabels, FaceAreaVotesWeighByArea) {
  Mesh m = labelled_strip();
  PointCloud truth = sample_mesh(m, sum_sampling(100), "strip");
  PointCloud pred = truth;
  const ExtraDim* fi = pred.find_extra("face_index");
  for (size_t i = 0; i < pred.size(); ++i)  // the prediction calls the first square building
    if (fi->values[i] < 2) pred.classification[i] = 6;
  auto votes = face_area_votes(m, truth, pred, "pred");
  ASSERT_EQ(votes.size(), 8u);
  double wrong = 0, total = 0;
  for (const auto& v : votes) {
    total += v.area;
    if (v.truth != v.pred) wrong += v.area;
  }
  EXPECT_NEAR(total, 4.0, 1e-6);
  EXPECT_NEAR(wrong, 1.0, 1e-6);
  pred.extra.clear();
  truth.extra.clear();
  EXPECT_THROW(face_area_votes(m, truth, pred, "pred"), Error);
}

TEST(MeshFaceLabels, CliNoTextureRequiredThroughSampleLabelAndEval) {
  TempDir d;
  // A labelled PLY whose texture file is absent: sampling and labelling back both honour
  // require_textures: false from the one --mesh-config file.
  Mesh m = labelled_strip();
  write_mesh_ply(m, d.file("strip.ply"), m.face_properties);
  {
    std::ifstream in(d.file("strip.ply"), std::ios::binary);
    std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    s.insert(s.find("element vertex"), "comment TextureFile strip_texture.jpg\n");
    std::ofstream(d.file("strip.ply"), std::ios::binary | std::ios::trunc) << s;
  }
  const std::string cfg = source_dir() + "/configs/mesh-sum.yaml";
  auto r = run_binary("terraseg-mesh-sample", {d.file("strip.ply"), d.file("strict.las"), "-q"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("strip_texture.jpg"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d.file("strict.las")));
  r = run_binary("terraseg-mesh-sample",
                 {"--mesh-config", cfg, d.file("strip.ply"), d.file("pts.las"), "--density", "50", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  PointCloud pc = read_cloud(d.file("pts.las"));
  auto n = class_counts(pc);
  EXPECT_NEAR(double(n[2]), 50, 1);
  EXPECT_NEAR(double(n[6]), 50, 1);
  EXPECT_TRUE(pc.has_rgb());
  r = run_binary("terraseg-mesh-label", {d.file("strip.ply"), d.file("pts.las"), d.file("out/strip"), "-q"});
  EXPECT_NE(r.exit_code, 0) << "the default still requires the texture";
  r = run_binary("terraseg-mesh-label", {"--mesh-config", cfg, d.file("strip.ply"), d.file("pts.las"),
                                         d.file("out/strip"), "--output", "ply", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Mesh back = read_mesh(d.file("out/strip.ply"));
  const FaceProperty* lab = back.find_face_property("label");
  ASSERT_NE(lab, nullptr);
  EXPECT_EQ(lab->values, (std::vector<int32_t>{2, 2, 6, 6, 64, 64, 1, 1}));
  // terraseg-eval by face area: the same cloud as truth and prediction scores 1
  r = run_binary("terraseg-eval", {"--mesh-config", cfg, "--truth", d.file("pts.las"), "--pred", d.file("pts.las"),
                                   "--mesh", d.file("strip.ply"), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("face-area accuracy 1.0000 over 2.000 m2"), std::string::npos) << r.out;
}
