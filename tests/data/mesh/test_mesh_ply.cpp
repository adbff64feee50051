// The native PLY mesh reader: face properties (labels), face and vertex
// colours, MeshLab/SUM-style per-corner texcoords with TextureFile comments,
// binary endianness, and clear errors on bad files.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "data/core/error.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_ply.hpp"
#include "data/test_mesh_fixtures.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::test;

namespace {
// Two triangles of a 10 m square; face 0 red with label 3, face 1 green with label 1.
std::string labelled_ascii_ply(const std::string& texture_comment) {
  return "ply\nformat ascii 1.0\n" + texture_comment +
         "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
         "element face 2\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty int label\nend_header\n"
         "0 0 0\n10 0 0\n10 10 0\n0 10 0\n"
         "3 0 1 2 6 0 0 1 0 1 1 255 0 0 3\n"
         "3 0 2 3 6 0 0 1 1 0 1 0 255 0 1\n";
}
}  // namespace

TEST(MeshPly, FaceLabelsColoursAndTexcoords) {
  TempDir d;
  std::ofstream(d.file("m.ply")) << labelled_ascii_ply("");
  Mesh m = read_mesh(d.file("m.ply"));
  ASSERT_EQ(m.face_count(), 2u);
  EXPECT_NEAR(m.total_area(), 100.0, 1e-6);
  const FaceProperty* lab = m.find_face_property("label");
  ASSERT_NE(lab, nullptr);
  EXPECT_EQ(lab->values, (std::vector<int32_t>{3, 1}));
  ASSERT_EQ(m.face_colors.size(), 2u);
  EXPECT_NEAR(m.face_colors[0][0], 1.0f, 1e-6);
  EXPECT_NEAR(m.face_colors[1][1], 1.0f, 1e-6);
  EXPECT_NEAR(m.face_colors[1][0], 0.0f, 1e-6);
  // colour properties are colours, not face properties
  EXPECT_EQ(m.find_face_property("red"), nullptr);
  // per-corner texcoords give every triangle its own vertices; v is flipped to the glTF convention
  ASSERT_EQ(m.vertex_count(), 6u);
  ASSERT_EQ(m.uvs.size(), 6u);
  EXPECT_NEAR(m.uvs[m.faces[0][2]].x(), 1.0f, 1e-6);
  EXPECT_NEAR(m.uvs[m.faces[0][2]].y(), 0.0f, 1e-6);
  EXPECT_NEAR(m.uvs[m.faces[0][1]].y(), 1.0f, 1e-6);
}

TEST(MeshPly, MissingTextureFollowsRequireTextures) {
  TempDir d;
  std::ofstream(d.file("m.ply")) << labelled_ascii_ply("comment TextureFile gone.png\n");
  try {
    read_mesh(d.file("m.ply"));
    FAIL() << "a missing texture must be an error by default";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("gone.png"), std::string::npos) << e.what();
  }
  MeshReadOptions o;
  o.require_textures = false;
  Mesh m = read_mesh(d.file("m.ply"), o);
  EXPECT_TRUE(m.textures.empty());
  ASSERT_EQ(m.materials.size(), 1u);
  EXPECT_LT(m.materials[0].texture, 0);
  EXPECT_EQ(m.face_colors.size(), 2u);
}

TEST(MeshPly, TextureFileIsUsedWithTexnumber) {
  TempDir d;
  std::filesystem::copy_file(asset("checker4x4.png"), d.file("checker4x4.png"));
  std::string ply = labelled_ascii_ply("comment TextureFile checker4x4.png\n");
  // add a texnumber property (0 for both faces)
  ply.replace(ply.find("property int label"), 18, "property int label\nproperty int texnumber");
  ply.replace(ply.find("255 0 0 3\n"), 10, "255 0 0 3 0\n");
  ply.replace(ply.find("0 255 0 1\n"), 10, "0 255 0 1 0\n");
  std::ofstream(d.file("m.ply")) << ply;
  Mesh m = read_mesh(d.file("m.ply"));
  ASSERT_EQ(m.textures.size(), 1u);
  EXPECT_EQ(m.textures[0].width, 4);
  EXPECT_EQ(m.face_material, (std::vector<int32_t>{0, 0}));
  EXPECT_EQ(m.find_face_property("texnumber"), nullptr);
  EXPECT_NE(m.find_face_property("label"), nullptr);
}

TEST(MeshPly, BinaryBigEndianQuadIsFanTriangulated) {
  TempDir d;
  std::string h =
      "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      "element face 1\nproperty list uchar uint vertex_indices\nproperty ushort class\nend_header\n";
  std::vector<uint8_t> body;
  auto be = [&](const void* p, size_t n) {
    const uint8_t* b = static_cast<const uint8_t*>(p);
    for (size_t i = 0; i < n; ++i) body.push_back(b[n - 1 - i]);
  };
  const double xyz[4][3] = {{652000, 6862000, 10}, {652002, 6862000, 10}, {652002, 6862003, 10}, {652000, 6862003, 10}};
  for (int v = 0; v < 4; ++v) {
    for (int k = 0; k < 3; ++k) be(&xyz[v][k], 8);
    body.insert(body.end(), {uint8_t(10 * v), 100, 200});
  }
  body.push_back(4);
  for (uint32_t i = 0; i < 4; ++i) be(&i, 4);
  const uint16_t cls = 6;
  be(&cls, 2);
  {
    std::ofstream o(d.file("b.ply"), std::ios::binary);
    o << h;
    o.write(reinterpret_cast<const char*>(body.data()), std::streamsize(body.size()));
  }
  Mesh m = read_mesh(d.file("b.ply"));
  ASSERT_EQ(m.face_count(), 2u);  // the quad as a fan of two triangles
  EXPECT_NEAR(m.total_area(), 6.0, 1e-4);
  Eigen::Vector3d lo, hi;
  m.bounds(lo, hi);
  EXPECT_NEAR(lo.x(), 652000.0, 1e-6);  // large coordinates: local to a rounded origin
  EXPECT_NEAR(hi.y(), 6862003.0, 1e-6);
  ASSERT_EQ(m.colors.size(), 4u);
  EXPECT_NEAR(m.colors[3][0], 30 / 255.0f, 1e-6);
  const FaceProperty* c = m.find_face_property("class");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->values, (std::vector<int32_t>{6, 6}));
}

TEST(MeshPly, BadFilesAreClearErrors) {
  TempDir d;
  auto expect_error = [&](const std::string& body, const std::string& needle) {
    std::ofstream(d.file("bad.ply"), std::ios::trunc) << body;
    try {
      read_ply_mesh(d.file("bad.ply"));
      ADD_FAILURE() << "no error for: " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("bad.ply"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  expect_error(head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "references vertex 7");
  expect_error(head + "0 0 0\n1 0 0\n", "truncated");
  expect_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty quux x\nend_header\n", "quux");
  expect_error("ply\nformat ascii 1.0\nelement vertex 0\n", "end_header");
}
