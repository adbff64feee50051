// JSON through one library, nlohmann-json: documents are built as
// terraseg::Json (insertion-ordered keys) and written by json_text, which only
// chooses the layout; escaping and number formatting are nlohmann-json's
// (numbers in their shortest round-trip form, NaN and infinities as null).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace terraseg {

using Json = nlohmann::ordered_json;
struct Crs;

// A CRS for reports: {"name", "epsg", "description", "geographic", "user_defined",
// "vertical": {"name", "epsg", "ellipsoidal"}, "has_wkt", "horizontal_units", "vertical_units"}.
Json crs_json(const Crs& crs);

// The text of `j`: objects and arrays nested less than `expand_depth` deep
// get one member per line (two-space indent); deeper ones stay on one line as
// {"key": value, ...} / [a, b]. Ends with a newline.
std::string json_text(const Json& j, int expand_depth = 1);

// Parses `text` (a whole JSON document); bad JSON throws Error(where,
// "invalid JSON: <what nlohmann-json says>").
Json parse_json(const std::string& text, const std::string& where);

}  // namespace terraseg
