// Labelled meshes -> per-face ASPRS codes (training data from labelled city
// meshes, e.g. SUM-style PLY tiles).
//
// Sources of a face's raw label:
//   property  an integer face property (PLY): `property`, or "label" then
//             "class" when empty;
//   group     the face's group name: OBJ "g"/"o" names, glTF mesh names;
//   material  the face's material name (OBJ usemtl, glTF material);
//   auto      property (label/class) when the mesh has one, else group, else
//             material, taking the first whose values the map names;
//   none      no labels.
// The map ("VALUE=CODE" entries, VALUE a number for properties and a name for
// groups/materials) turns raw labels into ASPRS codes; values it does not name
// get `unmapped`. An empty map keeps property values as the codes (they must
// be 0..255); groups and materials need a map. configs/labels-sum.yaml maps
// SUM's 1 ground, 2 vegetation, 3 building, 4 water, 5 vehicle, 6 boat.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/config.hpp"
#include "data/mesh/mesh.hpp"

namespace terraseg {

struct MeshLabelSourceConfig {
  std::string source = "none";
  std::string property;
  std::vector<std::string> map;
  int unmapped = 1;

  template <class V>
  void visit(V& v) {
    v("source", source,
      "where face labels come from: none, auto, property (PLY face property), group (OBJ group, glTF mesh name), "
      "material (material name)",
      config::one_of({"none", "auto", "property", "group", "material"}));
    v("property", property, "property source: the face property holding the label (empty: label, then class)");
    v("map", map,
      "raw label -> ASPRS code, entries \"VALUE=CODE\" (e.g. \"3=6\" or \"building=6\"); empty: property values are "
      "the codes",
      config::each(map_entry_check()));
    v("unmapped", unmapped, "ASPRS code of faces whose raw label the map does not name (1 = unclassified)",
      config::in_range<int>(0, 255));
  }
  static config::Check<std::string> map_entry_check();
};

// Per-face ASPRS codes (empty when cfg.source is none, or auto finds nothing).
// Throws terraseg::Error(name, ...) when the requested source is absent or a
// property value is not a code.
std::vector<int32_t> face_label_codes(const Mesh& mesh, const MeshLabelSourceConfig& cfg, const std::string& name);

}  // namespace terraseg
