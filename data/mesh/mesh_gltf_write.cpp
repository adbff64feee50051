#include "data/mesh/mesh_gltf_write.hpp"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <tuple>
#include <nlohmann/json.hpp>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"

namespace fs = std::filesystem;

namespace terraseg {

namespace {

using json = nlohmann::json;

// Face colours become vertex colours on unshared corners (glTF has no face colours).
Mesh face_colors_to_vertices(const Mesh& m) {
  if (!m.colors.empty() || m.face_colors.empty()) return m;
  Mesh out = m;
  out.vertices.clear(), out.uvs.clear(), out.faces.clear();
  for (size_t f = 0; f < m.faces.size(); ++f) {
    std::array<uint32_t, 3> t;
    for (int k = 0; k < 3; ++k) {
      t[k] = uint32_t(out.vertices.size());
      out.vertices.push_back(m.vertices[m.faces[f][k]]);
      out.colors.push_back(m.face_colors[f]);
      if (!m.uvs.empty()) out.uvs.push_back(m.uvs[m.faces[f][k]]);
    }
    out.faces.push_back(t);
  }
  return out;
}

// The binary buffer with its bufferViews and accessors.
struct Buffers {
  std::vector<uint8_t> bin;
  json views = json::array(), accessors = json::array();

  int add(const void* data, size_t bytes, int target, json accessor) {
    while (bin.size() % 4) bin.push_back(0);
    json v = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}, {"target", target}};
    const uint8_t* p = static_cast<const uint8_t*>(data);
    bin.insert(bin.end(), p, p + bytes);
    views.push_back(v);
    accessor["bufferView"] = int(views.size()) - 1;
    accessors.push_back(accessor);
    return int(accessors.size()) - 1;
  }
};

// One primitive: the faces of `part` with material `material` (-1 none).
json primitive(const Mesh& part, Buffers& b) {
  std::vector<float> pos;
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e30f), hi = -lo;
  for (const auto& v : part.vertices) {
    const Eigen::Vector3f g(v.x(), v.z(), -v.y());  // z-up -> glTF y-up
    lo = lo.cwiseMin(g), hi = hi.cwiseMax(g);
    pos.insert(pos.end(), {g.x(), g.y(), g.z()});
  }
  json attrs;
  attrs["POSITION"] = b.add(pos.data(), pos.size() * 4, 34962,
                            {{"componentType", 5126}, {"count", part.vertices.size()}, {"type", "VEC3"},
                             {"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}});
  if (!part.colors.empty()) {
    std::vector<float> col;
    for (const auto& c : part.colors) col.insert(col.end(), {c[0], c[1], c[2], c[3]});
    attrs["COLOR_0"] = b.add(col.data(), col.size() * 4, 34962,
                             {{"componentType", 5126}, {"count", part.colors.size()}, {"type", "VEC4"}});
  }
  std::vector<uint32_t> idx;
  for (const auto& t : part.faces) idx.insert(idx.end(), t.begin(), t.end());
  json p = {{"attributes", attrs}, {"mode", 4}};
  p["indices"] = b.add(idx.data(), idx.size() * 4, 34963,
                       {{"componentType", 5125}, {"count", idx.size()}, {"type", "SCALAR"}});
  return p;
}

// Faces by (group, material, face property values); group -1 = no group.
using FaceSetKey = std::tuple<int32_t, int32_t, std::vector<int32_t>>;
std::map<FaceSetKey, std::vector<size_t>> face_sets(const Mesh& m) {
  std::map<FaceSetKey, std::vector<size_t>> sets;
  for (size_t f = 0; f < m.faces.size(); ++f) {
    const int32_t g = m.face_group.empty() ? -1 : m.face_group[f];
    const int32_t mt = m.face_material.empty() ? -1 : m.face_material[f];
    std::vector<int32_t> props;
    for (const auto& fp : m.face_properties) props.push_back(f < fp.values.size() ? fp.values[f] : 0);
    sets[{g, mt, props}].push_back(f);
  }
  return sets;
}

// Face properties of a primitive (one value each, faces split by them): a
// float vertex attribute "_NAME" (upper case) on every vertex and primitive extras {name: value}.
void add_face_property_attributes(json& p, size_t vertices, const Mesh& m, const std::vector<int32_t>& values, Buffers& b) {
  for (size_t k = 0; k < values.size() && k < m.face_properties.size(); ++k) {
    std::string name = "_" + m.face_properties[k].name;
    for (auto& c : name) c = char(std::toupper(static_cast<unsigned char>(c)));
    const std::vector<float> v(vertices, float(values[k]));
    p["attributes"][name] = b.add(v.data(), v.size() * 4, 34962, {{"componentType", 5126}, {"count", vertices}, {"type", "SCALAR"}});
    p["extras"][m.face_properties[k].name] = values[k];
  }
}

json document(const Mesh& m, Buffers& b) {
  json meshes = json::array(), nodes = json::array(), materials = json::array();
  for (const auto& mat : m.materials)
    materials.push_back({{"name", mat.name},
                         {"pbrMetallicRoughness",
                          {{"baseColorFactor", {mat.base_color[0], mat.base_color[1], mat.base_color[2], mat.base_color[3]}},
                           {"metallicFactor", 0.0}}}});
  std::map<int32_t, int> mesh_of_group;
  for (const auto& [key, faces] : face_sets(m)) {
    const int32_t g = std::get<0>(key);
    auto it = mesh_of_group.find(g);
    if (it == mesh_of_group.end()) {
      const std::string name = g >= 0 ? m.groups[size_t(g)] : "mesh";
      it = mesh_of_group.emplace(g, int(meshes.size())).first;
      meshes.push_back({{"name", name}, {"primitives", json::array()}});
      nodes.push_back({{"mesh", it->second}, {"name", name},
                       {"translation", {m.origin.x(), m.origin.z(), -m.origin.y()}}});  // R^T * origin
    }
    const Mesh part = m.subset_faces(faces);
    json p = primitive(part, b);
    add_face_property_attributes(p, part.vertices.size(), m, std::get<2>(key), b);
    if (std::get<1>(key) >= 0) p["material"] = std::get<1>(key);
    meshes[size_t(it->second)]["primitives"].push_back(p);
  }
  json scene_nodes = json::array();
  for (size_t i = 0; i < nodes.size(); ++i) scene_nodes.push_back(i);
  json doc = {{"asset", {{"version", "2.0"}, {"generator", "terraseg"}}},
              {"scene", 0},
              {"scenes", {{{"nodes", scene_nodes}}}},
              {"nodes", nodes},
              {"meshes", meshes},
              {"bufferViews", b.views},
              {"accessors", b.accessors}};
  if (!materials.empty()) doc["materials"] = materials;
  return doc;
}

std::string base64(const std::vector<uint8_t>& d) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < d.size(); i += 3) {
    uint32_t v = uint32_t(d[i]) << 16 | (i + 1 < d.size() ? uint32_t(d[i + 1]) << 8 : 0) |
                 (i + 2 < d.size() ? uint32_t(d[i + 2]) : 0);
    out += t[(v >> 18) & 63];
    out += t[(v >> 12) & 63];
    out += i + 1 < d.size() ? t[(v >> 6) & 63] : '=';
    out += i + 2 < d.size() ? t[v & 63] : '=';
  }
  return out;
}

void put_u32(std::ostream& o, uint32_t v) { o.write(reinterpret_cast<const char*>(&v), 4); }

}  // namespace

void write_mesh_gltf(const Mesh& mesh, const std::string& path) {
  mesh.validate(path);
  if (mesh.faces.empty()) throw Error(path, "cannot write a mesh without faces");
  const Mesh m = face_colors_to_vertices(mesh);
  Buffers b;
  json doc = document(m, b);
  while (b.bin.size() % 4) b.bin.push_back(0);
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  const bool glb = ext != ".gltf";
  if (glb) doc["buffers"] = {{{"byteLength", b.bin.size()}}};
  else doc["buffers"] = {{{"byteLength", b.bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(b.bin)}}};
  std::string js = doc.dump();
  AtomicFile out(path);
  {
    std::ofstream o(out.temp_path(), std::ios::binary);
    if (!o) throw Error(path, "cannot write");
    if (glb) {
      while (js.size() % 4) js += ' ';
      o.write("glTF", 4);
      put_u32(o, 2);
      put_u32(o, uint32_t(12 + 8 + js.size() + 8 + b.bin.size()));
      put_u32(o, uint32_t(js.size()));
      put_u32(o, 0x4E4F534Au);  // JSON
      o << js;
      put_u32(o, uint32_t(b.bin.size()));
      put_u32(o, 0x004E4942u);  // BIN
      o.write(reinterpret_cast<const char*>(b.bin.data()), std::streamsize(b.bin.size()));
    } else {
      o << js;
    }
    if (!o) throw Error(path, "write failed (disk full?)");
  }
  out.commit();
}

}  // namespace terraseg
