#include "data/mesh/mesh_face_labels.hpp"

#include <cmath>
#include <cstdlib>
#include <map>

#include "data/core/error.hpp"

namespace terraseg {

namespace {

bool parse_entry(const std::string& e, std::string& key, int& code) {
  const size_t eq = e.rfind('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 >= e.size()) return false;
  key = e.substr(0, eq);
  char* end = nullptr;
  const long c = std::strtol(e.c_str() + eq + 1, &end, 10);
  if (*end != '\0' || c < 0 || c > 255) return false;
  code = int(c);
  return true;
}

std::map<std::string, int> parse_map(const std::vector<std::string>& entries) {
  std::map<std::string, int> m;
  for (const auto& e : entries) {
    std::string k;
    int c = 0;
    if (parse_entry(e, k, c)) m[k] = c;
  }
  return m;
}

// Raw value of a property as the map's key ("3", "-1").
std::string number_key(int32_t v) { return std::to_string(v); }

std::vector<int32_t> from_property(const Mesh& mesh, const FaceProperty& p, const std::map<std::string, int>& map,
                                   int unmapped, const std::string& name) {
  std::vector<int32_t> out(mesh.faces.size());
  for (size_t f = 0; f < out.size(); ++f) {
    const int32_t v = p.values[f];
    if (!map.empty()) {
      auto it = map.find(number_key(v));
      out[f] = it == map.end() ? unmapped : it->second;
    } else {
      if (v < 0 || v > 255)
        throw Error(name, "face " + std::to_string(f) + " has " + p.name + " " + std::to_string(v) +
                              ", not an ASPRS code (give labels.map)");
      out[f] = v;
    }
  }
  return out;
}

// Per-face codes from per-face indices into `names` (groups or materials).
std::vector<int32_t> from_names(const std::vector<int32_t>& index, const std::vector<std::string>& names,
                                const std::map<std::string, int>& map, int unmapped, size_t num_faces) {
  std::vector<int32_t> code_of(names.size(), unmapped);
  for (size_t i = 0; i < names.size(); ++i) {
    auto it = map.find(names[i]);
    if (it != map.end()) code_of[i] = it->second;
  }
  std::vector<int32_t> out(num_faces, unmapped);
  for (size_t f = 0; f < index.size() && f < num_faces; ++f)
    if (index[f] >= 0) out[f] = code_of[size_t(index[f])];
  return out;
}

bool map_names_any(const std::vector<std::string>& names, const std::map<std::string, int>& map) {
  for (const auto& n : names)
    if (map.count(n)) return true;
  return false;
}

std::vector<std::string> material_names(const Mesh& m) {
  std::vector<std::string> out;
  for (const auto& mat : m.materials) out.push_back(mat.name);
  return out;
}

const FaceProperty* label_property(const Mesh& mesh, const std::string& wanted) {
  if (!wanted.empty()) return mesh.find_face_property(wanted);
  const FaceProperty* p = mesh.find_face_property("label");
  return p ? p : mesh.find_face_property("class");
}

}  // namespace

config::Check<std::string> MeshLabelSourceConfig::map_entry_check() {
  return [](const std::string& e) {
    std::string k;
    int c = 0;
    return parse_entry(e, k, c) ? std::string() : "must be \"VALUE=CODE\" with CODE 0..255, got \"" + e + "\"";
  };
}

std::vector<int32_t> face_label_codes(const Mesh& mesh, const MeshLabelSourceConfig& cfg, const std::string& name) {
  const std::string& src = cfg.source;
  if (src == "none") return {};
  const auto map = parse_map(cfg.map);
  const bool want_auto = src == "auto";
  if (src == "property" || want_auto) {
    if (const FaceProperty* p = label_property(mesh, cfg.property))
      return from_property(mesh, *p, map, cfg.unmapped, name);
    if (!want_auto)
      throw Error(name, "the mesh has no face property '" + (cfg.property.empty() ? "label' or 'class" : cfg.property) +
                            "' to take labels from");
  }
  if ((src == "group" || src == "material") && map.empty())
    throw Error(name, "labels from " + src + " names need labels.map (\"NAME=CODE\" entries)");
  if (src == "group" || (want_auto && !mesh.face_group.empty() && map_names_any(mesh.groups, map))) {
    if (mesh.face_group.empty()) throw Error(name, "the mesh has no face groups to take labels from");
    return from_names(mesh.face_group, mesh.groups, map, cfg.unmapped, mesh.faces.size());
  }
  const auto mats = material_names(mesh);
  if (src == "material" || (want_auto && !mesh.face_material.empty() && map_names_any(mats, map))) {
    if (mesh.face_material.empty()) throw Error(name, "the mesh has no face materials to take labels from");
    return from_names(mesh.face_material, mats, map, cfg.unmapped, mesh.faces.size());
  }
  return {};
}

}  // namespace terraseg
