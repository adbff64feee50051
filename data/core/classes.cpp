#include "data/core/classes.hpp"

#include "data/core/error.hpp"

namespace terraseg {

const char* class_name(uint8_t c) {
  switch (c) {
    case kGround: return "ground";
    case kBuilding: return "building";
    case kTree: return "tree";
    default: return "ignored";
  }
}

std::array<uint8_t, 256> ClassMap::make_lut() const {
  std::array<uint8_t, 256> lut;
  lut.fill(kIgnore);
  for (int c : ground) lut[static_cast<uint8_t>(c)] = kGround;
  for (int c : building) lut[static_cast<uint8_t>(c)] = kBuilding;
  for (int c : tree) lut[static_cast<uint8_t>(c)] = kTree;
  return lut;
}

uint8_t ClassMap::to_class(int asprs) const {
  for (int c : ground)
    if (c == asprs) return kGround;
  for (int c : building)
    if (c == asprs) return kBuilding;
  for (int c : tree)
    if (c == asprs) return kTree;
  return kIgnore;
}

int ClassMap::to_asprs(uint8_t cls) const {
  switch (cls) {
    case kGround: return out_ground;
    case kBuilding: return out_building;
    case kTree: return out_tree;
    default: return out_unlabelled;
  }
}

ClassMap load_class_map(const std::string& path) {
  ClassMap m;
  if (path.empty()) return m;
  m = config::load<ClassMap>(path);
  for (int a : m.ground)
    for (int b : m.building)
      if (a == b) throw Error(path, "code " + std::to_string(a) + " is both ground and building");
  return m;
}

}  // namespace terraseg
