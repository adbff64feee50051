// Small in-test mesh builders for the mesh tests: GLB / b3dm / tileset
// writers and the hand-made texture's known texel values.
#pragma once
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "data/mesh/mesh.hpp"
#include "test_support.hpp"

namespace terraseg::test {

inline std::string asset(const std::string& name) { return source_dir() + "/tests/data/assets/" + name; }

// Texel (x, y) of tests/data/assets/checker4x4.png (y = row from the top), 0..255.
inline void checker_texel(int x, int y, double rgb[3]) {
  x = ((x % 4) + 4) % 4;
  y = ((y % 4) + 4) % 4;
  rgb[0] = 30 + 60 * x;
  rgb[1] = 20 + 70 * y;
  rgb[2] = (x * y * 13 + 40) % 256;
}
// Independent bilinear lookup of the checker at (u, v), glTF convention (v down), repeat wrap, 0..255.
inline void checker_bilinear(double u, double v, double out[3]) {
  double fx = u * 4 - 0.5, fy = v * 4 - 0.5;
  int x0 = int(std::floor(fx)), y0 = int(std::floor(fy));
  double ax = fx - x0, ay = fy - y0;
  double a[3], b[3], c[3], d[3];
  checker_texel(x0, y0, a);
  checker_texel(x0 + 1, y0, b);
  checker_texel(x0, y0 + 1, c);
  checker_texel(x0 + 1, y0 + 1, d);
  for (int k = 0; k < 3; ++k) out[k] = (a[k] * (1 - ax) + b[k] * ax) * (1 - ay) + (c[k] * (1 - ax) + d[k] * ax) * ay;
}

inline void put_u32(std::vector<uint8_t>& o, uint32_t v) {
  for (int i = 0; i < 4; ++i) o.push_back(uint8_t(v >> (8 * i)));
}
template <class T>
void put(std::vector<uint8_t>& o, T v) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  o.insert(o.end(), b, b + sizeof(T));
}

inline std::vector<uint8_t> make_glb(std::string json, std::vector<uint8_t> bin) {
  while (json.size() % 4) json += ' ';
  while (bin.size() % 4) bin.push_back(0);
  std::vector<uint8_t> o;
  const uint32_t total = 12 + 8 + uint32_t(json.size()) + (bin.empty() ? 0 : 8 + uint32_t(bin.size()));
  o.insert(o.end(), {'g', 'l', 'T', 'F'});
  put_u32(o, 2);
  put_u32(o, total);
  put_u32(o, uint32_t(json.size()));
  put_u32(o, 0x4E4F534Au);  // JSON
  o.insert(o.end(), json.begin(), json.end());
  if (!bin.empty()) {
    put_u32(o, uint32_t(bin.size()));
    put_u32(o, 0x004E4942u);  // BIN
    o.insert(o.end(), bin.begin(), bin.end());
  }
  return o;
}

inline std::vector<uint8_t> make_b3dm(const std::vector<uint8_t>& glb, std::string feature_json,
                                      const char magic[4] = "b3dm") {
  while ((28 + feature_json.size()) % 8) feature_json += ' ';
  std::vector<uint8_t> o(magic, magic + 4);
  put_u32(o, 1);
  put_u32(o, uint32_t(28 + feature_json.size() + glb.size()));
  put_u32(o, uint32_t(feature_json.size()));
  put_u32(o, 0);
  put_u32(o, 0);
  put_u32(o, 0);
  o.insert(o.end(), feature_json.begin(), feature_json.end());
  o.insert(o.end(), glb.begin(), glb.end());
  return o;
}

inline void write_file(const std::string& path, const std::vector<uint8_t>& d) {
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(d.data()), std::streamsize(d.size()));
}

// A GLB with one float quad (glTF coordinates) of side `s` in the x-z plane
// (y = 0, i.e. a horizontal square after y-up -> z-up), two triangles, and a
// node translation (tx, ty, tz).
inline std::vector<uint8_t> quad_glb(float s, double tx = 0, double ty = 0, double tz = 0) {
  std::vector<uint8_t> bin;
  const float p[4][3] = {{0, 0, 0}, {s, 0, 0}, {s, 0, -s}, {0, 0, -s}};
  for (auto& v : p)
    for (float c : v) put(bin, c);
  const uint16_t idx[6] = {0, 1, 2, 0, 2, 3};
  for (uint16_t i : idx) put(bin, i);
  char json[1500];
  std::snprintf(json, sizeof json,
                R"({"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
"nodes":[{"mesh":0,"translation":[%.6f,%.6f,%.6f]}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],
"buffers":[{"byteLength":60}],
"bufferViews":[{"buffer":0,"byteOffset":0,"byteLength":48},{"buffer":0,"byteOffset":48,"byteLength":12}],
"accessors":[{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,%f],"max":[%f,0,0]},
{"bufferView":1,"componentType":5123,"count":6,"type":"SCALAR"}]})",
                tx, ty, tz, -s, s);
  return make_glb(json, bin);
}

}  // namespace terraseg::test
