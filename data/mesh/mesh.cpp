#include "data/mesh/mesh.hpp"
#include "data/io/ply_io.hpp"

#include <assimp/DefaultIOSystem.h>
#include <assimp/MemoryIOWrapper.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <png.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "data/mesh/mesh_b3dm.hpp"
#include "data/mesh/mesh_gltf.hpp"
#include "data/mesh/mesh_ply.hpp"

namespace fs = std::filesystem;

namespace terraseg {

// ---------------------------------------------------------------- textures
Eigen::Vector4f Texture::texel(int x, int y) const {
  x %= width;
  if (x < 0) x += width;
  y %= height;
  if (y < 0) y += height;
  const uint8_t* p = &rgba[(size_t(y) * width + x) * 4];
  return Eigen::Vector4f(p[0], p[1], p[2], p[3]) / 255.0f;
}

Eigen::Vector4f Texture::sample_bilinear(float u, float v) const {
  if (empty()) return Eigen::Vector4f(1, 1, 1, 1);
  float fx = u * width - 0.5f, fy = v * height - 0.5f;
  float x0f = std::floor(fx), y0f = std::floor(fy);
  float ax = fx - x0f, ay = fy - y0f;
  int x0 = int(x0f), y0 = int(y0f);
  Eigen::Vector4f a = texel(x0, y0), b = texel(x0 + 1, y0), c = texel(x0, y0 + 1), d = texel(x0 + 1, y0 + 1);
  return (a * (1 - ax) + b * ax) * (1 - ay) + (c * (1 - ax) + d * ax) * ay;
}

namespace {
std::vector<uint8_t> read_bytes(const std::string& path, const std::string& what) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path, what + " not found or unreadable");
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
bool is_png(const uint8_t* d, size_t n) { return n >= 8 && png_sig_cmp(d, 0, 8) == 0; }
}  // namespace

Texture decode_texture(const uint8_t* data, size_t size, const std::string& name) {
  Texture t;
  t.name = name;
  if (size == 0) throw Error(name, "empty image data");
  if (is_png(data, size)) {
    png_image img;
    std::memset(&img, 0, sizeof img);
    img.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_memory(&img, data, size))
      throw Error(name, std::string("bad PNG texture: ") + img.message);
    img.format = PNG_FORMAT_RGBA;
    t.width = int(img.width);
    t.height = int(img.height);
    t.rgba.resize(PNG_IMAGE_SIZE(img));
    if (!png_image_finish_read(&img, nullptr, t.rgba.data(), 0, nullptr)) {
      std::string msg = img.message;
      png_image_free(&img);
      throw Error(name, "bad PNG texture: " + msg);
    }
    return t;
  }
  // Everything else through stb_image (linked by Debian's libtinygltf).
  tinygltf::Image im;
  std::string err, warn;
  if (size > size_t(std::numeric_limits<int>::max())) throw Error(name, "image too large");
  if (!tinygltf::LoadImageData(&im, 0, &err, &warn, 0, 0, data, int(size), nullptr) || im.width < 1)
    throw Error(name, "cannot decode texture image (not PNG/JPEG/BMP/TGA or corrupt)");
  t.width = im.width;
  t.height = im.height;
  const size_t n = size_t(t.width) * t.height;
  t.rgba.resize(n * 4);
  const int comp = im.component, bytes = im.bits == 16 ? 2 : 1;
  if (im.image.size() < n * comp * bytes) throw Error(name, "decoded image is truncated");
  for (size_t i = 0; i < n; ++i) {
    uint8_t c[4] = {0, 0, 0, 255};
    for (int k = 0; k < comp && k < 4; ++k)
      c[k] = bytes == 2 ? im.image[(i * comp + k) * 2 + 1] : im.image[i * comp + k];
    if (comp == 1 || comp == 2) {  // grey (+alpha)
      uint8_t a = comp == 2 ? c[1] : 255;
      c[1] = c[2] = c[0];
      c[3] = a;
    }
    std::memcpy(&t.rgba[i * 4], c, 4);
  }
  return t;
}

Texture load_texture_file(const std::string& path) {
  if (!fs::exists(path)) throw Error(path, "texture file not found");
  auto bytes = read_bytes(path, "texture file");
  return decode_texture(bytes.data(), bytes.size(), path);
}

void write_png(const Texture& tex, const std::string& path) {
  if (tex.empty()) throw Error(path, "cannot write an empty texture");
  AtomicFile out(path);
  png_image img;
  std::memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  img.width = png_uint_32(tex.width);
  img.height = png_uint_32(tex.height);
  img.format = PNG_FORMAT_RGBA;
  if (!png_image_write_to_file(&img, out.temp_path().c_str(), 0, tex.rgba.data(), 0, nullptr))
    throw Error(path, std::string("cannot write PNG: ") + img.message);
  out.commit();
}

// ---------------------------------------------------------------- mesh
double Mesh::face_area(size_t f) const {
  const auto& t = faces[f];
  Eigen::Vector3d a = vertices[t[0]].cast<double>(), b = vertices[t[1]].cast<double>(),
                  c = vertices[t[2]].cast<double>();
  return 0.5 * (b - a).cross(c - a).norm();
}

Eigen::Vector3f Mesh::face_normal(size_t f) const {
  const auto& t = faces[f];
  Eigen::Vector3f n = (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
  float len = n.norm();
  return len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
}

Eigen::Vector3f Mesh::face_centroid(size_t f) const {
  const auto& t = faces[f];
  return (vertices[t[0]] + vertices[t[1]] + vertices[t[2]]) / 3.0f;
}

double Mesh::total_area() const {
  double s = 0;
  for (size_t f = 0; f < faces.size(); ++f) s += face_area(f);
  return s;
}

void Mesh::bounds(Eigen::Vector3d& mn, Eigen::Vector3d& mx) const {
  if (vertices.empty()) throw Error("mesh", "bounds of an empty mesh");
  Eigen::Vector3f lo = vertices[0], hi = vertices[0];
  for (const auto& v : vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  mn = origin + lo.cast<double>();
  mx = origin + hi.cast<double>();
}

namespace {
// An optional column of `mine` (old length n_old) extended by `theirs` to n_new entries.
template <class T>
void append_column(std::vector<T>& mine, const std::vector<T>& theirs, size_t n_old, size_t n_new, const T& fill) {
  if (mine.empty() && theirs.empty()) return;
  mine.resize(n_old, fill);
  if (theirs.empty()) mine.resize(n_new, fill);
  else mine.insert(mine.end(), theirs.begin(), theirs.end());
}
// The same for an index column (material, group): theirs are shifted by `base`, -1 stays.
void append_face_index(std::vector<int32_t>& mine, const std::vector<int32_t>& theirs, size_t n_old, size_t n_new,
                       int base) {
  if (mine.empty() && theirs.empty()) return;
  mine.resize(n_old, -1);
  if (theirs.empty()) mine.resize(n_new, -1);
  else for (int32_t m : theirs) mine.push_back(m < 0 ? -1 : m + base);
}
}  // namespace

const FaceProperty* Mesh::find_face_property(const std::string& name) const {
  for (const auto& p : face_properties)
    if (p.name == name) return &p;
  return nullptr;
}

void Mesh::append(const Mesh& o) {
  if (o.vertices.empty()) return;
  const size_t nv = vertices.size(), nf = faces.size();
  const bool first = vertices.empty();
  if (first) origin = o.origin;
  if (first && crs.empty()) crs = o.crs;
  const Eigen::Vector3d shift = o.origin - origin;
  vertices.reserve(nv + o.vertices.size());
  for (const auto& v : o.vertices) vertices.push_back((v.cast<double>() + shift).cast<float>());
  for (const auto& f : o.faces)
    faces.push_back({uint32_t(f[0] + nv), uint32_t(f[1] + nv), uint32_t(f[2] + nv)});
  append_column(colors, o.colors, nv, vertices.size(), Eigen::Vector4f(1, 1, 1, 1));
  append_column(uvs, o.uvs, nv, vertices.size(), Eigen::Vector2f(0, 0));
  // materials
  const int tex_base = int(textures.size()), mat_base = int(materials.size());
  textures.insert(textures.end(), o.textures.begin(), o.textures.end());
  for (Material m : o.materials) {
    if (m.texture >= 0) m.texture += tex_base;
    materials.push_back(m);
  }
  append_face_index(face_material, o.face_material, nf, faces.size(), mat_base);
  append_face_index(face_group, o.face_group, nf, faces.size(), int(groups.size()));
  groups.insert(groups.end(), o.groups.begin(), o.groups.end());
  append_column(face_colors, o.face_colors, nf, faces.size(), Eigen::Vector4f(1, 1, 1, 1));
  for (const auto& p : o.face_properties)
    if (!find_face_property(p.name)) face_properties.push_back({p.name, std::vector<int32_t>(nf, 0)});
  for (auto& p : face_properties) {
    const FaceProperty* q = o.find_face_property(p.name);
    if (q) p.values.insert(p.values.end(), q->values.begin(), q->values.end());
    else p.values.resize(faces.size(), 0);
  }
}

void Mesh::transform(const Eigen::Affine3d& T) {
  const Eigen::Matrix3d L = T.linear();
  origin = T * origin;
  for (auto& v : vertices) v = (L * v.cast<double>()).cast<float>();
}
void Mesh::transform(const Eigen::Isometry3d& T) { transform(Eigen::Affine3d(T.matrix())); }

void Mesh::set_origin(const Eigen::Vector3d& o) {
  const Eigen::Vector3d d = origin - o;
  for (auto& v : vertices) v = (v.cast<double>() + d).cast<float>();
  origin = o;
}

Mesh Mesh::subset_faces(const std::vector<size_t>& idx) const {
  Mesh m;
  m.origin = origin;
  m.crs = crs;
  m.materials = materials;
  m.textures = textures;
  m.groups = groups;
  for (const auto& p : face_properties) m.face_properties.push_back({p.name, {}});
  std::vector<int64_t> remap(vertices.size(), -1);
  for (size_t f : idx) {
    std::array<uint32_t, 3> nf;
    for (int k = 0; k < 3; ++k) {
      uint32_t v = faces[f][k];
      if (remap[v] < 0) {
        remap[v] = int64_t(m.vertices.size());
        m.vertices.push_back(vertices[v]);
        if (!colors.empty()) m.colors.push_back(colors[v]);
        if (!uvs.empty()) m.uvs.push_back(uvs[v]);
      }
      nf[k] = uint32_t(remap[v]);
    }
    m.faces.push_back(nf);
    if (!face_material.empty()) m.face_material.push_back(face_material[f]);
    if (!face_colors.empty()) m.face_colors.push_back(face_colors[f]);
    if (!face_group.empty()) m.face_group.push_back(face_group[f]);
    for (size_t k = 0; k < face_properties.size(); ++k) m.face_properties[k].values.push_back(face_properties[k].values[f]);
  }
  return m;
}

void Mesh::validate(const std::string& where) const {
  const size_t nv = vertices.size();
  if (!colors.empty() && colors.size() != nv)
    throw Error(where, "mesh has " + std::to_string(colors.size()) + " colours for " + std::to_string(nv) + " vertices");
  if (!uvs.empty() && uvs.size() != nv)
    throw Error(where, "mesh has " + std::to_string(uvs.size()) + " UVs for " + std::to_string(nv) + " vertices");
  if (!face_material.empty() && face_material.size() != faces.size())
    throw Error(where, "mesh has " + std::to_string(face_material.size()) + " face materials for " +
                           std::to_string(faces.size()) + " faces");
  auto per_face = [&](size_t n, const std::string& what) {
    if (n != 0 && n != faces.size())
      throw Error(where, "mesh has " + std::to_string(n) + " " + what + " for " + std::to_string(faces.size()) + " faces");
  };
  per_face(face_colors.size(), "face colours");
  per_face(face_group.size(), "face groups");
  for (const auto& p : face_properties)
    if (p.values.size() != faces.size())
      throw Error(where, "face property '" + p.name + "' has " + std::to_string(p.values.size()) + " values for " +
                             std::to_string(faces.size()) + " faces");
  for (int32_t g : face_group)
    if (g >= int32_t(groups.size())) throw Error(where, "face group index out of range");
  for (size_t f = 0; f < faces.size(); ++f)
    for (uint32_t v : faces[f])
      if (v >= nv)
        throw Error(where, "face " + std::to_string(f) + " references vertex " + std::to_string(v) + " of " +
                               std::to_string(nv));
  for (size_t i = 0; i < nv; ++i)
    if (!vertices[i].allFinite()) throw Error(where, "vertex " + std::to_string(i) + " is not finite");
  if (!origin.allFinite()) throw Error(where, "mesh origin is not finite");
  for (int32_t m : face_material)
    if (m >= int32_t(materials.size())) throw Error(where, "face material index out of range");
  for (const auto& m : materials)
    if (m.texture >= int(textures.size())) throw Error(where, "material texture index out of range");
}

// ---------------------------------------------------------------- format detection
const char* to_string(MeshFormat f) {
  switch (f) {
    case MeshFormat::obj: return "OBJ";
    case MeshFormat::ply: return "PLY";
    case MeshFormat::gltf: return "glTF";
    case MeshFormat::glb: return "GLB";
    case MeshFormat::b3dm: return "b3dm";
    case MeshFormat::tileset: return "tileset.json";
    case MeshFormat::other: return "mesh (assimp)";
    default: return "unknown";
  }
}

namespace {
std::string lower_ext(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}
}  // namespace

MeshFormat detect_mesh_format(const std::string& path) {
  char magic[4] = {0, 0, 0, 0};
  {
    std::ifstream f(path, std::ios::binary);
    if (f) f.read(magic, 4);
  }
  if (std::memcmp(magic, "glTF", 4) == 0) return MeshFormat::glb;
  if (std::memcmp(magic, "b3dm", 4) == 0) return MeshFormat::b3dm;
  if (std::memcmp(magic, "ply", 3) == 0) return MeshFormat::ply;
  const std::string e = lower_ext(path);
  if (e == ".obj") return MeshFormat::obj;
  if (e == ".ply") return MeshFormat::ply;
  if (e == ".glb") return MeshFormat::glb;
  if (e == ".b3dm") return MeshFormat::b3dm;
  if (e == ".gltf") return MeshFormat::gltf;
  if (e == ".json") return MeshFormat::tileset;
  if (e == ".fbx" || e == ".dae" || e == ".3ds" || e == ".stl" || e == ".off") return MeshFormat::other;
  return MeshFormat::unknown;
}

bool is_mesh_file(const std::string& path) {
  MeshFormat f = detect_mesh_format(path);
  if (f == MeshFormat::unknown) return false;
  return f != MeshFormat::ply || ply::has_faces(path);  // PLY: a mesh when it declares faces
}

// ---------------------------------------------------------------- assimp reader
namespace {

// Serves the main OBJ from memory (with vertex coordinates shifted by a
// double-precision origin, so that large georeferenced values survive
// assimp's float parsing) and every other file (MTL, textures) from disk.
class ShiftedObjIO : public Assimp::DefaultIOSystem {
 public:
  ShiftedObjIO(std::string main, std::string text) : main_(std::move(main)), text_(std::move(text)) {}
  bool Exists(const char* f) const override { return main_ == f || Assimp::DefaultIOSystem::Exists(f); }
  Assimp::IOStream* Open(const char* f, const char* mode) override {
    if (main_ == f)
      return new Assimp::MemoryIOStream(reinterpret_cast<const uint8_t*>(text_.data()), text_.size(), false);
    return Assimp::DefaultIOSystem::Open(f, mode);
  }
  void Close(Assimp::IOStream* s) override { delete s; }

 private:
  std::string main_, text_;
};

// Rewrites "v x y z ..." lines relative to the first vertex (rounded to whole
// units) when coordinates are large; returns false when nothing was needed.
bool shift_obj_vertices(const std::string& text, std::string& out, Eigen::Vector3d& origin) {
  size_t pos = 0;
  bool found = false;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    if (eol - pos > 2 && text[pos] == 'v' && (text[pos + 1] == ' ' || text[pos + 1] == '\t')) {
      std::istringstream s(text.substr(pos + 2, eol - pos - 2));
      double x, y, z;
      if (s >> x >> y >> z) {
        origin = Eigen::Vector3d(std::round(x), std::round(y), std::round(z));
        found = true;
      }
      break;
    }
    pos = eol + 1;
  }
  if (!found || origin.cwiseAbs().maxCoeff() < 1e4) {
    origin.setZero();
    return false;
  }
  out.clear();
  out.reserve(text.size());
  pos = 0;
  char buf[128];
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) eol = text.size();
    if (eol - pos > 2 && text[pos] == 'v' && (text[pos + 1] == ' ' || text[pos + 1] == '\t')) {
      std::string rest = text.substr(pos + 2, eol - pos - 2);
      std::istringstream s(rest);
      double x, y, z;
      if (s >> x >> y >> z) {
        std::snprintf(buf, sizeof buf, "v %.6f %.6f %.6f", x - origin.x(), y - origin.y(), z - origin.z());
        out += buf;
        std::string tail;
        std::getline(s, tail);
        out += tail;
        out += '\n';
        pos = eol + 1;
        continue;
      }
    }
    out.append(text, pos, eol - pos);
    out += '\n';
    pos = eol + 1;
  }
  return true;
}

// Reads the file into `imp` (an OBJ with large coordinates shifted to a local
// `origin` first, so that assimp's floats keep their precision).
const aiScene* import_scene(Assimp::Importer& imp, const std::string& path, MeshFormat fmt, Eigen::Vector3d& origin) {
  if (fmt == MeshFormat::obj) {
    auto bytes = read_bytes(path, "mesh file");
    std::string text(bytes.begin(), bytes.end()), shifted;
    if (shift_obj_vertices(text, shifted, origin)) imp.SetIOHandler(new ShiftedObjIO(path, std::move(shifted)));
  }
  const unsigned flags = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices |
                         aiProcess_SortByPType;
  imp.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  // keep one aiMesh per OBJ group/object (their names are the face groups)
  imp.SetPropertyBool(AI_CONFIG_PP_PTV_KEEP_HIERARCHY, true);
  const aiScene* sc = imp.ReadFile(path, flags);
  if (!sc) {
    std::string e = imp.GetErrorString();
    while (!e.empty() && (e.back() == '\n' || e.back() == '\r')) e.pop_back();
    throw Error(path, "cannot read mesh: " + e);
  }
  return sc;
}

// An assimp texture: embedded compressed (width = byte count), embedded raw
// texels, or none.
Texture embedded_texture(const aiScene* sc, const std::string& path, const std::string& ref) {
  int k = std::atoi(ref.c_str() + 1);
  if (k < 0 || unsigned(k) >= sc->mNumTextures) throw Error(path, "bad embedded texture reference " + ref);
  const aiTexture* at = sc->mTextures[k];
  if (at->mHeight == 0)
    return decode_texture(reinterpret_cast<const uint8_t*>(at->pcData), at->mWidth, path + "#" + ref);
  Texture t;
  t.name = path + "#" + ref;
  t.width = int(at->mWidth);
  t.height = int(at->mHeight);
  t.rgba.resize(size_t(t.width) * t.height * 4);
  for (size_t i = 0; i < size_t(t.width) * t.height; ++i) {
    const aiTexel& x = at->pcData[i];
    t.rgba[i * 4] = x.r;
    t.rgba[i * 4 + 1] = x.g;
    t.rgba[i * 4 + 2] = x.b;
    t.rgba[i * 4 + 3] = x.a;
  }
  return t;
}

// The mesh's textures, loaded once per reference ("*k" embedded, else a file
// next to the mesh); -1 for a missing file (unless textures are required).
class AssimpTextures {
 public:
  AssimpTextures(const aiScene* sc, const std::string& path, const MeshReadOptions& opt, Mesh& m)
      : sc_(sc), path_(path), dir_(fs::path(path).parent_path()), opt_(opt), m_(m) {}
  int operator()(const std::string& ref, const std::string& mat_name) {
    auto it = index_.find(ref);
    if (it != index_.end()) return it->second;
    Texture t;
    if (!ref.empty() && ref[0] == '*') {
      t = embedded_texture(sc_, path_, ref);
    } else {
      std::string r = ref;
      std::replace(r.begin(), r.end(), '\\', '/');
      fs::path p = fs::path(r).is_absolute() ? fs::path(r) : dir_ / r;
      if (!fs::exists(p)) {
        if (opt_.require_textures)
          throw Error(path_, "texture '" + ref + "' of material '" + mat_name + "' not found (looked for " +
                                 p.string() + ")");
        log::warn(path_ + ": texture '" + ref + "' not found; material '" + mat_name + "' uses its base colour");
        index_[ref] = -1;
        return -1;
      }
      t = load_texture_file(p.string());
    }
    m_.textures.push_back(std::move(t));
    index_[ref] = int(m_.textures.size()) - 1;
    return index_[ref];
  }

 private:
  const aiScene* sc_;
  const std::string& path_;
  const fs::path dir_;
  const MeshReadOptions& opt_;
  Mesh& m_;
  std::map<std::string, int> index_;
};

// The scene's materials into m.materials (with their textures); returns, per
// material, whether it is assimp's stand-in for files without one.
std::vector<bool> read_materials(const aiScene* sc, const std::string& path, const MeshReadOptions& opt, Mesh& m) {
  AssimpTextures texture_for(sc, path, opt, m);
  std::vector<bool> default_material(sc->mNumMaterials, false);
  for (unsigned i = 0; i < sc->mNumMaterials; ++i) {
    const aiMaterial* am = sc->mMaterials[i];
    Material mat;
    aiString nm;
    if (am->Get(AI_MATKEY_NAME, nm) == AI_SUCCESS) mat.name = nm.C_Str();
    if (mat.name.empty()) mat.name = "material_" + std::to_string(i);
    aiColor4D kd(1, 1, 1, 1);
    if (am->Get(AI_MATKEY_COLOR_DIFFUSE, kd) == AI_SUCCESS) mat.base_color = Eigen::Vector4f(kd.r, kd.g, kd.b, 1.0f);
    float opacity = 1;
    if (am->Get(AI_MATKEY_OPACITY, opacity) == AI_SUCCESS) mat.base_color[3] = opacity;
    aiString tp;
    if (am->GetTextureCount(aiTextureType_DIFFUSE) > 0 && am->GetTexture(aiTextureType_DIFFUSE, 0, &tp) == AI_SUCCESS &&
        tp.length > 0) {
      mat.texture = texture_for(tp.C_Str(), mat.name);
      // OBJ/MTL: the texture is the colour (Kd is the untextured fallback).
      if (mat.texture >= 0) mat.base_color = Eigen::Vector4f(1, 1, 1, mat.base_color[3]);
    }
    // assimp's stand-in material for files without one carries no colour of the file
    if (mat.name == AI_DEFAULT_MATERIAL_NAME && mat.texture < 0) default_material[i] = true;
    m.materials.push_back(mat);
  }
  return default_material;
}

// Appends every aiMesh (one face group each): vertices with colours and UVs
// when any mesh has them, triangles with their material and group.
void append_meshes(const aiScene* sc, const std::vector<bool>& default_material, Mesh& m) {
  bool any_color = false, any_uv = false;
  for (unsigned k = 0; k < sc->mNumMeshes; ++k) {
    any_color |= sc->mMeshes[k]->HasVertexColors(0);
    any_uv |= sc->mMeshes[k]->HasTextureCoords(0);
  }
  std::map<std::string, int32_t> group_index;
  for (unsigned k = 0; k < sc->mNumMeshes; ++k) {
    const aiMesh* am = sc->mMeshes[k];
    const uint32_t base = uint32_t(m.vertices.size());
    const std::string gname = am->mName.C_Str();
    auto gi = group_index.emplace(gname, int32_t(m.groups.size()));
    if (gi.second) m.groups.push_back(gname);
    for (unsigned i = 0; i < am->mNumVertices; ++i) {
      const aiVector3D& p = am->mVertices[i];
      m.vertices.emplace_back(p.x, p.y, p.z);
      if (any_color) {
        if (am->HasVertexColors(0)) {
          const aiColor4D& c = am->mColors[0][i];
          m.colors.emplace_back(c.r, c.g, c.b, c.a);
        } else {
          m.colors.emplace_back(1, 1, 1, 1);
        }
      }
      if (any_uv) {
        if (am->HasTextureCoords(0)) {
          const aiVector3D& t = am->mTextureCoords[0][i];
          m.uvs.emplace_back(t.x, 1.0f - t.y);  // bottom-left -> glTF top-left
        } else {
          m.uvs.emplace_back(0, 0);
        }
      }
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& af = am->mFaces[f];
      if (af.mNumIndices != 3) continue;
      m.faces.push_back({base + af.mIndices[0], base + af.mIndices[1], base + af.mIndices[2]});
      const unsigned mi = am->mMaterialIndex;
      m.face_material.push_back(mi < m.materials.size() && !default_material[mi] ? int32_t(mi) : -1);
      m.face_group.push_back(gi.first->second);
    }
  }
}

Mesh read_assimp(const std::string& path, MeshFormat fmt, const MeshReadOptions& opt) {
  if (!fs::exists(path)) throw Error(path, "file not found");
  Assimp::Importer imp;
  Mesh m;
  const aiScene* sc = import_scene(imp, path, fmt, m.origin);
  const std::vector<bool> default_material = read_materials(sc, path, opt, m);
  append_meshes(sc, default_material, m);
  // A PLY or untextured OBJ has assimp's default material only: keep it, it is harmless.
  if (m.faces.empty()) throw Error(path, "mesh has no triangles");
  m.validate(path);
  return m;
}
}  // namespace

Mesh read_mesh(const std::string& path, const MeshReadOptions& opt) {
  if (!fs::exists(path)) throw Error(path, "file not found");
  MeshFormat f = detect_mesh_format(path);
  Mesh m;
  switch (f) {
    case MeshFormat::glb:
    case MeshFormat::gltf: m = read_gltf_file(path, opt); break;
    case MeshFormat::b3dm: m = read_b3dm_file(path, opt); break;
    case MeshFormat::tileset: m = read_tileset(path, opt); break;
    case MeshFormat::ply: m = read_ply_mesh(path, opt); break;
    case MeshFormat::obj:
    case MeshFormat::other: m = read_assimp(path, f, opt); break;
    default: throw Error(path, "not a mesh format this build reads (OBJ, PLY, glTF, GLB, b3dm, tileset.json)");
  }
  if (m.faces.empty()) throw Error(path, "mesh has no triangles");
  return m;
}

// ---------------------------------------------------------------- writers
void write_mesh_obj(const Mesh& mesh, const std::string& path, const ObjWriteOptions& opt) {
  mesh.validate(path);
  const fs::path p(path);
  const std::string stem = p.stem().string();
  const fs::path dir = p.parent_path();
  const bool with_mtl = opt.write_materials && !mesh.materials.empty();
  const bool with_uv = opt.write_uvs && !mesh.uvs.empty();
  const bool with_col = opt.write_colors && !mesh.colors.empty();
  const bool groups = opt.face_group && !opt.face_group->empty();
  if (groups && opt.face_group->size() != mesh.faces.size())
    throw Error(path, "face groups do not match the face count");
  std::vector<std::unique_ptr<AtomicFile>> extra;
  std::vector<std::string> tex_files(mesh.textures.size());
  if (with_mtl) {
    for (size_t t = 0; t < mesh.textures.size(); ++t) {
      tex_files[t] = stem + "_tex" + std::to_string(t) + ".png";
      write_png(mesh.textures[t], (dir / tex_files[t]).string());
    }
    AtomicFile mtl((dir / (stem + ".mtl")).string());
    {
      std::ofstream o(mtl.temp_path());
      if (!o) throw Error(mtl.final_path(), "cannot write");
      o << "# terraseg\n";
      for (const auto& m : mesh.materials) {
        o << "newmtl " << m.name << "\n";
        o << "Kd " << m.base_color[0] << " " << m.base_color[1] << " " << m.base_color[2] << "\n";
        if (m.base_color[3] < 1) o << "d " << m.base_color[3] << "\n";
        if (m.texture >= 0) o << "map_Kd " << tex_files[m.texture] << "\n";
      }
      if (!o) throw Error(mtl.final_path(), "write failed");
    }
    mtl.commit();
  }
  AtomicFile out(path);
  {
    FILE* o = std::fopen(out.temp_path().c_str(), "wb");
    if (!o) throw Error(path, "cannot write");
    std::unique_ptr<FILE, int (*)(FILE*)> guard(o, std::fclose);
    std::fprintf(o, "# terraseg mesh: %zu vertices, %zu faces\n", mesh.vertices.size(), mesh.faces.size());
    if (with_mtl) std::fprintf(o, "mtllib %s.mtl\n", stem.c_str());
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      Eigen::Vector3d w = mesh.world(i);
      if (with_col) {
        const auto& c = mesh.colors[i];
        std::fprintf(o, "v %.6f %.6f %.6f %.4f %.4f %.4f\n", w.x(), w.y(), w.z(), c[0], c[1], c[2]);
      } else {
        std::fprintf(o, "v %.6f %.6f %.6f\n", w.x(), w.y(), w.z());
      }
    }
    if (with_uv)
      for (const auto& t : mesh.uvs) std::fprintf(o, "vt %.7f %.7f\n", t.x(), 1.0f - t.y());
    // faces sorted by (group, material) so each run gets one g/usemtl line
    std::vector<size_t> order(mesh.faces.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    auto key = [&](size_t f) {
      int g = groups ? (*opt.face_group)[f] : 0;
      int mt = mesh.face_material.empty() ? -1 : mesh.face_material[f];
      return std::make_pair(g, mt);
    };
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return key(a) < key(b); });
    std::pair<int, int> cur(INT32_MIN, INT32_MIN);
    for (size_t f : order) {
      auto k = key(f);
      if (groups && k.first != cur.first) {
        std::string gn = size_t(k.first) < opt.group_names.size() && k.first >= 0 ? opt.group_names[k.first]
                                                                                   : "group_" + std::to_string(k.first);
        std::fprintf(o, "g %s\n", gn.c_str());
      }
      if (with_mtl && k.second >= 0 && (k != cur)) std::fprintf(o, "usemtl %s\n", mesh.materials[k.second].name.c_str());
      cur = k;
      const auto& t = mesh.faces[f];
      if (with_uv)
        std::fprintf(o, "f %u/%u %u/%u %u/%u\n", t[0] + 1, t[0] + 1, t[1] + 1, t[1] + 1, t[2] + 1, t[2] + 1);
      else
        std::fprintf(o, "f %u %u %u\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    if (std::ferror(o)) throw Error(path, "write failed");
  }
  out.commit();
}

namespace {
void write_rgb8(std::ostream& o, const Eigen::Vector4f& rgba) {
  uint8_t c[3];
  for (int k = 0; k < 3; ++k) c[k] = uint8_t(std::lround(std::clamp(rgba[k], 0.0f, 1.0f) * 255.0f));
  o.write(reinterpret_cast<const char*>(c), 3);
}
}  // namespace

void write_mesh_ply(const Mesh& mesh, const std::string& path, const std::vector<FaceProperty>& props) {
  mesh.validate(path);
  for (const auto& fp : props)
    if (fp.values.size() != mesh.faces.size())
      throw Error(path, "face property '" + fp.name + "' does not match the face count");
  AtomicFile out(path);
  {
    std::ofstream o(out.temp_path(), std::ios::binary);
    if (!o) throw Error(path, "cannot write");
    const bool col = !mesh.colors.empty();
    // local float coordinates + the origin as a comment (the data/ply_io.hpp
    // convention), so georeferenced values survive float-only PLY readers
    char ob[160];
    std::snprintf(ob, sizeof ob, "comment terraseg_origin %.17g %.17g %.17g\n", mesh.origin.x(), mesh.origin.y(),
                  mesh.origin.z());
    o << "ply\nformat binary_little_endian 1.0\ncomment terraseg mesh\n" << ob;
    o << "element vertex " << mesh.vertices.size() << "\n";
    o << "property float x\nproperty float y\nproperty float z\n";
    if (col) o << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    const bool fcol = !mesh.face_colors.empty();
    o << "element face " << mesh.faces.size() << "\nproperty list uchar int vertex_indices\n";
    if (fcol) o << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    for (const auto& fp : props) o << "property int " << fp.name << "\n";
    o << "end_header\n";
    for (size_t i = 0; i < mesh.vertices.size(); ++i) {
      o.write(reinterpret_cast<const char*>(mesh.vertices[i].data()), 12);
      if (col) write_rgb8(o, mesh.colors[i]);
    }
    for (size_t f = 0; f < mesh.faces.size(); ++f) {
      uint8_t n = 3;
      o.write(reinterpret_cast<const char*>(&n), 1);
      int32_t idx[3] = {int32_t(mesh.faces[f][0]), int32_t(mesh.faces[f][1]), int32_t(mesh.faces[f][2])};
      o.write(reinterpret_cast<const char*>(idx), 12);
      if (fcol) write_rgb8(o, mesh.face_colors[f]);
      for (const auto& fp : props) o.write(reinterpret_cast<const char*>(&fp.values[f]), 4);
    }
    if (!o) throw Error(path, "write failed");
  }
  out.commit();
}

}  // namespace terraseg
