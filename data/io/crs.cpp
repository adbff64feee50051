#include "data/io/crs.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <initializer_list>
#include <iterator>
#include <map>

#include "data/core/error.hpp"
#include "data/io/bytes.hpp"

namespace terraseg::las {
namespace {

using bytes::ld;

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// ---------------------------------------------------------------- WKT
struct WktNode {
  std::string key;
  std::vector<std::string> args;  // quoted strings and bare tokens, in order
  std::vector<WktNode> children;
  const WktNode* child(std::initializer_list<const char*> keys) const {
    for (const auto& c : children)
      for (const char* k : keys)
        if (c.key == k) return &c;
    return nullptr;
  }
};

struct WktParser {
  const std::string& s;
  size_t i = 0;
  void ws() {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
  }
  bool node(WktNode& n, int depth) {
    if (depth > 48) return false;
    ws();
    size_t b = i;
    while (i < s.size() && (std::isalnum(static_cast<unsigned char>(s[i])) || s[i] == '_')) ++i;
    if (i == b) return false;
    n.key = s.substr(b, i - b);
    for (auto& c : n.key) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    ws();
    if (i >= s.size() || (s[i] != '[' && s[i] != '(')) return true;  // bare keyword
    ++i;
    while (true) {
      ws();
      if (i >= s.size()) return false;
      if (s[i] == ']' || s[i] == ')') {
        ++i;
        return true;
      }
      if (s[i] == '"') {
        std::string v;
        ++i;
        while (i < s.size()) {
          if (s[i] == '"') {
            if (i + 1 < s.size() && s[i + 1] == '"') {
              v += '"';
              i += 2;
              continue;
            }
            break;
          }
          v += s[i++];
        }
        if (i >= s.size()) return false;
        ++i;
        n.args.push_back(v);
      } else {
        size_t save = i;
        WktNode c;
        size_t b2 = i;
        while (i < s.size() && (std::isalnum(static_cast<unsigned char>(s[i])) || s[i] == '_')) ++i;
        size_t e2 = i;
        ws();
        if (e2 > b2 && i < s.size() && (s[i] == '[' || s[i] == '(')) {
          i = save;
          if (!node(c, depth + 1)) return false;
          n.children.push_back(std::move(c));
        } else {
          i = save;
          size_t b3 = i;
          while (i < s.size() && s[i] != ',' && s[i] != ']' && s[i] != ')') ++i;
          std::string tok = s.substr(b3, i - b3);
          while (!tok.empty() && std::isspace(static_cast<unsigned char>(tok.back()))) tok.pop_back();
          n.args.push_back(tok);
        }
      }
      ws();
      if (i < s.size() && s[i] == ',') ++i;
    }
  }
};

struct UnitInfo {
  bool known = false;
  LinearUnit unit = LinearUnit::metre;
};

UnitInfo unit_of_node(const WktNode* n) {
  UnitInfo u;
  if (!n) return u;
  double f = 0;
  if (n->args.size() >= 2) f = std::strtod(n->args[1].c_str(), nullptr);
  std::string name = n->args.empty() ? "" : n->args[0];
  LinearUnit lu = unit_from_name(name, f);
  if (lu != LinearUnit::unknown) {
    u.known = true;
    u.unit = lu;
  }
  return u;
}

// Linear unit of a CRS node: its own UNIT/LENGTHUNIT, else the first axis' one.
UnitInfo crs_node_unit(const WktNode* n) {
  if (!n) return {};
  if (const WktNode* u = n->child({"UNIT", "LENGTHUNIT"})) return unit_of_node(u);
  for (const auto& c : n->children)
    if (c.key == "AXIS")
      if (const WktNode* u = c.child({"UNIT", "LENGTHUNIT"})) return unit_of_node(u);
  return {};
}

int epsg_of_node(const WktNode* n) {
  if (!n) return 0;
  for (const auto& c : n->children)
    if ((c.key == "AUTHORITY" || c.key == "ID") && c.args.size() >= 2 && lower(c.args[0]) == "epsg")
      return std::atoi(c.args[1].c_str());
  return 0;
}

struct CrsParse {
  Crs crs;
  bool h_known = false, v_known = false;
};

bool is_horizontal_key(const std::string& k) {
  return k == "PROJCS" || k == "PROJCRS" || k == "PROJECTEDCRS" || k == "GEOGCS" || k == "GEOGCRS" || k == "GEODCRS" ||
         k == "GEOCCS" || k == "GEOGRAPHICCRS" || k == "BOUNDCRS";
}
bool is_vertical_key(const std::string& k) { return k == "VERT_CS" || k == "VERTCRS" || k == "VERTICALCRS"; }

// An AXIS of the node (or of its CS) that is a height: a geographic 3D CRS or a
// projected CRS on one (WKT2 "ellipsoidal height (h)", WKT1 "Ellipsoidal height").
bool has_height_axis(const WktNode* n) {
  for (const auto& c : n->children)
    if (c.key == "AXIS" && !c.args.empty() && lower(c.args[0]).find("height") != std::string::npos) return true;
  return false;
}

void parse_vertical_node(const WktNode* vert, CrsParse& out) {
  if (!vert->args.empty()) out.crs.vertical_name = vert->args[0];
  out.crs.vertical_epsg = epsg_of_node(vert);
  UnitInfo u = crs_node_unit(vert);
  if (u.known) {
    out.v_known = true;
    out.crs.vertical_units = u.unit;
  }
}

CrsParse parse_wkt(const std::string& wkt) {
  CrsParse out;
  out.crs.wkt = wkt;
  WktNode root;
  WktParser p{wkt};
  if (!p.node(root, 0)) return out;
  const WktNode* horiz = &root;
  const WktNode* vert = nullptr;
  if (root.key == "COMPD_CS" || root.key == "COMPOUNDCRS") {
    horiz = nullptr;
    for (const auto& c : root.children) {
      if (!horiz && is_horizontal_key(c.key)) horiz = &c;
      if (!vert && is_vertical_key(c.key)) vert = &c;
    }
    if (!root.args.empty()) out.crs.name = root.args[0];
  } else if (is_vertical_key(root.key)) {
    vert = &root;
    horiz = nullptr;
  }
  if (horiz) {
    if (out.crs.name.empty() && !horiz->args.empty()) out.crs.name = horiz->args[0];
    out.crs.epsg = epsg_of_node(horiz);
    out.crs.geographic = horiz->key.rfind("GEOG", 0) == 0 || horiz->key == "GEODCRS";
    if (!vert && (has_height_axis(horiz) || is_ellipsoidal_height_code(out.crs.epsg))) {
      out.crs.ellipsoidal_heights = true;
      out.crs.vertical_name = "ellipsoidal height";
    }
    if (!out.crs.geographic) {
      UnitInfo u = crs_node_unit(horiz);
      if (u.known) {
        out.h_known = true;
        out.crs.horizontal_units = u.unit;
      }
    }
  }
  if (out.crs.epsg == 0 && horiz != &root) out.crs.epsg = epsg_of_node(&root);
  if (vert) parse_vertical_node(vert, out);
  return out;
}

// ---------------------------------------------------------------- GeoTIFF
LinearUnit geotiff_unit(int code) {
  switch (code) {
    case 9001: return LinearUnit::metre;
    case 9002: return LinearUnit::foot_international;
    case 9003: return LinearUnit::foot_us;
    default: return LinearUnit::unknown;
  }
}

struct GeoKeys {
  int model = 0, proj = 0, geog = 0, hunit = 0, vcs = 0, vunit = 0;
  std::string pcs_cit, gt_cit, geog_cit, v_cit;
};

GeoKeys read_geokeys(const std::vector<uint8_t>& keys, const std::vector<uint8_t>* ascii) {
  GeoKeys g;
  size_t nshort = keys.size() / 2;
  if (nshort < 4) return g;
  auto k = [&](size_t i) { return ld<uint16_t>(keys.data() + 2 * i); };
  size_t nkeys = k(3);
  auto ascii_at = [&](size_t off, size_t count) -> std::string {
    if (!ascii || off >= ascii->size()) return "";
    count = std::min(count, ascii->size() - off);
    std::string s(reinterpret_cast<const char*>(ascii->data()) + off, count);
    size_t bar = s.find('|');
    if (bar != std::string::npos) s.resize(bar);
    size_t z = s.find('\0');
    if (z != std::string::npos) s.resize(z);
    return s;
  };
  for (size_t e = 0; e < nkeys && 4 + 4 * e + 3 < nshort; ++e) {
    size_t b = 4 + 4 * e;
    uint16_t id = k(b), loc = k(b + 1), cnt = k(b + 2), val = k(b + 3);
    if (loc == 0) {
      if (id == 1024) g.model = val;
      if (id == 3072) g.proj = val;
      if (id == 2048) g.geog = val;
      if (id == 3076) g.hunit = val;
      if (id == 4096) g.vcs = val;
      if (id == 4099) g.vunit = val;
    } else if (loc == 34737) {
      if (id == 3073) g.pcs_cit = ascii_at(val, cnt);
      if (id == 1026) g.gt_cit = ascii_at(val, cnt);
      if (id == 2049) g.geog_cit = ascii_at(val, cnt);
      if (id == 4097) g.v_cit = ascii_at(val, cnt);
    }
  }
  return g;
}

// The vertical part of GeoTIFF keys: VerticalCSTypeGeoKey is an EPSG vertical
// CRS (5773 EGM96 height), an ellipsoid code (GeoTIFF 1.0: 5001-5035, or a
// geographic 3D CRS such as 4979) or 32767 user-defined (its citation names it).
void geotiff_vertical(const GeoKeys& g, CrsParse& out) {
  if (g.vcs == 0 && g.v_cit.empty()) return;
  if (g.vcs > 0 && g.vcs < 32767 && is_ellipsoidal_height_code(g.vcs)) {
    out.crs.ellipsoidal_heights = true;
    out.crs.vertical_name = g.v_cit.empty() ? "ellipsoidal height" : g.v_cit;
    return;
  }
  if (g.vcs > 0 && g.vcs < 32767) out.crs.vertical_epsg = g.vcs;
  out.crs.vertical_name = !g.v_cit.empty() ? g.v_cit : g.vcs == 32767 ? "user-defined vertical CRS" : "";
  if (out.crs.vertical_name.empty()) out.crs.vertical_name = "EPSG:" + std::to_string(g.vcs);
}

CrsParse parse_geotiff(const std::vector<uint8_t>& keys, const std::vector<uint8_t>* ascii) {
  CrsParse out;
  if (keys.size() / 2 < 4) return out;
  const GeoKeys g = read_geokeys(keys, ascii);
  if (g.proj > 0 && g.proj < 32767)
    out.crs.epsg = g.proj;
  else if (g.geog > 0 && g.geog < 32767 && g.proj == 0)
    out.crs.epsg = g.geog;
  out.crs.geographic = g.model == 2 || (g.model == 0 && g.proj == 0 && g.geog > 0);
  out.crs.user_defined = g.proj == 32767 || (g.proj == 0 && g.geog == 32767) || (g.model != 0 && g.proj == 0 && g.geog == 0);
  out.crs.name = !g.pcs_cit.empty() ? g.pcs_cit : !g.gt_cit.empty() ? g.gt_cit : g.geog_cit;
  if (out.crs.name.empty() && out.crs.epsg) out.crs.name = "EPSG:" + std::to_string(out.crs.epsg);
  if (out.crs.name.empty() && out.crs.user_defined) out.crs.name = "user-defined GeoTIFF CRS";
  geotiff_vertical(g, out);
  LinearUnit hu = geotiff_unit(g.hunit);
  if (hu != LinearUnit::unknown) {
    out.h_known = true;
    out.crs.horizontal_units = hu;
  }
  LinearUnit vu = geotiff_unit(g.vunit);
  if (vu != LinearUnit::unknown) {
    out.v_known = true;
    out.crs.vertical_units = vu;
  }
  return out;
}

}  // namespace

LinearUnit unit_from_name(const std::string& name_in, double f) {
  std::string n = lower(name_in);
  if (n.find("us survey") != std::string::npos || n.find("us_survey") != std::string::npos ||
      n.find("ftus") != std::string::npos || n.find("foot_us") != std::string::npos ||
      n.find("us foot") != std::string::npos || (f > 0 && std::fabs(f - 1200.0 / 3937.0) < 1e-9))
    return LinearUnit::foot_us;
  if (n.find("foot") != std::string::npos || n.find("feet") != std::string::npos ||
      (f > 0 && std::fabs(f - 0.3048) < 1e-9))
    return LinearUnit::foot_international;
  if (n.find("metre") != std::string::npos || n.find("meter") != std::string::npos || (f > 0 && std::fabs(f - 1.0) < 1e-12))
    return LinearUnit::metre;
  return LinearUnit::unknown;
}

LinearUnit unit_of_epsg(int e) {
  // NAD83 and NAD83(HARN) state plane / state-wide systems defined in feet.
  // Not exhaustive: the GeoTIFF unit key and the WKT UNIT take precedence.
  static const std::map<int, LinearUnit> table = [] {
    std::map<int, LinearUnit> t;
    auto us = [&](int a, int b) { for (int k = a; k <= b; ++k) t[k] = LinearUnit::foot_us; };
    auto ft = [&](int a, int b) { for (int k = a; k <= b; ++k) t[k] = LinearUnit::foot_international; };
    us(2225, 2250);  // California, Colorado, Connecticut, Delaware, Florida, Georgia, Idaho, Indiana, Kentucky, Maryland, Massachusetts
    ft(2251, 2253);  // Michigan
    us(2254, 2255);  // Mississippi
    ft(2256, 2256);  // Montana
    us(2257, 2264);  // New Mexico, New York, North Carolina
    ft(2265, 2266);  // North Dakota
    us(2267, 2268);  // Oklahoma
    ft(2269, 2270);  // Oregon North/South
    us(2271, 2272);  // Pennsylvania
    ft(2273, 2273);  // South Carolina
    us(2274, 2279);  // Tennessee, Texas
    ft(2280, 2282);  // Utah
    us(2283, 2289);  // Virginia, Washington, Wisconsin
    ft(2913, 2914);  // NAD83(HARN) / Oregon North/South (ft)
    ft(2992, 2992);  // NAD83 / Oregon Lambert (ft)
    ft(2994, 2994);  // NAD83(HARN) / Oregon Lambert (ft)
    us(3734, 3735);  // Ohio North/South (ftUS)
    us(6420, 6421);  // NAD83(2011) / Arizona (ft) family (selection)
    ft(6557, 6557);  // NAD83(2011) / Oregon GIC Lambert (ft)
    return t;
  }();
  auto it = table.find(e);
  return it == table.end() ? LinearUnit::unknown : it->second;
}

bool is_ellipsoidal_height_code(int e) {
  // GeoTIFF 1.0 VertCS_*_ellipsoid codes, and common geographic 3D CRSs.
  if (e >= 5001 && e <= 5035) return true;
  static const int geog3d[] = {4979, 4937, 4959, 6319, 6934, 7912, 9755, 4327, 4329, 4967, 4965, 4969, 7843, 8999};
  return std::find(std::begin(geog3d), std::end(geog3d), e) != std::end(geog3d);
}

Crs crs_from_wkt(const std::string& wkt) {
  CrsParse p = parse_wkt(wkt);
  if (!p.h_known && p.crs.epsg) {
    LinearUnit u = unit_of_epsg(p.crs.epsg);
    if (u != LinearUnit::unknown) {
      p.crs.horizontal_units = u;
      p.h_known = true;
    }
  }
  if (!p.v_known) p.crs.vertical_units = p.crs.horizontal_units;
  return p.crs;
}

namespace {

struct CrsRecords {
  const LasVlr *wkt = nullptr, *keys = nullptr, *doubles = nullptr, *ascii = nullptr;
};

CrsRecords find_crs_records(const std::vector<LasVlr>& vlrs) {
  CrsRecords r;
  const LasVlr* wkt_other = nullptr;
  for (const auto& v : vlrs) {
    if (v.user_id == "LASF_Projection") {
      if (v.record_id == 2112 && !r.wkt) r.wkt = &v;
      if (v.record_id == 34735 && !r.keys) r.keys = &v;
      if (v.record_id == 34736 && !r.doubles) r.doubles = &v;
      if (v.record_id == 34737 && !r.ascii) r.ascii = &v;
    } else if (v.record_id == 2112 && !wkt_other) {
      wkt_other = &v;  // e.g. "liblas" copies
    }
  }
  if (!r.wkt) r.wkt = wkt_other;
  return r;
}

// Fills what `a` (the preferred record) left open from `b`.
void complete_from(Crs& c, bool& hk, bool& vk, const CrsParse& b) {
  if (c.name.empty()) c.name = b.crs.name;
  if (c.epsg == 0) c.epsg = b.crs.epsg;
  if (!hk && b.h_known) {
    c.horizontal_units = b.crs.horizontal_units;
    hk = true;
  }
  if (!vk && b.v_known) {
    c.vertical_units = b.crs.vertical_units;
    vk = true;
  }
  if (!c.has_vertical()) {
    c.vertical_name = b.crs.vertical_name;
    c.vertical_epsg = b.crs.vertical_epsg;
    c.ellipsoidal_heights = b.crs.ellipsoidal_heights;
  }
}

}  // namespace

Crs crs_from_vlrs(const std::vector<LasVlr>& vlrs, uint16_t global_encoding) {
  const CrsRecords rec = find_crs_records(vlrs);
  CrsParse w, g;
  bool have_w = false, have_g = false;
  if (rec.wkt) {
    std::string s(rec.wkt->data.begin(), rec.wkt->data.end());
    size_t z = s.find('\0');
    if (z != std::string::npos) s.resize(z);
    if (!s.empty()) {
      w = parse_wkt(s);
      have_w = true;
    }
  }
  if (rec.keys) {
    g = parse_geotiff(rec.keys->data, rec.ascii ? &rec.ascii->data : nullptr);
    have_g = true;
  }
  if (!have_w && !have_g) return Crs{};
  bool wkt_first = have_w && ((global_encoding & 16) || !have_g);
  CrsParse& a = wkt_first ? w : g;
  CrsParse& b = wkt_first ? g : w;
  bool have_b = wkt_first ? have_g : have_w;
  Crs c = a.crs;
  if (have_w) c.wkt = w.crs.wkt;
  if (have_g) {
    c.user_defined = c.epsg == 0 && g.crs.user_defined;
    c.geotiff_keys = rec.keys->data;
    if (rec.doubles) c.geotiff_doubles = rec.doubles->data;
    if (rec.ascii) c.geotiff_ascii = rec.ascii->data;
  }
  bool hk = a.h_known, vk = a.v_known;
  if (have_b) complete_from(c, hk, vk, b);
  if (!hk && c.epsg) {
    LinearUnit u = unit_of_epsg(c.epsg);
    if (u != LinearUnit::unknown) {
      c.horizontal_units = u;
      hk = true;
    }
  }
  if (!hk) c.horizontal_units = LinearUnit::metre;
  if (!vk) c.vertical_units = c.horizontal_units;
  return c;
}

std::vector<LasVlr> geotiff_vlrs(const Crs& crs) {
  std::vector<LasVlr> out;
  if (crs.geotiff_keys.empty()) return out;
  auto rec = [&](uint16_t id, const std::vector<uint8_t>& data, const char* what) {
    if (data.empty()) return;
    LasVlr v;
    v.user_id = "LASF_Projection";
    v.record_id = id;
    v.description = what;
    v.data = data;
    out.push_back(std::move(v));
  };
  rec(34735, crs.geotiff_keys, "GeoKeyDirectoryTag");
  rec(34736, crs.geotiff_doubles, "GeoDoubleParamsTag");
  rec(34737, crs.geotiff_ascii, "GeoAsciiParamsTag");
  return out;
}

void require_metric_crs(const Crs& crs, const std::string& path, const std::string& tool) {
  if (!crs.geographic) return;
  throw Error(path, "the CRS " + describe(crs) + " is geographic (longitude/latitude degrees) and " + tool +
                        " works in metres; reproject the file to a projected CRS first (e.g. its UTM zone)");
}

}  // namespace terraseg::las
