#include "data/mesh/mesh_ply.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "data/core/error.hpp"
#include "data/core/log.hpp"

namespace fs = std::filesystem;

namespace terraseg {

namespace {

enum class PlyType { i8, u8, i16, u16, i32, u32, f32, f64 };
enum class PlyFormat { ascii, little, big };

struct PlyProp {
  std::string name;
  bool list = false;
  PlyType count_type = PlyType::u8, type = PlyType::f32;
};
struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProp> props;
};
struct PlyHeader {
  PlyFormat format = PlyFormat::ascii;
  std::vector<PlyElement> elements;
  std::vector<std::string> texture_files;
  bool has_origin = false;
  Eigen::Vector3d origin{0, 0, 0};
  size_t data_offset = 0;
};

PlyType parse_type(const std::string& t, const std::string& path) {
  if (t == "char" || t == "int8") return PlyType::i8;
  if (t == "uchar" || t == "uint8") return PlyType::u8;
  if (t == "short" || t == "int16") return PlyType::i16;
  if (t == "ushort" || t == "uint16") return PlyType::u16;
  if (t == "int" || t == "int32") return PlyType::i32;
  if (t == "uint" || t == "uint32") return PlyType::u32;
  if (t == "float" || t == "float32") return PlyType::f32;
  if (t == "double" || t == "float64") return PlyType::f64;
  throw Error(path, "PLY header: unknown property type '" + t + "'");
}

int type_size(PlyType t) {
  switch (t) {
    case PlyType::i8:
    case PlyType::u8: return 1;
    case PlyType::i16:
    case PlyType::u16: return 2;
    case PlyType::f64: return 8;
    default: return 4;
  }
}

// Colour channel scale of a PLY type: integers are full-range, floats 0..1.
float color_scale(PlyType t) {
  if (t == PlyType::u16 || t == PlyType::i16) return 1.0f / 65535.0f;
  if (t == PlyType::f32 || t == PlyType::f64) return 1.0f;
  return 1.0f / 255.0f;
}

void parse_header_line(const std::string& line, PlyHeader& h, const std::string& path) {
  std::istringstream ls(line);
  std::string key;
  ls >> key;
  if (key.empty() || key == "obj_info") return;
  if (key == "format") {
    std::string f;
    ls >> f;
    if (f == "ascii") h.format = PlyFormat::ascii;
    else if (f == "binary_little_endian") h.format = PlyFormat::little;
    else if (f == "binary_big_endian") h.format = PlyFormat::big;
    else throw Error(path, "PLY header: unknown format '" + f + "'");
  } else if (key == "comment") {
    std::string what;
    ls >> what;
    if (what == "TextureFile") {
      std::string name;
      std::getline(ls >> std::ws, name);
      while (!name.empty() && (name.back() == '\r' || name.back() == ' ')) name.pop_back();
      h.texture_files.push_back(name);
    } else if (what == "terraseg_origin") {
      double x, y, z;
      if (ls >> x >> y >> z) h.origin = Eigen::Vector3d(x, y, z), h.has_origin = true;
    }
  } else if (key == "element") {
    PlyElement e;
    if (!(ls >> e.name >> e.count)) throw Error(path, "PLY header: bad element line '" + line + "'");
    h.elements.push_back(e);
  } else if (key == "property") {
    if (h.elements.empty()) throw Error(path, "PLY header: property before any element");
    PlyProp p;
    std::string t;
    ls >> t;
    if (t == "list") {
      std::string ct, vt;
      ls >> ct >> vt;
      p.list = true;
      p.count_type = parse_type(ct, path);
      p.type = parse_type(vt, path);
    } else {
      p.type = parse_type(t, path);
    }
    if (!(ls >> p.name)) throw Error(path, "PLY header: property without a name");
    h.elements.back().props.push_back(p);
  } else {
    throw Error(path, "PLY header: unexpected line '" + line + "'");
  }
}

PlyHeader parse_header(const std::vector<char>& bytes, const std::string& path) {
  PlyHeader h;
  size_t pos = 0;
  bool first = true;
  while (true) {
    size_t eol = std::find(bytes.begin() + pos, bytes.end(), '\n') - bytes.begin();
    if (eol >= bytes.size()) throw Error(path, "PLY header has no end_header line");
    std::string line(bytes.begin() + pos, bytes.begin() + eol);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos = eol + 1;
    if (first) {
      if (line != "ply") throw Error(path, "not a PLY file (no 'ply' magic line)");
      first = false;
      continue;
    }
    if (line == "end_header") break;
    parse_header_line(line, h, path);
  }
  h.data_offset = pos;
  return h;
}

// Reads numbers from the body, ASCII or binary.
struct Cursor {
  const char* p;
  const char* end;
  PlyFormat format;
  const std::string& path;

  double next(PlyType t) {
    if (format == PlyFormat::ascii) {
      while (p < end && std::isspace(static_cast<unsigned char>(*p))) ++p;
      if (p >= end) throw Error(path, "PLY data ends before the element counts of its header (truncated)");
      char* e = nullptr;
      double v = std::strtod(p, &e);
      if (e == p) throw Error(path, "bad number in the ASCII PLY data");
      p = e;
      return v;
    }
    const int n = type_size(t);
    if (end - p < n) throw Error(path, "PLY data ends before the element counts of its header (truncated)");
    uint8_t b[8];
    std::memcpy(b, p, size_t(n));
    p += n;
    if (format == PlyFormat::big) std::reverse(b, b + n);
    return decode(b, t);
  }
  static double decode(const uint8_t* b, PlyType t) {
    switch (t) {
      case PlyType::i8: return double(int8_t(b[0]));
      case PlyType::u8: return double(b[0]);
      case PlyType::i16: return double(load<int16_t>(b));
      case PlyType::u16: return double(load<uint16_t>(b));
      case PlyType::i32: return double(load<int32_t>(b));
      case PlyType::u32: return double(load<uint32_t>(b));
      case PlyType::f32: return double(load<float>(b));
      default: return load<double>(b);
    }
  }
  template <class T>
  static T load(const uint8_t* b) {
    T v;
    std::memcpy(&v, b, sizeof v);
    return v;
  }
  size_t list_count(const PlyProp& pr) {
    double c = next(pr.count_type);
    if (!(c >= 0) || c > 1e6) throw Error(path, "PLY list '" + pr.name + "' has a bad length");
    return size_t(c);
  }
  void skip(const PlyProp& pr) {
    const size_t n = pr.list ? list_count(pr) : 1;
    for (size_t i = 0; i < n; ++i) next(pr.type);
  }
};

int find_prop(const PlyElement& e, std::initializer_list<const char*> names) {
  for (const char* n : names)
    for (size_t i = 0; i < e.props.size(); ++i)
      if (e.props[i].name == n) return int(i);
  return -1;
}

// Vertex columns before the origin is chosen.
struct PlyVertices {
  std::vector<Eigen::Vector3d> pos;
  std::vector<Eigen::Vector4f> col;
  std::vector<Eigen::Vector2f> uv;
};

PlyVertices read_vertices(Cursor& c, const PlyElement& e, const std::string& path) {
  const int ix = find_prop(e, {"x"}), iy = find_prop(e, {"y"}), iz = find_prop(e, {"z"});
  if (ix < 0 || iy < 0 || iz < 0) throw Error(path, "PLY vertex element has no x/y/z");
  const int ic[4] = {find_prop(e, {"red", "diffuse_red", "r"}), find_prop(e, {"green", "diffuse_green", "g"}),
                     find_prop(e, {"blue", "diffuse_blue", "b"}), find_prop(e, {"alpha", "a"})};
  const int iu = find_prop(e, {"u", "s", "texture_u"}), iv = find_prop(e, {"v", "t", "texture_v"});
  const bool colored = ic[0] >= 0 && ic[1] >= 0 && ic[2] >= 0, textured = iu >= 0 && iv >= 0;
  PlyVertices v;
  v.pos.resize(e.count);
  if (colored) v.col.resize(e.count);
  if (textured) v.uv.resize(e.count);
  std::vector<double> val(e.props.size(), 0.0);
  for (uint64_t i = 0; i < e.count; ++i) {
    for (size_t k = 0; k < e.props.size(); ++k) {
      if (e.props[k].list) c.skip(e.props[k]);
      else val[k] = c.next(e.props[k].type);
    }
    v.pos[i] = Eigen::Vector3d(val[ix], val[iy], val[iz]);
    if (colored) {
      Eigen::Vector4f rgba(1, 1, 1, 1);
      for (int k = 0; k < 4; ++k)
        if (ic[k] >= 0) rgba[k] = float(val[ic[k]]) * color_scale(e.props[ic[k]].type);
      v.col[i] = rgba;
    }
    if (textured) v.uv[i] = Eigen::Vector2f(float(val[iu]), 1.0f - float(val[iv]));  // bottom-left -> glTF
  }
  return v;
}

// Triangles of the face element, each with its corners' texcoords and the face's columns.
struct PlyFaces {
  std::vector<std::array<uint32_t, 3>> tris;
  std::vector<std::array<Eigen::Vector2f, 3>> corner_uv;  // when the faces carry texcoord lists
  std::vector<Eigen::Vector4f> col;
  std::vector<int32_t> texnumber;
  std::vector<FaceProperty> props;
};

bool is_face_color(const std::string& n) { return n == "red" || n == "green" || n == "blue" || n == "alpha"; }

PlyFaces read_faces(Cursor& c, const PlyElement& e, uint64_t num_vertices, const std::string& path) {
  const int ii = find_prop(e, {"vertex_indices", "vertex_index"});
  if (ii < 0 || !e.props[ii].list) throw Error(path, "PLY face element has no vertex_indices list");
  const int it = find_prop(e, {"texcoord"}), itn = find_prop(e, {"texnumber"});
  const int ic[4] = {find_prop(e, {"red"}), find_prop(e, {"green"}), find_prop(e, {"blue"}), find_prop(e, {"alpha"})};
  const bool colored = ic[0] >= 0 && ic[1] >= 0 && ic[2] >= 0;
  PlyFaces out;
  std::vector<int> prop_slot(e.props.size(), -1);  // scalar props kept as FaceProperty
  for (size_t k = 0; k < e.props.size(); ++k)
    if (!e.props[k].list && int(k) != itn && !(colored && is_face_color(e.props[k].name))) {
      prop_slot[k] = int(out.props.size());
      out.props.push_back({e.props[k].name, {}});
    }
  std::vector<double> val(e.props.size(), 0.0);
  std::vector<uint32_t> idx;
  std::vector<Eigen::Vector2f> tc;
  for (uint64_t f = 0; f < e.count; ++f) {
    idx.clear(), tc.clear();
    for (size_t k = 0; k < e.props.size(); ++k) {
      const PlyProp& pr = e.props[k];
      if (!pr.list) {
        val[k] = c.next(pr.type);
        continue;
      }
      const size_t n = c.list_count(pr);
      for (size_t j = 0; j < n; ++j) {
        const double x = c.next(pr.type);
        if (int(k) == ii) {
          if (!(x >= 0) || x >= double(num_vertices))
            throw Error(path, "PLY face " + std::to_string(f) + " references vertex " + std::to_string(int64_t(x)) +
                                  " of " + std::to_string(num_vertices));
          idx.push_back(uint32_t(x));
        } else if (int(k) == it) {
          if (j % 2 == 0) tc.emplace_back(float(x), 0.0f);
          else tc.back().y() = 1.0f - float(x);  // bottom-left -> glTF
        }
      }
    }
    if (it >= 0 && !tc.empty() && tc.size() != idx.size())
      throw Error(path, "PLY face " + std::to_string(f) + " has " + std::to_string(tc.size()) + " texcoords for " +
                            std::to_string(idx.size()) + " corners");
    Eigen::Vector4f rgba(1, 1, 1, 1);
    if (colored)
      for (int k = 0; k < 4; ++k)
        if (ic[k] >= 0) rgba[k] = float(val[ic[k]]) * color_scale(e.props[ic[k]].type);
    for (size_t j = 1; j + 1 < idx.size(); ++j) {  // fan triangulation
      out.tris.push_back({idx[0], idx[j], idx[j + 1]});
      if (it >= 0)
        out.corner_uv.push_back(tc.empty() ? std::array<Eigen::Vector2f, 3>{}
                                           : std::array<Eigen::Vector2f, 3>{tc[0], tc[j], tc[j + 1]});
      if (colored) out.col.push_back(rgba);
      if (itn >= 0) out.texnumber.push_back(int32_t(std::lround(val[itn])));
      for (size_t k = 0; k < e.props.size(); ++k)
        if (prop_slot[k] >= 0) out.props[size_t(prop_slot[k])].values.push_back(int32_t(std::lround(val[k])));
    }
  }
  return out;
}

// One material per "comment TextureFile"; a missing file follows require_textures.
void add_texture_materials(Mesh& m, const PlyHeader& h, const std::string& path, const MeshReadOptions& opt) {
  const fs::path dir = fs::path(path).parent_path();
  for (size_t t = 0; t < h.texture_files.size(); ++t) {
    Material mat;
    mat.name = "texture_" + std::to_string(t);
    const fs::path p = fs::path(h.texture_files[t]).is_absolute() ? fs::path(h.texture_files[t]) : dir / h.texture_files[t];
    if (fs::exists(p)) {
      m.textures.push_back(load_texture_file(p.string()));
      mat.texture = int(m.textures.size()) - 1;
    } else if (opt.require_textures) {
      throw Error(path, "texture '" + h.texture_files[t] + "' not found (looked for " + p.string() +
                            "; require_textures: false uses the face or vertex colours)");
    } else {
      log::warn(path + ": texture '" + h.texture_files[t] + "' not found; using face/vertex colours");
    }
    m.materials.push_back(mat);
  }
}

Mesh assemble(const PlyHeader& h, PlyVertices v, PlyFaces f, const std::string& path, const MeshReadOptions& opt) {
  Mesh m;
  Eigen::Vector3d shift(0, 0, 0);  // subtracted from the file's coordinates
  if (h.has_origin) {
    m.origin = h.origin;  // the file's coordinates are local to it already
  } else if (!v.pos.empty() && v.pos[0].cwiseAbs().maxCoeff() >= 1e4) {
    m.origin = shift = v.pos[0].array().round().matrix();
  }
  const bool split = !f.corner_uv.empty();  // per-corner UVs: every triangle gets its own vertices
  if (split) {
    for (size_t t = 0; t < f.tris.size(); ++t)
      for (int k = 0; k < 3; ++k) {
        const uint32_t s = f.tris[t][k];
        m.vertices.push_back((v.pos[s] - shift).cast<float>());
        if (!v.col.empty()) m.colors.push_back(v.col[s]);
        m.uvs.push_back(f.corner_uv[t][k]);
        f.tris[t][k] = uint32_t(m.vertices.size() - 1);
      }
  } else {
    m.vertices.resize(v.pos.size());
    for (size_t i = 0; i < v.pos.size(); ++i) m.vertices[i] = (v.pos[i] - shift).cast<float>();
    m.colors = std::move(v.col);
    m.uvs = std::move(v.uv);
  }
  m.faces = std::move(f.tris);
  m.face_colors = std::move(f.col);
  m.face_properties = std::move(f.props);
  add_texture_materials(m, h, path, opt);
  if (!m.materials.empty()) {
    m.face_material.assign(m.faces.size(), 0);
    for (size_t t = 0; t < f.texnumber.size(); ++t)
      m.face_material[t] = f.texnumber[t] >= 0 && size_t(f.texnumber[t]) < m.materials.size() ? f.texnumber[t] : -1;
  }
  m.validate(path);
  return m;
}

}  // namespace

Mesh read_ply_mesh(const std::string& path, const MeshReadOptions& opt) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path, "file not found or unreadable");
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  bytes.push_back('\0');  // strtod stops at the end of ASCII data
  const PlyHeader h = parse_header(bytes, path);
  Cursor c{bytes.data() + h.data_offset, bytes.data() + bytes.size() - 1, h.format, path};
  PlyVertices v;
  PlyFaces f;
  bool have_vertices = false, have_faces = false;
  for (const PlyElement& e : h.elements) {
    if (e.name == "vertex" && !have_vertices) {
      v = read_vertices(c, e, path);
      have_vertices = true;
    } else if (e.name == "face" && !have_faces) {
      if (!have_vertices) throw Error(path, "PLY face element before the vertex element");
      f = read_faces(c, e, v.pos.size(), path);
      have_faces = true;
    } else {
      for (uint64_t i = 0; i < e.count; ++i)
        for (const PlyProp& p : e.props) c.skip(p);
    }
  }
  if (!have_vertices) throw Error(path, "PLY has no vertex element");
  if (f.tris.empty()) throw Error(path, "mesh has no triangles");
  return assemble(h, std::move(v), std::move(f), path, opt);
}

}  // namespace terraseg
