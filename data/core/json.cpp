#include "data/core/json.hpp"

#include "data/core/point_cloud.hpp"

#include "data/core/error.hpp"

namespace terraseg {

namespace {

// Scalars as nlohmann-json writes them; bytes that are not UTF-8 (a LAS
// header's fixed-width text can hold any) become U+FFFD instead of throwing.
std::string scalar(const Json& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

void put(std::string& o, const Json& j, int depth, int expand) {
  if (!j.is_structured()) {
    o += scalar(j);
    return;
  }
  const bool obj = j.is_object();
  if (j.empty()) {
    o += obj ? "{}" : "[]";
    return;
  }
  const bool multi = depth < expand;
  o += obj ? '{' : '[';
  bool first = true;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!first) o += ',';
    if (multi) {
      o += '\n';
      o.append(size_t(2 * (depth + 1)), ' ');
    } else if (!first) {
      o += ' ';
    }
    if (obj) o += scalar(Json(it.key())) + ": ";
    put(o, *it, depth + 1, expand);
    first = false;
  }
  if (multi) {
    o += '\n';
    o.append(size_t(2 * depth), ' ');
  }
  o += obj ? '}' : ']';
}

}  // namespace

std::string json_text(const Json& j, int expand_depth) {
  std::string o;
  put(o, j, 0, expand_depth);
  return o + "\n";
}

Json parse_json(const std::string& text, const std::string& where) {
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    std::string what = e.what();
    const size_t p = what.find("] ");  // drop nlohmann's "[json.exception.parse_error.101] " tag
    throw Error(where, "invalid JSON: " + (p == std::string::npos ? what : what.substr(p + 2)));
  }
}

Json crs_json(const Crs& c) {
  return Json{{"name", c.name},
              {"epsg", c.epsg},
              {"description", describe(c)},
              {"geographic", c.geographic},
              {"user_defined", c.user_defined},
              {"vertical", Json{{"name", c.vertical_name}, {"epsg", c.vertical_epsg}, {"ellipsoidal", c.ellipsoidal_heights}}},
              {"has_wkt", !c.wkt.empty()},
              {"horizontal_units", to_string(c.horizontal_units)},
              {"vertical_units", to_string(c.vertical_units)}};
}

}  // namespace terraseg
