#include "data/mesh/mesh_gltf.hpp"

#include <draco/compression/decode.h>
#include <draco/core/decoder_buffer.h>
#include <tiny_gltf.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "data/core/error.hpp"
#include "data/core/log.hpp"

namespace fs = std::filesystem;

namespace terraseg {

Eigen::Matrix3d gltf_y_up_to_z_up() {
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  return R;
}

namespace {

std::string first_line(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  size_t nl = s.find('\n');
  if (nl != std::string::npos) s = s.substr(0, nl) + " (...)";
  return s;
}

const std::set<std::string>& supported_extensions() {
  static const std::set<std::string> s{"KHR_draco_mesh_compression", "KHR_mesh_quantization",
                                       "KHR_texture_transform", "KHR_materials_unlit", "CESIUM_RTC",
                                       "KHR_materials_pbrSpecularGlossiness"};
  return s;
}

struct Reader {
  const tinygltf::Model& m;
  const std::string& name;

  int components(int type) const {
    switch (type) {
      case TINYGLTF_TYPE_SCALAR: return 1;
      case TINYGLTF_TYPE_VEC2: return 2;
      case TINYGLTF_TYPE_VEC3: return 3;
      case TINYGLTF_TYPE_VEC4: return 4;
      case TINYGLTF_TYPE_MAT4: return 16;
      default: throw Error(name, "unsupported accessor type " + std::to_string(type));
    }
  }
  static int comp_size(int ct) {
    switch (ct) {
      case TINYGLTF_COMPONENT_TYPE_BYTE:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
      case TINYGLTF_COMPONENT_TYPE_SHORT:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
      case TINYGLTF_COMPONENT_TYPE_INT:
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
      default: return 0;
    }
  }
  // One component as double; normalized integers map to [0,1] / [-1,1]
  // (the KHR_mesh_quantization rules).
  static double component(const uint8_t* p, int ct, bool normalized) {
    switch (ct) {
      case TINYGLTF_COMPONENT_TYPE_BYTE: {
        int8_t v;
        std::memcpy(&v, p, 1);
        return normalized ? std::max(double(v) / 127.0, -1.0) : double(v);
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? p[0] / 255.0 : double(p[0]);
      case TINYGLTF_COMPONENT_TYPE_SHORT: {
        int16_t v;
        std::memcpy(&v, p, 2);
        return normalized ? std::max(double(v) / 32767.0, -1.0) : double(v);
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        uint16_t v;
        std::memcpy(&v, p, 2);
        return normalized ? v / 65535.0 : double(v);
      }
      case TINYGLTF_COMPONENT_TYPE_INT: {
        int32_t v;
        std::memcpy(&v, p, 4);
        return double(v);
      }
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        uint32_t v;
        std::memcpy(&v, p, 4);
        return double(v);
      }
      case TINYGLTF_COMPONENT_TYPE_FLOAT: {
        float v;
        std::memcpy(&v, p, 4);
        return double(v);
      }
    }
    return 0;
  }
  // Reads a bufferView region as `count` elements of `nc` components.
  void read_view(int view, size_t offset, size_t count, int nc, int ct, bool norm, std::vector<double>& out,
                 size_t out_stride, const std::string& what) const {
    if (view < 0 || size_t(view) >= m.bufferViews.size()) throw Error(name, what + ": bad bufferView index");
    const auto& bv = m.bufferViews[view];
    if (bv.buffer < 0 || size_t(bv.buffer) >= m.buffers.size()) throw Error(name, what + ": bad buffer index");
    const auto& buf = m.buffers[bv.buffer].data;
    const int cs = comp_size(ct);
    if (cs == 0) throw Error(name, what + ": bad componentType " + std::to_string(ct));
    const size_t elem = size_t(cs) * nc;
    const size_t stride = bv.byteStride ? bv.byteStride : elem;
    const size_t start = bv.byteOffset + offset;
    if (count > 0 && (start + (count - 1) * stride + elem > bv.byteOffset + bv.byteLength ||
                      bv.byteOffset + bv.byteLength > buf.size()))
      throw Error(name, what + ": accessor runs past the end of its buffer (truncated or corrupt file)");
    for (size_t i = 0; i < count; ++i)
      for (int k = 0; k < nc; ++k)
        out[i * out_stride + k] = component(&buf[start + i * stride + size_t(k) * cs], ct, norm);
  }
  // Accessor -> count x nc doubles (sparse substitutions applied).
  std::vector<double> accessor(int idx, int& nc, const std::string& what) const {
    if (idx < 0 || size_t(idx) >= m.accessors.size()) throw Error(name, what + ": bad accessor index");
    const auto& a = m.accessors[idx];
    nc = components(a.type);
    std::vector<double> out(a.count * nc, 0.0);
    if (a.bufferView >= 0) read_view(a.bufferView, a.byteOffset, a.count, nc, a.componentType, a.normalized, out, nc, what);
    if (a.sparse.isSparse && a.sparse.count > 0) {
      std::vector<double> ids(a.sparse.count), vals(size_t(a.sparse.count) * nc);
      read_view(a.sparse.indices.bufferView, a.sparse.indices.byteOffset, a.sparse.count, 1,
                a.sparse.indices.componentType, false, ids, 1, what + " (sparse indices)");
      read_view(a.sparse.values.bufferView, a.sparse.values.byteOffset, a.sparse.count, nc, a.componentType,
                a.normalized, vals, nc, what + " (sparse values)");
      for (int s = 0; s < a.sparse.count; ++s) {
        size_t i = size_t(ids[s]);
        if (i >= a.count) throw Error(name, what + ": sparse index out of range");
        for (int k = 0; k < nc; ++k) out[i * nc + k] = vals[size_t(s) * nc + k];
      }
    }
    return out;
  }
};

// Vertex data of one primitive before transforms.
struct PrimData {
  std::vector<Eigen::Vector3d> pos;
  std::vector<Eigen::Vector4f> col;
  std::vector<Eigen::Vector2f> uv;
  std::vector<uint32_t> indices;  // as given by `mode`
};

const tinygltf::Value* find_ext(const tinygltf::ExtensionMap& e, const char* key) {
  auto it = e.find(key);
  return it == e.end() ? nullptr : &it->second;
}

void decode_draco(const tinygltf::Model& model, const tinygltf::Value& ext, const std::string& name, int uv_set,
                  PrimData& d) {
  if (!ext.Has("bufferView") || !ext.Has("attributes")) throw Error(name, "KHR_draco_mesh_compression without bufferView/attributes");
  int bvi = ext.Get("bufferView").GetNumberAsInt();
  if (bvi < 0 || size_t(bvi) >= model.bufferViews.size()) throw Error(name, "Draco: bad bufferView index");
  const auto& bv = model.bufferViews[bvi];
  if (bv.buffer < 0 || size_t(bv.buffer) >= model.buffers.size() ||
      bv.byteOffset + bv.byteLength > model.buffers[bv.buffer].data.size())
    throw Error(name, "Draco: bufferView runs past the end of its buffer");
  draco::DecoderBuffer buf;
  buf.Init(reinterpret_cast<const char*>(model.buffers[bv.buffer].data.data() + bv.byteOffset), bv.byteLength);
  draco::Decoder dec;
  auto so = dec.DecodeMeshFromBuffer(&buf);
  if (!so.ok()) throw Error(name, "Draco decode failed: " + so.status().error_msg_string());
  std::unique_ptr<draco::Mesh> dm = std::move(so).value();
  if (!dm) throw Error(name, "Draco decode returned no mesh");
  const auto& attrs = ext.Get("attributes");
  auto get_attr = [&](const std::string& key) -> const draco::PointAttribute* {
    if (!attrs.Has(key)) return nullptr;
    const draco::PointAttribute* a = dm->GetAttributeByUniqueId(uint32_t(attrs.Get(key).GetNumberAsInt()));
    if (!a) throw Error(name, "Draco: attribute " + key + " missing from the compressed data");
    return a;
  };
  const draco::PointAttribute* pa = get_attr("POSITION");
  if (!pa) throw Error(name, "Draco primitive without POSITION");
  const draco::PointAttribute* ca = get_attr("COLOR_0");
  const draco::PointAttribute* ta = get_attr("TEXCOORD_" + std::to_string(uv_set));
  const size_t np = dm->num_points();
  d.pos.resize(np);
  auto int_scale = [](const draco::PointAttribute* a) -> float {
    if (a->normalized()) return 1.0f;  // ConvertValue already normalizes
    switch (a->data_type()) {
      case draco::DT_UINT8: return 1.0f / 255.0f;
      case draco::DT_UINT16: return 1.0f / 65535.0f;
      default: return 1.0f;
    }
  };
  const float cscale = ca ? int_scale(ca) : 1.0f;
  for (size_t p = 0; p < np; ++p) {
    float v[4] = {0, 0, 0, 1};
    pa->ConvertValue<float>(pa->mapped_index(draco::PointIndex(uint32_t(p))), 3, v);
    d.pos[p] = Eigen::Vector3d(v[0], v[1], v[2]);
    if (ca) {
      float c[4] = {1, 1, 1, 1};
      int n = std::min<int>(ca->num_components(), 4);
      ca->ConvertValue<float>(ca->mapped_index(draco::PointIndex(uint32_t(p))), int8_t(n), c);
      for (int k = 0; k < n; ++k) c[k] *= cscale;
      if (n < 4) c[3] = 1;
      d.col.emplace_back(c[0], c[1], c[2], c[3]);
    }
    if (ta) {
      float t[2] = {0, 0};
      ta->ConvertValue<float>(ta->mapped_index(draco::PointIndex(uint32_t(p))), 2, t);
      d.uv.emplace_back(t[0], t[1]);
    }
  }
  d.indices.resize(size_t(dm->num_faces()) * 3);
  for (uint32_t f = 0; f < dm->num_faces(); ++f) {
    const auto& face = dm->face(draco::FaceIndex(f));
    for (int k = 0; k < 3; ++k) d.indices[size_t(f) * 3 + k] = face[k].value();
  }
}

Eigen::Matrix4d node_matrix(const tinygltf::Node& n) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) M(r, c) = n.matrix[size_t(c) * 4 + r];
    return M;
  }
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  if (n.translation.size() == 3) T.translate(Eigen::Vector3d(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4)
    T.rotate(Eigen::Quaterniond(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]).normalized());
  if (n.scale.size() == 3) T.scale(Eigen::Vector3d(n.scale[0], n.scale[1], n.scale[2]));
  return T.matrix();
}

// KHR_texture_transform of a textureInfo as a 3x3 matrix on (u, v, 1).
Eigen::Matrix3d texture_transform(const tinygltf::ExtensionMap& ext, int& tex_coord) {
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  const tinygltf::Value* t = find_ext(ext, "KHR_texture_transform");
  if (!t) return M;
  double ox = 0, oy = 0, rot = 0, sx = 1, sy = 1;
  if (t->Has("offset") && t->Get("offset").ArrayLen() == 2) {
    ox = t->Get("offset").Get(0).GetNumberAsDouble();
    oy = t->Get("offset").Get(1).GetNumberAsDouble();
  }
  if (t->Has("rotation")) rot = t->Get("rotation").GetNumberAsDouble();
  if (t->Has("scale") && t->Get("scale").ArrayLen() == 2) {
    sx = t->Get("scale").Get(0).GetNumberAsDouble();
    sy = t->Get("scale").Get(1).GetNumberAsDouble();
  }
  if (t->Has("texCoord")) tex_coord = t->Get("texCoord").GetNumberAsInt();
  Eigen::Matrix3d Tm, R, S;
  Tm << 1, 0, ox, 0, 1, oy, 0, 0, 1;
  R << std::cos(rot), std::sin(rot), 0, -std::sin(rot), std::cos(rot), 0, 0, 0, 1;
  S << sx, 0, 0, 0, sy, 0, 0, 0, 1;
  return Tm * R * S;
}

Texture to_texture(const tinygltf::Image& im, const std::string& name) {
  Texture t;
  t.name = name;
  t.width = im.width;
  t.height = im.height;
  const int comp = im.component, bytes = im.bits == 16 ? 2 : 1;
  const size_t n = size_t(im.width) * im.height;
  if (comp < 1 || comp > 4 || im.image.size() < n * comp * bytes) throw Error(name, "texture image not decoded");
  t.rgba.resize(n * 4);
  for (size_t i = 0; i < n; ++i) {
    uint8_t c[4] = {0, 0, 0, 255};
    for (int k = 0; k < comp; ++k) c[k] = bytes == 2 ? im.image[(i * comp + k) * 2 + 1] : im.image[i * comp + k];
    if (comp <= 2) {
      uint8_t a = comp == 2 ? c[1] : 255;
      c[1] = c[2] = c[0];
      c[3] = a;
    }
    std::memcpy(&t.rgba[i * 4], c, 4);
  }
  return t;
}

// glTF model -> Mesh, in steps: materials (and their textures), the node
// tree's primitives (decoded, UV-transformed), then one vertex/face list in
// double precision around a rounded centre.
class ModelConverter {
 public:
  ModelConverter(const tinygltf::Model& model, const std::string& name, const MeshReadOptions& opt)
      : m_(model), name_(name), opt_(opt), rd_{model, name}, tex_of_image_(model.images.size(), -1) {}

  Mesh convert() {
    for (const auto& e : m_.extensionsRequired)
      if (!supported_extensions().count(e)) throw Error(name_, "glTF requires unsupported extension " + e);
    read_materials();
    for (int r : root_nodes()) visit(r, Eigen::Matrix4d::Identity(), 0);
    return assemble();
  }

 private:
  // Vertex data of one primitive with its node transform, material and group.
  struct Pending {
    PrimData d;
    Eigen::Matrix4d M;
    int material, mode, group;
  };
  const tinygltf::Model& m_;
  const std::string& name_;
  const MeshReadOptions& opt_;
  Reader rd_;
  Mesh out_;
  std::vector<int> tex_of_image_;
  std::vector<Eigen::Matrix3d> uv_transform_;
  std::vector<int> uv_set_;
  std::vector<Pending> prims_;
  std::map<std::string, int> group_of_name_;

  // Texture of a glTF texture index (its image decoded by tinygltf/stb); -1 when none.
  int texture_index(int gltf_texture) {
    if (gltf_texture < 0 || size_t(gltf_texture) >= m_.textures.size()) return -1;
    const int src = m_.textures[gltf_texture].source;
    if (src < 0 || size_t(src) >= m_.images.size()) return -1;
    if (tex_of_image_[src] >= 0) return tex_of_image_[src];
    const auto& im = m_.images[src];
    const std::string tn = name_ + "#image" + std::to_string(src) + (im.uri.empty() ? "" : " (" + im.uri + ")");
    if (im.image.empty() || im.width < 1) {
      if (opt_.require_textures)
        throw Error(name_, "texture image " + std::to_string(src) + (im.uri.empty() ? "" : " '" + im.uri + "'") +
                               " is missing or could not be decoded");
      log::warn(name_ + ": texture image " + std::to_string(src) + " missing; using base colours");
      return -1;
    }
    out_.textures.push_back(to_texture(im, tn));
    tex_of_image_[src] = int(out_.textures.size()) - 1;
    return tex_of_image_[src];
  }

  void read_materials() {
    uv_transform_.assign(m_.materials.size(), Eigen::Matrix3d::Identity());
    uv_set_.assign(m_.materials.size(), 0);
    for (size_t i = 0; i < m_.materials.size(); ++i) {
      const auto& gm = m_.materials[i];
      Material mat;
      mat.name = gm.name.empty() ? "material_" + std::to_string(i) : gm.name;
      const auto& f = gm.pbrMetallicRoughness.baseColorFactor;
      if (f.size() == 4) mat.base_color = Eigen::Vector4f(float(f[0]), float(f[1]), float(f[2]), float(f[3]));
      const auto& ti = gm.pbrMetallicRoughness.baseColorTexture;
      if (ti.index >= 0) {
        mat.texture = texture_index(ti.index);
        uv_set_[i] = ti.texCoord;
        uv_transform_[i] = texture_transform(ti.extensions, uv_set_[i]);
      }
      out_.materials.push_back(mat);
    }
  }

  // The face group of a glTF mesh: its name, else its node's, else mesh_<index>.
  int group_of(int mesh_index, const tinygltf::Node& node) {
    std::string g = m_.meshes[size_t(mesh_index)].name;
    if (g.empty()) g = node.name;
    if (g.empty()) g = "mesh_" + std::to_string(mesh_index);
    auto it = group_of_name_.emplace(g, int(out_.groups.size()));
    if (it.second) out_.groups.push_back(g);
    return it.first->second;
  }

  void read_attributes(const tinygltf::Primitive& p, int set, PrimData& d) const {
    auto it = p.attributes.find("POSITION");
    if (it == p.attributes.end()) throw Error(name_, "primitive without POSITION");
    int nc = 0;
    auto pos = rd_.accessor(it->second, nc, "POSITION");
    if (nc != 3) throw Error(name_, "POSITION must be VEC3");
    const size_t n = pos.size() / 3;
    d.pos.resize(n);
    for (size_t i = 0; i < n; ++i) d.pos[i] = Eigen::Vector3d(pos[i * 3], pos[i * 3 + 1], pos[i * 3 + 2]);
    auto ci = p.attributes.find("COLOR_0");
    if (ci != p.attributes.end()) {
      auto c = rd_.accessor(ci->second, nc, "COLOR_0");
      if ((nc != 3 && nc != 4) || c.size() / nc != n) throw Error(name_, "COLOR_0 must be VEC3/VEC4 per vertex");
      for (size_t i = 0; i < n; ++i)
        d.col.emplace_back(float(c[i * nc]), float(c[i * nc + 1]), float(c[i * nc + 2]),
                           nc == 4 ? float(c[i * nc + 3]) : 1.0f);
    }
    auto ti = p.attributes.find("TEXCOORD_" + std::to_string(set));
    if (ti != p.attributes.end()) {
      auto t = rd_.accessor(ti->second, nc, "TEXCOORD");
      if (nc != 2 || t.size() / 2 != n) throw Error(name_, "TEXCOORD must be VEC2 per vertex");
      for (size_t i = 0; i < n; ++i) d.uv.emplace_back(float(t[i * 2]), float(t[i * 2 + 1]));
    }
    if (p.indices >= 0) {
      auto idx = rd_.accessor(p.indices, nc, "indices");
      d.indices.resize(idx.size());
      for (size_t i = 0; i < idx.size(); ++i) d.indices[i] = uint32_t(idx[i]);
    } else {
      d.indices.resize(n);
      for (size_t i = 0; i < n; ++i) d.indices[i] = uint32_t(i);
    }
  }

  void read_primitive(const tinygltf::Primitive& p, const Eigen::Matrix4d& M, int group) {
    const int mode = p.mode < 0 ? TINYGLTF_MODE_TRIANGLES : p.mode;
    if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN)
      return;
    Pending pp;
    pp.M = M;
    pp.material = p.material >= 0 && size_t(p.material) < m_.materials.size() ? p.material : -1;
    pp.mode = mode;
    pp.group = group;
    const int set = pp.material >= 0 ? uv_set_[pp.material] : 0;
    if (const tinygltf::Value* dr = find_ext(p.extensions, "KHR_draco_mesh_compression"))
      decode_draco(m_, *dr, name_, set, pp.d);
    else
      read_attributes(p, set, pp.d);
    // KHR_texture_transform baked into the UVs
    if (pp.material >= 0 && !pp.d.uv.empty() && !uv_transform_[pp.material].isIdentity()) {
      const Eigen::Matrix3d& T = uv_transform_[pp.material];
      for (auto& t : pp.d.uv) {
        Eigen::Vector3d r = T * Eigen::Vector3d(t.x(), t.y(), 1);
        t = Eigen::Vector2f(float(r.x()), float(r.y()));
      }
    }
    prims_.push_back(std::move(pp));
  }

  void visit(int ni, const Eigen::Matrix4d& parent, int depth) {
    if (ni < 0 || size_t(ni) >= m_.nodes.size()) throw Error(name_, "bad node index " + std::to_string(ni));
    if (depth > 64) throw Error(name_, "node hierarchy too deep (cycle?)");
    const auto& node = m_.nodes[ni];
    const Eigen::Matrix4d M = parent * node_matrix(node);
    if (node.mesh >= 0) {
      if (size_t(node.mesh) >= m_.meshes.size()) throw Error(name_, "bad mesh index");
      const int group = group_of(node.mesh, node);
      for (const auto& p : m_.meshes[node.mesh].primitives) read_primitive(p, M, group);
    }
    for (int c : node.children) visit(c, M, depth + 1);
  }

  std::vector<int> root_nodes() const {
    if (!m_.scenes.empty()) {
      int s = m_.defaultScene >= 0 && size_t(m_.defaultScene) < m_.scenes.size() ? m_.defaultScene : 0;
      return m_.scenes[s].nodes;
    }
    std::vector<bool> child(m_.nodes.size(), false);  // no scene: every node that is nobody's child
    for (const auto& n : m_.nodes)
      for (int c : n.children)
        if (c >= 0 && size_t(c) < child.size()) child[c] = true;
    std::vector<int> roots;
    for (size_t i = 0; i < m_.nodes.size(); ++i)
      if (!child[i]) roots.push_back(int(i));
    return roots;
  }

  // Faces of one primitive (triangles, strips, fans) appended with vertex offset `base`.
  void add_faces(const Pending& pp, uint32_t base, bool flip) {
    const auto& I = pp.d.indices;
    const size_t n = pp.d.pos.size();
    auto add = [&](uint32_t a, uint32_t b, uint32_t c) {
      if (a >= n || b >= n || c >= n) throw Error(name_, "index out of range in a primitive");
      if (a == b || b == c || a == c) return;
      if (flip) std::swap(b, c);
      out_.faces.push_back({base + a, base + b, base + c});
      out_.face_material.push_back(pp.material);
      out_.face_group.push_back(pp.group);
    };
    if (pp.mode == TINYGLTF_MODE_TRIANGLES) {
      for (size_t i = 0; i + 2 < I.size(); i += 3) add(I[i], I[i + 1], I[i + 2]);
    } else if (pp.mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      for (size_t i = 0; i + 2 < I.size(); ++i)
        if (i % 2 == 0) add(I[i], I[i + 1], I[i + 2]);
        else add(I[i + 1], I[i], I[i + 2]);
    } else {
      for (size_t i = 1; i + 1 < I.size(); ++i) add(I[0], I[i], I[i + 1]);
    }
  }

  // Every primitive in world coordinates (node transform, y-up -> z-up, RTC centre),
  // then local floats around the rounded centre of the bounds.
  Mesh assemble() {
    Eigen::Matrix4d up = Eigen::Matrix4d::Identity();
    if (opt_.gltf_y_up_to_z_up) up.topLeftCorner<3, 3>() = gltf_y_up_to_z_up();
    Eigen::Vector3d rtc(0, 0, 0);  // CESIUM_RTC (legacy b3dm extension): centre in the z-up frame
    if (const tinygltf::Value* r = find_ext(m_.extensions, "CESIUM_RTC"))
      if (r->Has("center") && r->Get("center").ArrayLen() == 3)
        for (int k = 0; k < 3; ++k) rtc[k] = r->Get("center").Get(k).GetNumberAsDouble();
    bool any_col = false, any_uv = false;
    for (const auto& pp : prims_) any_col |= !pp.d.col.empty(), any_uv |= !pp.d.uv.empty();
    std::vector<Eigen::Vector3d> world;
    for (const auto& pp : prims_) {
      const uint32_t base = uint32_t(world.size());
      const Eigen::Matrix4d T = up * pp.M;
      for (const auto& p : pp.d.pos) world.push_back(T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>() + rtc);
      const size_t n = pp.d.pos.size();
      if (any_col) {
        if (pp.d.col.size() == n) out_.colors.insert(out_.colors.end(), pp.d.col.begin(), pp.d.col.end());
        else out_.colors.resize(world.size(), Eigen::Vector4f(1, 1, 1, 1));
      }
      if (any_uv) {
        if (pp.d.uv.size() == n) out_.uvs.insert(out_.uvs.end(), pp.d.uv.begin(), pp.d.uv.end());
        else out_.uvs.resize(world.size(), Eigen::Vector2f::Zero());
      }
      add_faces(pp, base, T.topLeftCorner<3, 3>().determinant() < 0);
    }
    if (world.empty() || out_.faces.empty()) throw Error(name_, "glTF holds no triangles");
    Eigen::Vector3d lo = world[0], hi = world[0];
    for (const auto& w : world) lo = lo.cwiseMin(w), hi = hi.cwiseMax(w);
    out_.origin = ((lo + hi) * 0.5).array().round().matrix();
    out_.vertices.resize(world.size());
    for (size_t i = 0; i < world.size(); ++i) out_.vertices[i] = (world[i] - out_.origin).cast<float>();
    out_.validate(name_);
    return std::move(out_);
  }
};

Mesh convert_model(const tinygltf::Model& model, const std::string& name, const MeshReadOptions& opt) {
  return ModelConverter(model, name, opt).convert();
}

// Offsets of the '{' that opens each element of the root object's array `key`.
std::vector<size_t> root_array_objects(const std::string& s, const std::string& key) {
  std::vector<size_t> out;
  int depth = 0, array_depth = -1;
  std::string last_string;
  bool expect_array = false;
  for (size_t i = 0; i < s.size(); ++i) {
    char c = s[i];
    if (c == '"') {
      size_t j = i + 1;
      std::string str;
      while (j < s.size() && s[j] != '"') {
        if (s[j] == '\\' && j + 1 < s.size()) ++j;
        str += s[j++];
      }
      last_string = str;
      i = j;
      continue;
    }
    if (c == ':') {
      expect_array = depth == 1 && last_string == key;
      continue;
    }
    if (c == '[' || c == '{') {
      if (c == '[' && expect_array && array_depth < 0) array_depth = depth;
      else if (c == '{' && array_depth >= 0 && depth == array_depth + 1) out.push_back(i);
      expect_array = false;
      ++depth;
      continue;
    }
    if (c == ']' || c == '}') {
      --depth;
      if (c == ']' && depth == array_depth) return out;
      continue;
    }
    if (c != ' ' && c != '\n' && c != '\r' && c != '\t') expect_array = false;
  }
  return out;
}

// tinygltf 2.7 (built without Draco) rejects an indices accessor without a
// bufferView, which is how Draco primitives are written. Give such accessors
// the primitive's Draco bufferView (never read: the faces come from Draco).
std::string patch_draco_indices(const std::string& json, const std::string& name) {
  YAML::Node root;
  try {
    std::string t = json;
    std::replace(t.begin(), t.end(), '\t', ' ');
    root = YAML::Load(t);
  } catch (const YAML::Exception&) {
    return json;  // let tinygltf report the syntax error
  }
  if (!root.IsMap() || !root["meshes"] || !root["accessors"]) return json;
  std::map<int, int> fix;  // accessor -> bufferView
  try {
    for (const auto& mesh : root["meshes"])
      for (const auto& p : mesh["primitives"]) {
        if (!p["indices"] || !p["extensions"] || !p["extensions"]["KHR_draco_mesh_compression"]) continue;
        int acc = p["indices"].as<int>();
        int bv = p["extensions"]["KHR_draco_mesh_compression"]["bufferView"].as<int>();
        if (acc >= 0 && size_t(acc) < root["accessors"].size() && !root["accessors"][acc]["bufferView"]) fix[acc] = bv;
      }
  } catch (const YAML::Exception&) {
    return json;
  }
  if (fix.empty()) return json;
  auto starts = root_array_objects(json, "accessors");
  std::string out = json;
  for (auto it = fix.rbegin(); it != fix.rend(); ++it) {
    if (size_t(it->first) >= starts.size()) throw Error(name, "corrupt glTF JSON (accessors)");
    out.insert(starts[size_t(it->first)] + 1, "\"bufferView\":" + std::to_string(it->second) + ",");
  }
  return out;
}

Mesh load(bool binary, const uint8_t* data, size_t size, const std::string& name, const std::string& base_dir,
          const MeshReadOptions& opt) {
  // Draco workaround (see patch_draco_indices): rewrite the JSON (chunk).
  std::vector<uint8_t> patched;
  if (binary && size >= 20) {
    uint32_t jlen = 0, total = 0;
    std::memcpy(&jlen, data + 12, 4);
    std::memcpy(&total, data + 8, 4);
    if (size_t(jlen) + 20 <= size && total <= size && size_t(total) >= size_t(jlen) + 20) {
      std::string js(reinterpret_cast<const char*>(data + 20), jlen);
      if (js.find("KHR_draco_mesh_compression") != std::string::npos) {
        std::string pj = patch_draco_indices(js, name);
        if (pj != js) {
          while (pj.size() % 4) pj += ' ';
          patched.assign(data, data + 12);
          uint32_t njl = uint32_t(pj.size()), ntotal = uint32_t(total - jlen + pj.size());
          std::memcpy(&patched[8], &ntotal, 4);
          patched.insert(patched.end(), reinterpret_cast<const uint8_t*>(&njl), reinterpret_cast<const uint8_t*>(&njl) + 4);
          patched.insert(patched.end(), data + 16, data + 20);
          patched.insert(patched.end(), pj.begin(), pj.end());
          patched.insert(patched.end(), data + 20 + jlen, data + total);
          data = patched.data();
          size = patched.size();
        }
      }
    }
  } else if (!binary) {
    std::string js(reinterpret_cast<const char*>(data), size);
    if (js.find("KHR_draco_mesh_compression") != std::string::npos) {
      std::string pj = patch_draco_indices(js, name);
      if (pj != js) {
        patched.assign(pj.begin(), pj.end());
        data = patched.data();
        size = patched.size();
      }
    }
  }
  tinygltf::TinyGLTF loader;
  tinygltf::Model model;
  std::string err, warn;
  bool ok;
  if (binary) {
    if (size < 20 || std::memcmp(data, "glTF", 4) != 0) throw Error(name, "corrupt GLB: missing 'glTF' magic");
    uint32_t version = 0, length = 0;
    std::memcpy(&version, data + 4, 4);
    std::memcpy(&length, data + 8, 4);
    if (version != 2) throw Error(name, "unsupported GLB version " + std::to_string(version) + " (only glTF 2.0)");
    if (length > size)
      throw Error(name, "corrupt GLB: header says " + std::to_string(length) + " bytes, file has " + std::to_string(size));
    ok = loader.LoadBinaryFromMemory(&model, &err, &warn, data, unsigned(size), base_dir);
    if (!ok) throw Error(name, "corrupt GLB: " + first_line(err.empty() ? "tinygltf refused it" : err));
  } else {
    ok = loader.LoadASCIIFromString(&model, &err, &warn, reinterpret_cast<const char*>(data), unsigned(size), base_dir);
    if (!ok) throw Error(name, "cannot read glTF: " + first_line(err.empty() ? "tinygltf refused it" : err));
  }
  return convert_model(model, name, opt);
}

}  // namespace

Mesh read_gltf_file(const std::string& path, const MeshReadOptions& opt) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path, "file not found or unreadable");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const bool binary = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (!binary && ext == ".glb") throw Error(path, "corrupt GLB: missing 'glTF' magic");
  std::string dir = fs::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  return load(binary, bytes.data(), bytes.size(), path, dir, opt);
}

Mesh read_glb_memory(const uint8_t* data, size_t size, const std::string& name, const std::string& base_dir,
                     const MeshReadOptions& opt) {
  return load(true, data, size, name, base_dir, opt);
}

}  // namespace terraseg
