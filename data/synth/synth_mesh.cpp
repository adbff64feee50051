#include "data/synth/synth_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "data/core/error.hpp"
#include "data/geom/neighbors.hpp"
#include "data/mesh/mesh_gltf_write.hpp"

namespace fs = std::filesystem;

namespace terraseg {

namespace {

enum Group { kGround = 0, kBuilding = 1, kTree = 2, kVehicle = 3 };
const char* const kGroupNames[4] = {"ground", "building", "tree", "vehicle"};
constexpr double kCarHeight = 1.5, kSunAzimuth = 225.0, kSunElevation = 35.0, kStepHeight = 2.0;

int32_t label_code(int group, bool sum) {
  static const int32_t asprs[4] = {2, 6, 5, 64}, sum_codes[4] = {1, 3, 2, 5};
  return sum ? sum_codes[group] : asprs[group];
}

// Deterministic uniform in [0, 1) per (a, b, salt).
double unit_hash(int64_t a, int64_t b, uint64_t salt) {
  const uint64_t h = detail::mix64(uint64_t(a) * 0x9e3779b97f4a7c15ULL ^ detail::mix64(uint64_t(b) + salt));
  return double(h >> 11) * (1.0 / 9007199254740992.0);
}
// Deterministic standard normal per (a, b, salt) (Box-Muller).
double normal_hash(int64_t a, int64_t b, uint64_t salt) {
  const double u1 = std::max(1e-12, unit_hash(a, b, salt)), u2 = unit_hash(a, b, salt + 1);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

struct Car {
  double cx, cy, hx, hy;
  Eigen::Vector4f rgba;
};

// Cars in 6 m x 3 m road slots, oriented along the road they sit in.
std::vector<Car> place_cars(const SynthScene& s) {
  const SynthConfig& c = s.config();
  std::vector<Car> cars;
  if (c.mesh_car_fraction <= 0) return cars;
  static const float palette[6][3] = {{0.9f, 0.9f, 0.9f}, {0.1f, 0.1f, 0.12f}, {0.5f, 0.5f, 0.52f},
                                      {0.65f, 0.1f, 0.1f}, {0.15f, 0.25f, 0.55f}, {0.75f, 0.75f, 0.78f}};
  const uint64_t salt = uint64_t(c.seed) * 0x51ed27ULL;
  for (int i = 0; i * 6.0 < c.size_m; ++i)
    for (int j = 0; j * 3.0 < c.size_m; ++j) {
      if (unit_hash(i, j, salt) >= c.mesh_car_fraction) continue;
      const double x = (i + 0.5) * 6.0, y = (j + 0.5) * 3.0;
      // along x when the slot's ends lie in a road, else along y (the slot turned)
      const bool along_x = s.road_distance(x - 2.6, y) < -0.5 && s.road_distance(x + 2.6, y) < -0.5;
      const bool along_y = s.road_distance(x, y - 2.6) < -0.5 && s.road_distance(x, y + 2.6) < -0.5;
      if (!along_x && !along_y) continue;
      const float* p = palette[int(unit_hash(i, j, salt + 7) * 6) % 6];
      cars.push_back({x, y, along_x ? 2.2 : 0.9, along_x ? 0.9 : 2.2, Eigen::Vector4f(p[0], p[1], p[2], 1.0f)});
    }
  return cars;
}

// Height of the car roof above the road at (x, y), 0 off cars; soft edges when blurred.
double car_height(const std::vector<Car>& cars, double x, double y, double blur, const Car** which) {
  for (const Car& k : cars) {
    const double inside = std::min(k.hx - std::fabs(x - k.cx), k.hy - std::fabs(y - k.cy));
    if (inside < -blur / 2) continue;
    if (which) *which = &k;
    if (blur <= 0) return inside >= 0 ? kCarHeight : 0.0;
    return kCarHeight * std::clamp((inside + blur / 2) / blur, 0.0, 1.0);
  }
  return 0.0;
}

struct Grid {
  int n = 2;  // vertices per side
  double h = 1;
  double coord(int i, double W) const { return std::min(W, i * h); }
};

// The grid's vertices: style surface, cars, photogrammetric noise; colours from the top.
Mesh surface_grid(const SynthScene& s, const std::vector<Car>& cars, const Grid& g) {
  const SynthConfig& c = s.config();
  const double sigma = c.aircraft() ? c.noise_aircraft : c.noise_uav, blur = c.aircraft() ? c.blur_aircraft : 0.0;
  Mesh m;
  m.origin = Eigen::Vector3d(c.origin_x, c.origin_y, c.origin_z);
  m.vertices.resize(size_t(g.n) * g.n);
  m.colors.resize(m.vertices.size());
#pragma omp parallel for schedule(dynamic, 4)
  for (int j = 0; j < g.n; ++j)
    for (int i = 0; i < g.n; ++i) {
      const double x = g.coord(i, c.size_m), y = g.coord(j, c.size_m);
      const SynthSurface top = s.top(x, y);
      double z = s.surface_z(x, y);
      Eigen::Vector4f rgba(top.rgb[0] / 255.0f, top.rgb[1] / 255.0f, top.rgb[2] / 255.0f, 1.0f);
      const Car* car = nullptr;
      if (top.asprs == 2) {
        const double hc = car_height(cars, x, y, blur, &car);
        if (hc > 0) z += hc, rgba = car->rgba;
      }
      z += normal_hash(i, j, uint64_t(c.seed) * 31 + 5) * sigma;
      const size_t v = size_t(j) * g.n + i;
      m.vertices[v] = Eigen::Vector3f(float(x), float(y), float(z));
      m.colors[v] = rgba;
    }
  for (int j = 0; j + 1 < g.n; ++j)
    for (int i = 0; i + 1 < g.n; ++i) {
      const uint32_t a = uint32_t(j * g.n + i), b = a + 1, cc = a + uint32_t(g.n), d = cc + 1;
      m.faces.push_back({a, b, d});
      m.faces.push_back({a, d, cc});
    }
  return m;
}

// Darkens (and blues) the vertices whose view of the sun the grid surface blocks.
void cast_shadows(Mesh& m, const Grid& g) {
  const double az = kSunAzimuth * M_PI / 180, slope = std::tan(kSunElevation * M_PI / 180);
  const double dx = std::sin(az), dy = std::cos(az);  // towards the sun (azimuth from north)
  const Eigen::Vector4f shade(0.5f, 0.55f, 0.68f, 1.0f);
  std::vector<char> dark(m.vertices.size(), 0);
#pragma omp parallel for schedule(dynamic, 4)
  for (int j = 0; j < g.n; ++j)
    for (int i = 0; i < g.n; ++i) {
      const float z0 = m.vertices[size_t(j) * g.n + i].z();
      for (double t = g.h; t <= 40.0; t += g.h) {
        const int ii = int(std::lround(i + dx * t / g.h)), jj = int(std::lround(j + dy * t / g.h));
        if (ii < 0 || jj < 0 || ii >= g.n || jj >= g.n) break;
        if (m.vertices[size_t(jj) * g.n + ii].z() > z0 + t * slope + 0.3) {
          dark[size_t(j) * g.n + i] = 1;
          break;
        }
      }
    }
  for (size_t v = 0; v < dark.size(); ++v)
    if (dark[v]) m.colors[v] = m.colors[v].cwiseProduct(shade);
}

// The group a face shows. Steep faces (> kStepHeight of rise: the drape of a wall or a crown's
// skirt down to the ground) belong to what stands up there, the top under their highest corner, as
// an annotator labels a facade building; the others the top at their grid cell's centre. (The
// centre alone made a wall "ground" or "building" by where the edge falls inside its cell, which the
// mesh, the same vertices and colours either way, cannot show.)
int group_of_face(const SynthScene& s, const std::vector<Car>& cars, const Grid& g, const Mesh& m, size_t f, int i,
               int j) {
  const double W = s.config().size_m;
  const auto& t = m.faces[f];
  const Eigen::Vector3f &p0 = m.vertices[t[0]], &p1 = m.vertices[t[1]], &p2 = m.vertices[t[2]];
  const float lo = std::min({p0.z(), p1.z(), p2.z()});
  const Eigen::Vector3f& top = p0.z() >= p1.z() && p0.z() >= p2.z() ? p0 : (p1.z() >= p2.z() ? p1 : p2);
  const bool steep = top.z() - lo > kStepHeight;
  const double x = steep ? double(top.x()) : std::min(W, (i + 0.5) * g.h);
  const double y = steep ? double(top.y()) : std::min(W, (j + 0.5) * g.h);
  const uint8_t cls = s.top(x, y).asprs;
  const int grp = cls == 6 ? kBuilding : (cls == 5 ? kTree : kGround);
  return grp == kGround && car_height(cars, x, y, 0.0, nullptr) > 0 ? kVehicle : grp;
}

// Groups, the "label" property (group_of_face) and face colours (the mean of their corners).
void label_faces(const SynthScene& s, const std::vector<Car>& cars, const Grid& g, Mesh& m) {
  const bool sum = s.config().mesh_labels == "sum";
  m.groups.assign(kGroupNames, kGroupNames + 4);
  m.face_group.resize(m.faces.size());
  FaceProperty label{"label", std::vector<int32_t>(m.faces.size())};
  for (int j = 0; j + 1 < g.n; ++j)
    for (int i = 0; i + 1 < g.n; ++i) {
      const size_t f = (size_t(j) * (g.n - 1) + i) * 2;
      for (size_t k = f; k < f + 2; ++k) {
        m.face_group[k] = group_of_face(s, cars, g, m, k, i, j);
        label.values[k] = label_code(m.face_group[k], sum);
      }
    }
  m.face_properties = {label};
  m.face_colors.resize(m.faces.size());
  for (size_t f = 0; f < m.faces.size(); ++f) {
    const auto& t = m.faces[f];
    m.face_colors[f] = (m.colors[t[0]] + m.colors[t[1]] + m.colors[t[2]]) / 3.0f;
  }
}

// Leaves out a fraction of the steep faces (what photogrammetry misses on facades and under eaves).
Mesh punch_holes(const Mesh& m, double fraction, uint64_t seed) {
  std::vector<size_t> keep;
  keep.reserve(m.faces.size());
  for (size_t f = 0; f < m.faces.size(); ++f) {
    const auto& t = m.faces[f];
    const float z0 = m.vertices[t[0]].z(), z1 = m.vertices[t[1]].z(), z2 = m.vertices[t[2]].z();
    const float rise = std::max({z0, z1, z2}) - std::min({z0, z1, z2});
    if (rise > kStepHeight && unit_hash(int64_t(f), 0, seed * 131 + 3) < fraction) continue;
    keep.push_back(f);
  }
  return m.subset_faces(keep);
}

}  // namespace

Mesh synth_surface_mesh(const SynthScene& s) {
  const SynthConfig& c = s.config();
  Grid g;
  g.h = c.mesh_cell;
  g.n = std::max(2, int(std::ceil(c.size_m / g.h)) + 1);
  const std::vector<Car> cars = place_cars(s);
  Mesh m = surface_grid(s, cars, g);
  if (c.mesh_shadows) cast_shadows(m, g);
  label_faces(s, cars, g, m);
  if (c.mesh_hole_fraction > 0) m = punch_holes(m, c.mesh_hole_fraction, uint64_t(c.seed));
  if (c.lambert93) m.crs = s.prototype().crs;
  m.validate("synthetic mesh");
  return m;
}

void write_synth_mesh(const SynthScene& scene, const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return char(std::tolower(ch)); });
  if (ext != ".obj" && ext != ".ply" && ext != ".glb" && ext != ".gltf")
    throw Error(path, "mesh output must be .obj, .ply, .glb or .gltf");
  const Mesh m = synth_surface_mesh(scene);
  if (ext == ".obj") {
    ObjWriteOptions o;
    o.face_group = &m.face_group;
    o.group_names = m.groups;
    write_mesh_obj(m, path, o);
  } else if (ext == ".ply") {
    write_mesh_ply(m, path, m.face_properties);
  } else {
    write_mesh_gltf(m, path);
  }
}

}  // namespace terraseg
