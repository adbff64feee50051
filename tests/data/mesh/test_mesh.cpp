// Mesh readers and writers: OBJ (+MTL, texture), PLY, glTF/GLB (quantized,
// Draco, embedded texture), b3dm (RTC_CENTER, legacy-safe header), tileset.json
// (transforms, level of detail), and the bad-input errors.
#include <draco/compression/encode.h>
#include <draco/mesh/triangle_soup_mesh_builder.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "data/core/error.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_b3dm.hpp"
#include "data/mesh/mesh_gltf.hpp"
#include "data/test_mesh_fixtures.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::test;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const terraseg::Error& e) {
    return e.what();
  }
  return "";
}
void expect_one_line(const std::string& msg, const std::string& needle, const std::string& file) {
  EXPECT_FALSE(msg.empty()) << "no error";
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  EXPECT_NE(msg.find(needle), std::string::npos) << msg;
  EXPECT_NE(msg.find(file), std::string::npos) << msg;
}
}  // namespace

TEST(Mesh, ReadsTexturedObj) {
  Mesh m = read_mesh(asset("textured_quad.obj"));
  ASSERT_EQ(m.face_count(), 2u);
  EXPECT_NEAR(m.total_area(), 16.0, 1e-9);
  ASSERT_EQ(m.textures.size(), 1u);
  EXPECT_EQ(m.textures[0].width, 4);
  EXPECT_EQ(m.textures[0].height, 4);
  // texel (2, 1) of the known texture
  Eigen::Vector4f t = m.textures[0].texel(2, 1);
  EXPECT_NEAR(t[0] * 255, 150, 1e-3);
  EXPECT_NEAR(t[1] * 255, 90, 1e-3);
  EXPECT_NEAR(t[2] * 255, 66, 1e-3);
  ASSERT_EQ(m.uvs.size(), m.vertices.size());
  ASSERT_EQ(m.face_material.size(), 2u);
  ASSERT_GE(m.face_material[0], 0);
  const Material& mat = m.materials[size_t(m.face_material[0])];
  EXPECT_EQ(mat.texture, 0);
  EXPECT_FLOAT_EQ(mat.base_color[0], 1.0f);  // Kd is the untextured fallback only
  // UVs flipped to the glTF convention: vertex at (0, 4) has OBJ uv (0, 1) -> (0, 0)
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    Eigen::Vector3d w = m.world(i);
    EXPECT_NEAR(m.uvs[i].x(), w.x() / 4, 1e-6);
    EXPECT_NEAR(m.uvs[i].y(), 1 - w.y() / 4, 1e-6);
  }
}

TEST(Mesh, MissingTextureIsAClearError) {
  std::string e = error_of([] { read_mesh(asset("missing_texture.obj")); });
  expect_one_line(e, "does_not_exist.png", "missing_texture.obj");
  EXPECT_NE(e.find("not found"), std::string::npos) << e;
  MeshReadOptions lax;
  lax.require_textures = false;
  Mesh m = read_mesh(asset("missing_texture.obj"), lax);
  EXPECT_EQ(m.face_count(), 1u);
  EXPECT_TRUE(m.textures.empty());
}

TEST(Mesh, ObjRoundTripKeepsLargeCoordinates) {
  TempDir d;
  Mesh m;
  m.origin = Eigen::Vector3d(652341.25, 6862210.5, 120.0);  // Lambert-93 sized
  m.vertices = {{0, 0, 0}, {1.234f, 0, 0.5f}, {0, 2.5f, 0.25f}};
  m.faces = {{0, 1, 2}};
  m.colors = {{1, 0, 0, 1}, {0, 1, 0, 1}, {0, 0, 1, 1}};
  write_mesh_obj(m, d.file("big.obj"));
  Mesh r = read_mesh(d.file("big.obj"));
  ASSERT_EQ(r.vertex_count(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    // find the same vertex (assimp may reorder)
    double best = 1e9;
    for (size_t j = 0; j < 3; ++j) best = std::min(best, (r.world(j) - m.world(i)).norm());
    EXPECT_LT(best, 1e-3) << "vertex " << i;  // float-only parsing would be off by ~0.5 m at y = 6.8e6
  }
  ASSERT_EQ(r.colors.size(), 3u);
}

TEST(Mesh, PlyWriteReadWithFaceProperty) {
  TempDir d;
  Mesh m;
  m.origin = Eigen::Vector3d(652341.25, 6862210.5, 120.0);
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  m.faces = {{0, 1, 2}, {0, 2, 3}};
  write_mesh_ply(m, d.file("q.ply"), {FaceProperty{"label", {2, 6}}});
  EXPECT_TRUE(is_mesh_file(d.file("q.ply")));
  Mesh r = read_mesh(d.file("q.ply"));
  EXPECT_EQ(r.face_count(), 2u);
  EXPECT_NEAR(r.total_area(), 1.0, 1e-6);
  Eigen::Vector3d lo, hi;
  r.bounds(lo, hi);
  EXPECT_NEAR(lo.x(), 652341.25, 1e-6);  // georeferenced coordinates survive (origin comment)
  EXPECT_NEAR(hi.y(), 6862211.5, 1e-6);
  // a PLY without faces is not a mesh
  std::ofstream(d.file("pts.ply")) << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                                      "property float z\nend_header\n0 0 0\n";
  EXPECT_FALSE(is_mesh_file(d.file("pts.ply")));
}

TEST(Mesh, GlbFloatQuadYUpToZUp) {
  TempDir d;
  write_file(d.file("q.glb"), quad_glb(2.0f, 10, 5, -3));
  Mesh m = read_mesh(d.file("q.glb"));
  ASSERT_EQ(m.face_count(), 2u);
  EXPECT_NEAR(m.total_area(), 4.0, 1e-6);
  Eigen::Vector3d lo, hi;
  m.bounds(lo, hi);
  // glTF translation (10, 5, -3) -> z-up (10, 3, 5)
  EXPECT_NEAR(lo.x(), 10, 1e-6);
  EXPECT_NEAR(hi.x(), 12, 1e-6);
  EXPECT_NEAR(lo.y(), 3, 1e-6);
  EXPECT_NEAR(hi.y(), 5, 1e-6);
  EXPECT_NEAR(lo.z(), 5, 1e-6);
  EXPECT_NEAR(hi.z(), 5, 1e-6);
  EXPECT_GT(m.face_normal(0).z(), 0.99f);
  MeshReadOptions keep;
  keep.gltf_y_up_to_z_up = false;
  Mesh k = read_mesh(d.file("q.glb"), keep);
  k.bounds(lo, hi);
  EXPECT_NEAR(lo.y(), 5, 1e-6);
  EXPECT_NEAR(hi.y(), 5, 1e-6);
}

TEST(Mesh, GlbQuantizedAttributes) {
  // KHR_mesh_quantization: normalized SHORT positions (byteStride 8), node
  // scale/translation dequantize; normalized USHORT UVs, normalized UBYTE colours.
  std::vector<uint8_t> bin;
  const int16_t p[4][3] = {{0, 0, 0}, {32767, 0, 0}, {32767, 0, -32767}, {0, 0, -32767}};
  for (auto& v : p) {
    for (int16_t c : v) put(bin, c);
    put(bin, int16_t(0));  // padding to the 8-byte stride
  }
  const uint16_t uv[4][2] = {{0, 0}, {65535, 0}, {65535, 65535}, {0, 65535}};
  for (auto& t : uv)
    for (uint16_t c : t) put(bin, c);
  const uint8_t col[4][4] = {{255, 0, 0, 255}, {0, 255, 0, 255}, {0, 0, 255, 255}, {255, 255, 255, 255}};
  for (auto& c : col)
    for (uint8_t x : c) put(bin, x);
  for (uint16_t i : {0, 1, 2, 0, 2, 3}) put(bin, uint16_t(i));
  std::string json = R"({"asset":{"version":"2.0"},"extensionsUsed":["KHR_mesh_quantization"],
"extensionsRequired":["KHR_mesh_quantization"],"scenes":[{"nodes":[0]}],
"nodes":[{"mesh":0,"scale":[10,10,10],"translation":[5,0,0]}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1,"COLOR_0":2},"indices":3}]}],
"buffers":[{"byteLength":76}],
"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":32,"byteStride":8},
{"buffer":0,"byteOffset":32,"byteLength":16},{"buffer":0,"byteOffset":48,"byteLength":16},
{"buffer":0,"byteOffset":64,"byteLength":12}],
"accessors":[{"bufferView":0,"componentType":5122,"normalized":true,"count":4,"type":"VEC3","min":[0,0,-32767],"max":[32767,0,0]},
{"bufferView":1,"componentType":5123,"normalized":true,"count":4,"type":"VEC2"},
{"bufferView":2,"componentType":5121,"normalized":true,"count":4,"type":"VEC4"},
{"bufferView":3,"componentType":5123,"count":6,"type":"SCALAR"}]})";
  TempDir d;
  write_file(d.file("qq.glb"), make_glb(json, bin));
  Mesh m = read_mesh(d.file("qq.glb"));
  ASSERT_EQ(m.face_count(), 2u);
  EXPECT_NEAR(m.total_area(), 100.0, 1e-3);
  Eigen::Vector3d lo, hi;
  m.bounds(lo, hi);
  EXPECT_NEAR(lo.x(), 5, 1e-5);
  EXPECT_NEAR(hi.x(), 15, 1e-5);
  EXPECT_NEAR(hi.y(), 10, 1e-5);
  ASSERT_EQ(m.uvs.size(), 4u);
  ASSERT_EQ(m.colors.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    Eigen::Vector3d w = m.world(i);
    EXPECT_NEAR(m.uvs[i].x(), (w.x() - 5) / 10, 1e-4);
    EXPECT_NEAR(m.uvs[i].y(), w.y() / 10, 1e-4);
  }
  EXPECT_FLOAT_EQ(m.colors[0][0], 1.0f);
  EXPECT_FLOAT_EQ(m.colors[1][1], 1.0f);
}

TEST(Mesh, GlbDracoPrimitive) {
  // Two triangles (a 3 x 2 rectangle in glTF x-z) compressed with libdraco.
  draco::TriangleSoupMeshBuilder b;
  b.Start(2);
  const int pa = b.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
  const float v[4][3] = {{0, 0, 0}, {3, 0, 0}, {3, 0, -2}, {0, 0, -2}};
  b.SetAttributeValuesForFace(pa, draco::FaceIndex(0), v[0], v[1], v[2]);
  b.SetAttributeValuesForFace(pa, draco::FaceIndex(1), v[0], v[2], v[3]);
  std::unique_ptr<draco::Mesh> dm = b.Finalize();
  ASSERT_TRUE(dm);
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 16);
  draco::EncoderBuffer eb;
  ASSERT_TRUE(enc.EncodeMeshToBuffer(*dm, &eb).ok());
  const uint32_t uid = dm->attribute(pa)->unique_id();
  std::vector<uint8_t> bin(eb.data(), eb.data() + eb.size());
  char json[1200];
  std::snprintf(json, sizeof json, R"({"asset":{"version":"2.0"},"extensionsUsed":["KHR_draco_mesh_compression"],
"extensionsRequired":["KHR_draco_mesh_compression"],"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1,
"extensions":{"KHR_draco_mesh_compression":{"bufferView":0,"attributes":{"POSITION":%u}}}}]}],
"buffers":[{"byteLength":%zu}],"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":%zu}],
"accessors":[{"componentType":5126,"count":%u,"type":"VEC3","min":[0,0,-2],"max":[3,0,0]},
{"componentType":5123,"count":6,"type":"SCALAR"}]})",
                uid, bin.size(), bin.size(), dm->num_points());
  TempDir d;
  write_file(d.file("draco.glb"), make_glb(json, bin));
  Mesh m = read_mesh(d.file("draco.glb"));
  ASSERT_EQ(m.face_count(), 2u);
  EXPECT_NEAR(m.total_area(), 6.0, 1e-3);
  Eigen::Vector3d lo, hi;
  m.bounds(lo, hi);
  EXPECT_NEAR(hi.x() - lo.x(), 3, 1e-3);
  EXPECT_NEAR(hi.y() - lo.y(), 2, 1e-3);
}

TEST(Mesh, GlbEmbeddedPngTexture) {
  std::ifstream f(asset("checker4x4.png"), std::ios::binary);
  std::vector<uint8_t> png((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  ASSERT_GT(png.size(), 8u);
  std::vector<uint8_t> bin;
  const float p[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 0, -1}, {0, 0, -1}};
  for (auto& v : p)
    for (float c : v) put(bin, c);
  const float uv[4][2] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
  for (auto& t : uv)
    for (float c : t) put(bin, c);
  for (uint16_t i : {0, 1, 2, 0, 2, 3}) put(bin, uint16_t(i));
  const size_t img_off = bin.size();
  bin.insert(bin.end(), png.begin(), png.end());
  char json[1600];
  std::snprintf(json, sizeof json, R"({"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0,"TEXCOORD_0":1},"indices":2,"material":0}]}],
"materials":[{"pbrMetallicRoughness":{"baseColorTexture":{"index":0},"baseColorFactor":[1,1,1,1]}}],
"textures":[{"source":0}],"images":[{"bufferView":3,"mimeType":"image/png"}],
"buffers":[{"byteLength":%zu}],
"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":32},
{"buffer":0,"byteOffset":80,"byteLength":12},{"buffer":0,"byteOffset":%zu,"byteLength":%zu}],
"accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,-1],"max":[1,0,0]},
{"bufferView":1,"componentType":5126,"count":4,"type":"VEC2"},{"bufferView":2,"componentType":5123,"count":6,"type":"SCALAR"}]})",
                (bin.size() + 3) / 4 * 4, img_off, png.size());
  TempDir d;
  write_file(d.file("tex.glb"), make_glb(json, bin));
  Mesh m = read_mesh(d.file("tex.glb"));
  ASSERT_EQ(m.textures.size(), 1u);
  EXPECT_EQ(m.textures[0].width, 4);
  Eigen::Vector4f t = m.textures[0].texel(3, 2);
  EXPECT_NEAR(t[0] * 255, 210, 1e-3);
  EXPECT_NEAR(t[1] * 255, 160, 1e-3);
  EXPECT_NEAR(t[2] * 255, 118, 1e-3);
  ASSERT_EQ(m.uvs.size(), 4u);
  // KHR_texture_transform (offset, scale) is baked into the UVs
  std::string tj = json;
  const std::string key = R"("baseColorTexture":{"index":0})";
  tj.replace(tj.find(key), key.size(),
             R"("baseColorTexture":{"index":0,"extensions":{"KHR_texture_transform":{"offset":[0.25,0.5],"scale":[0.5,2]}}})");
  write_file(d.file("tt.glb"), make_glb(tj, bin));
  Mesh mt = read_mesh(d.file("tt.glb"));
  ASSERT_EQ(mt.uvs.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR(mt.uvs[i].x(), 0.25 + 0.5 * m.uvs[i].x(), 1e-6);
    EXPECT_NEAR(mt.uvs[i].y(), 0.5 + 2.0 * m.uvs[i].y(), 1e-6);
  }
  // an embedded image that is not an image: clear error
  std::vector<uint8_t> bad = bin;
  for (size_t i = img_off; i < bad.size(); ++i) bad[i] = 0x5a;
  write_file(d.file("badimg.glb"), make_glb(json, bad));
  std::string e = error_of([&] { read_mesh(d.file("badimg.glb")); });
  EXPECT_FALSE(e.empty());
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  EXPECT_NE(e.find("badimg.glb"), std::string::npos) << e;
}

TEST(Mesh, CorruptGlbIsAClearError) {
  TempDir d;
  auto glb = quad_glb(1.0f);
  // 1. truncated in the middle of the JSON chunk
  write_file(d.file("trunc.glb"), std::vector<uint8_t>(glb.begin(), glb.begin() + 40));
  expect_one_line(error_of([&] { read_mesh(d.file("trunc.glb")); }), "corrupt GLB", "trunc.glb");
  // 2. JSON chunk overwritten with garbage
  auto bad = glb;
  for (size_t i = 20; i < 60; ++i) bad[i] = uint8_t('#');
  write_file(d.file("garbage.glb"), bad);
  expect_one_line(error_of([&] { read_mesh(d.file("garbage.glb")); }), "corrupt GLB", "garbage.glb");
  // 3. not a GLB at all but named .glb
  std::ofstream(d.file("text.glb")) << "hello world, not a model";
  expect_one_line(error_of([&] { read_mesh(d.file("text.glb")); }), "corrupt GLB", "text.glb");
  // 4. accessor pointing past its buffer
  std::string json = R"({"asset":{"version":"2.0"},"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],"buffers":[{"byteLength":12}],
"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":12}],
"accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}]})";
  write_file(d.file("short.glb"), make_glb(json, std::vector<uint8_t>(12, 0)));
  std::string e = error_of([&] { read_mesh(d.file("short.glb")); });
  EXPECT_FALSE(e.empty());
  EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  EXPECT_NE(e.find("short.glb"), std::string::npos) << e;
}

TEST(Mesh, B3dmRtcCenter) {
  TempDir d;
  auto glb = quad_glb(2.0f);
  write_file(d.file("t.b3dm"),
             make_b3dm(glb, R"({"BATCH_LENGTH":0,"RTC_CENTER":[1000.5,2000.25,30]})"));
  MeshReadOptions o;
  o.tileset_frame = "ecef";
  B3dmInfo info;
  Mesh m = read_b3dm_file(d.file("t.b3dm"), o, &info);
  EXPECT_TRUE(info.has_rtc_center);
  EXPECT_FALSE(info.legacy_header);
  Eigen::Vector3d lo, hi;
  m.bounds(lo, hi);
  EXPECT_NEAR(lo.x(), 1000.5, 1e-6);
  EXPECT_NEAR(lo.y(), 2000.25, 1e-6);
  EXPECT_NEAR(hi.y(), 2002.25, 1e-6);
  EXPECT_NEAR(lo.z(), 30, 1e-6);
  // read_mesh dispatches by magic
  EXPECT_EQ(detect_mesh_format(d.file("t.b3dm")), MeshFormat::b3dm);
  EXPECT_EQ(read_mesh(d.file("t.b3dm"), o).face_count(), 2u);
}

TEST(Mesh, B3dmBinaryRtcAndLegacyHeader) {
  auto glb = quad_glb(2.0f);
  // RTC_CENTER in the feature table binary (FLOAT VEC3 at byteOffset 0)
  std::string ft = R"({"BATCH_LENGTH":0,"RTC_CENTER":{"byteOffset":0}})";
  while ((28 + ft.size()) % 8) ft += ' ';
  std::vector<uint8_t> ftb;
  for (float v : {100.0f, 200.0f, 5.0f}) put(ftb, v);
  while (ftb.size() % 8) ftb.push_back(0);
  std::vector<uint8_t> b{'b', '3', 'd', 'm'};
  put_u32(b, 1);
  put_u32(b, uint32_t(28 + ft.size() + ftb.size() + glb.size()));
  put_u32(b, uint32_t(ft.size()));
  put_u32(b, uint32_t(ftb.size()));
  put_u32(b, 0);
  put_u32(b, 0);
  b.insert(b.end(), ft.begin(), ft.end());
  b.insert(b.end(), ftb.begin(), ftb.end());
  b.insert(b.end(), glb.begin(), glb.end());
  B3dmInfo info = parse_b3dm(b.data(), b.size(), "bin.b3dm");
  EXPECT_TRUE(info.has_rtc_center);
  EXPECT_DOUBLE_EQ(info.rtc_center.y(), 200.0);
  // legacy header 1: [magic version byteLength batchLength batchTableByteLength], then the GLB
  std::vector<uint8_t> l{'b', '3', 'd', 'm'};
  put_u32(l, 1);
  put_u32(l, uint32_t(20 + glb.size()));
  put_u32(l, 0);
  put_u32(l, 0);
  l.insert(l.end(), glb.begin(), glb.end());
  B3dmInfo li = parse_b3dm(l.data(), l.size(), "legacy.b3dm");
  EXPECT_TRUE(li.legacy_header);
  EXPECT_EQ(li.glb_offset, 20u);
  TempDir d;
  write_file(d.file("legacy.b3dm"), l);
  MeshReadOptions o;
  o.tileset_frame = "ecef";
  EXPECT_EQ(read_b3dm_file(d.file("legacy.b3dm"), o).face_count(), 2u);
}

TEST(Mesh, B3dmEcefToEnu) {
  // A 2 m quad placed by RTC_CENTER at an ECEF point (lat 45, lon 5, h 100).
  const double a = 6378137.0, f = 1 / 298.257223563, e2 = f * (2 - f);
  const double lat = 45 * M_PI / 180, lon = 5 * M_PI / 180, h = 100;
  const double N = a / std::sqrt(1 - e2 * std::sin(lat) * std::sin(lat));
  Eigen::Vector3d c((N + h) * std::cos(lat) * std::cos(lon), (N + h) * std::cos(lat) * std::sin(lon),
                    (N * (1 - e2) + h) * std::sin(lat));
  TempDir d;
  char ft[200];
  std::snprintf(ft, sizeof ft, R"({"BATCH_LENGTH":0,"RTC_CENTER":[%.4f,%.4f,%.4f]})", c.x(), c.y(), c.z());
  // the quad's own frame is ECEF-aligned; after ENU the area must be kept and z spread small
  write_file(d.file("e.b3dm"), make_b3dm(quad_glb(2.0f), ft));
  Mesh m = read_b3dm_file(d.file("e.b3dm"));  // default frame: enu
  EXPECT_NEAR(m.total_area(), 4.0, 1e-4);
  EXPECT_NE(m.crs.name.find("ENU"), std::string::npos);
  Eigen::Vector3d lo, hi;
  m.bounds(lo, hi);
  EXPECT_LT(hi.norm(), 10.0);  // near the ENU origin, not at 6e6
}

TEST(Mesh, B3dmWrongMagicIsAClearError) {
  TempDir d;
  write_file(d.file("bad.b3dm"), make_b3dm(quad_glb(1.0f), R"({"BATCH_LENGTH":0})", "i3dm"));
  std::string e = error_of([&] { read_b3dm_file(d.file("bad.b3dm")); });
  expect_one_line(e, "magic", "bad.b3dm");
  EXPECT_NE(e.find("i3dm"), std::string::npos) << e;
  // via read_mesh (extension .b3dm, magic wrong)
  expect_one_line(error_of([&] { read_mesh(d.file("bad.b3dm")); }), "expected 'b3dm'", "bad.b3dm");
  // truncated
  auto ok = make_b3dm(quad_glb(1.0f), R"({"BATCH_LENGTH":0})");
  write_file(d.file("trunc.b3dm"), std::vector<uint8_t>(ok.begin(), ok.begin() + 60));
  expect_one_line(error_of([&] { read_mesh(d.file("trunc.b3dm")); }), "truncated", "trunc.b3dm");
}

TEST(Mesh, TilesetLevelOfDetailAndTransforms) {
  TempDir d;
  // coarse root content: a 4 m quad; two fine children: 2 m quads, one moved by its own transform
  write_file(d.file("root.b3dm"), make_b3dm(quad_glb(4.0f), R"({"BATCH_LENGTH":0})"));
  write_file(d.file("c0.b3dm"), make_b3dm(quad_glb(2.0f), R"({"BATCH_LENGTH":0})"));
  write_file(d.file("c1.glb"), quad_glb(2.0f));
  std::ofstream(d.file("tileset.json")) << R"({
	"asset": {"version": "1.0"},
	"geometricError": 500,
	"root": {
		"transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 100,200,10,1],
		"geometricError": 50, "refine": "REPLACE",
		"boundingVolume": {"box": [0,0,0, 10,0,0, 0,10,0, 0,0,10]},
		"content": {"uri": "root.b3dm"},
		"children": [
			{"geometricError": 0, "boundingVolume": {"box": [0,0,0, 1,0,0, 0,1,0, 0,0,1]}, "content": {"uri": "c0.b3dm"}},
			{"geometricError": 0, "transform": [1,0,0,0, 0,1,0,0, 0,0,1,0, 2,0,0,1],
			 "boundingVolume": {"box": [0,0,0, 1,0,0, 0,1,0, 0,0,1]}, "content": {"uri": "c1.glb?v=3"}}
		]
	}
})";
  MeshReadOptions fine;
  fine.tileset_frame = "ecef";
  auto tiles = select_tiles(d.file("tileset.json"), fine);
  ASSERT_EQ(tiles.size(), 2u);
  EXPECT_NEAR(tiles[1].transform(0, 3), 102, 1e-9);
  Mesh m = read_tileset(d.file("tileset.json"), fine);
  EXPECT_NEAR(m.total_area(), 8.0, 1e-5);
  Eigen::Vector3d lo, hi;
  m.bounds(lo, hi);
  EXPECT_NEAR(lo.x(), 100, 1e-6);
  EXPECT_NEAR(hi.x(), 104, 1e-6);
  EXPECT_NEAR(lo.y(), 200, 1e-6);
  EXPECT_NEAR(lo.z(), 10, 1e-6);
  MeshReadOptions coarse = fine;
  coarse.tileset_max_geometric_error = 60;
  tiles = select_tiles(d.file("tileset.json"), coarse);
  ASSERT_EQ(tiles.size(), 1u);
  EXPECT_NEAR(read_tileset(d.file("tileset.json"), coarse).total_area(), 16.0, 1e-5);
  // ADD refinement keeps the parent content too
  std::ofstream(d.file("add.json")) << R"({"asset":{"version":"1.0"},"geometricError":100,"root":{"geometricError":50,
"refine":"ADD","content":{"url":"root.b3dm"},"children":[{"geometricError":0,"content":{"uri":"c0.b3dm"}}]}})";
  EXPECT_EQ(select_tiles(d.file("add.json"), fine).size(), 2u);
  // external tileset
  std::ofstream(d.file("outer.json")) << R"({"asset":{"version":"1.0"},"geometricError":100,"root":{"geometricError":100,
"transform":[1,0,0,0,0,1,0,0,0,0,1,0,0,0,-10,1],"content":{"uri":"tileset.json"}}})";
  Mesh o = read_tileset(d.file("outer.json"), fine);
  o.bounds(lo, hi);
  EXPECT_NEAR(lo.z(), 0, 1e-6);
  EXPECT_NEAR(o.total_area(), 8.0, 1e-5);
  EXPECT_TRUE(is_mesh_file(d.file("tileset.json")));
}

TEST(Mesh, TransformAppendSubset) {
  Mesh a;
  a.origin = Eigen::Vector3d(1e6, 2e6, 0);
  a.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  a.faces = {{0, 1, 2}};
  Mesh b = a;
  b.origin.x() += 10;
  b.colors = {{1, 0, 0, 1}, {1, 0, 0, 1}, {1, 0, 0, 1}};
  a.append(b);
  ASSERT_EQ(a.face_count(), 2u);
  ASSERT_EQ(a.colors.size(), 6u);
  EXPECT_NEAR(a.world(3).x(), 1e6 + 10, 1e-6);
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  T.translation() = Eigen::Vector3d(0.25, 0, 1);
  T.rotate(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  Eigen::Vector3d before = a.world(4);
  a.transform(T);
  EXPECT_LT((a.world(4) - T * before).norm(), 1e-3);
  EXPECT_NEAR(a.total_area(), 1.0, 1e-5);
  Mesh s = a.subset_faces({1});
  EXPECT_EQ(s.vertex_count(), 3u);
  EXPECT_EQ(s.colors.size(), 3u);
  EXPECT_LT((s.world(0) - a.world(3)).norm(), 1e-9);
}
