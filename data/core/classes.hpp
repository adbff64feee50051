// The three terraseg classes and how ASPRS codes map onto them.
//   default map (../shared/data/README.md): 2 -> ground, 6 -> building,
//   3/4/5 -> tree, every other code -> ignored (not scored, not a target).
//   output codes: ground 2, building 6, tree 5 (high vegetation), 1 = not labelled.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace terraseg {

enum Class : uint8_t { kGround = 0, kBuilding = 1, kTree = 2, kNumClasses = 3, kIgnore = 255 };
const char* class_name(uint8_t c);  // "ground", "building", "tree", "ignored"

struct ClassMap {
  std::vector<int> ground{2};
  std::vector<int> building{6};
  std::vector<int> tree{3, 4, 5};
  // ASPRS codes written for each class on output.
  int out_ground = 2, out_building = 6, out_tree = 5, out_unlabelled = 1;

  template <class V>
  void visit(V& v);

  // Class of an ASPRS code (kIgnore when unmapped). For per-point loops,
  // build the table once with make_lut().
  uint8_t to_class(int asprs) const;
  int to_asprs(uint8_t cls) const;
  std::array<uint8_t, 256> make_lut() const;
};

// Loads a class map YAML (keys ground, building, tree, out_*); "" -> default.
ClassMap load_class_map(const std::string& path);

}  // namespace terraseg

#include "data/core/config.hpp"
template <class V>
void terraseg::ClassMap::visit(V& v) {
  v("ground", ground, "ASPRS codes that are ground", config::each(config::in_range<int>(0, 255)));
  v("building", building, "ASPRS codes that are building", config::each(config::in_range<int>(0, 255)));
  v("tree", tree, "ASPRS codes that are tree (vegetation)", config::each(config::in_range<int>(0, 255)));
  v("out_ground", out_ground, "ASPRS code written for ground", config::in_range<int>(0, 255));
  v("out_building", out_building, "ASPRS code written for building", config::in_range<int>(0, 255));
  v("out_tree", out_tree, "ASPRS code written for tree", config::in_range<int>(0, 255));
  v("out_unlabelled", out_unlabelled, "ASPRS code written for a point no step could label",
    config::in_range<int>(0, 255));
}
