#include "data/mesh/mesh_sample.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numeric>

#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "data/geom/neighbors.hpp"

namespace terraseg {

MeshReadOptions MeshSampleConfig::read_options() const {
  MeshReadOptions o;
  o.gltf_y_up_to_z_up = gltf_y_up_to_z_up;
  o.tileset_max_geometric_error = tileset_max_geometric_error;
  o.tileset_frame = tileset_frame;
  o.require_textures = require_textures;
  return o;
}

namespace {

// splitmix64 stream: small, fast, and seedable per face.
struct Rng {
  uint64_t s;
  explicit Rng(uint64_t seed) : s(seed) {}
  uint64_t next() {
    uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
};
uint64_t face_seed(uint64_t seed, uint64_t stream, uint64_t f) {
  return detail::mix64(seed * 0x9e3779b97f4a7c15ULL ^ detail::mix64(stream + 0x1234567ULL) ^ (f * 0xd1b54a32d192ed03ULL));
}

struct Sample {
  uint32_t face;
  float b0, b1, b2;
};

// Systematic area-weighted allocation + uniform points per triangle.
std::vector<Sample> uniform_samples(const Mesh& mesh, double density, uint64_t seed, uint64_t stream,
                                    uint64_t max_points, const std::string& name) {
  const size_t nf = mesh.faces.size();
  std::vector<double> area(nf);
#pragma omp parallel for schedule(static)
  for (long long f = 0; f < (long long)nf; ++f) area[f] = mesh.face_area(size_t(f));
  const double total = std::accumulate(area.begin(), area.end(), 0.0);
  if (!(total > 0)) throw Error(name, "mesh has zero surface area");
  const double expected = total * density;
  if (expected > double(max_points))
    throw Error(name, "sampling " + std::to_string(uint64_t(expected)) + " points exceeds max_points " +
                          std::to_string(max_points) + " (check density and mesh units)");
  Rng r0(face_seed(seed, stream, ~0ULL));
  const double u0 = r0.uniform();
  std::vector<uint64_t> first(nf + 1, 0);
  double cum = 0;
  uint64_t prev = uint64_t(std::floor(u0));
  for (size_t f = 0; f < nf; ++f) {
    cum += area[f] * density;
    uint64_t c = uint64_t(std::floor(cum + u0));
    first[f + 1] = first[f] + (c - prev);
    prev = c;
  }
  std::vector<Sample> out(first[nf]);
#pragma omp parallel for schedule(dynamic, 4096)
  for (long long f = 0; f < (long long)nf; ++f) {
    const uint64_t n = first[f + 1] - first[f];
    if (!n) continue;
    Rng rng(face_seed(seed, stream, uint64_t(f)));
    for (uint64_t k = 0; k < n; ++k) {
      double r1 = std::sqrt(rng.uniform()), r2 = rng.uniform();
      out[first[f] + k] = {uint32_t(f), float(1 - r1), float(r1 * (1 - r2)), float(r1 * r2)};
    }
  }
  return out;
}

Eigen::Vector3f position(const Mesh& m, const Sample& s) {
  const auto& t = m.faces[s.face];
  return m.vertices[t[0]] * s.b0 + m.vertices[t[1]] * s.b1 + m.vertices[t[2]] * s.b2;
}

// Weighted sample elimination (Yuksel 2015) down to `target` points.
std::vector<Sample> eliminate(const Mesh& mesh, std::vector<Sample> cand, size_t target, double area) {
  if (cand.size() <= target) return cand;
  std::vector<Eigen::Vector3f> pts(cand.size());
  for (size_t i = 0; i < cand.size(); ++i) pts[i] = position(mesh, cand[i]);
  const double rmax = std::sqrt(area / (2.0 * std::sqrt(3.0) * double(target)));
  const float R = float(2 * rmax);
  NeighborSearch ns(pts, false, SearchBackend::voxel_hash, R);
  auto weight = [&](float d2) {
    float d = std::sqrt(d2);
    float w = 1.0f - d / R;
    return w > 0 ? std::pow(w, 8.0f) : 0.0f;
  };
  std::vector<float> w(pts.size(), 0.0f);
#pragma omp parallel for schedule(dynamic, 1024)
  for (long long i = 0; i < (long long)pts.size(); ++i) {
    float s = 0;
    ns.for_each_in_radius(pts[i], R, [&](uint32_t j, float d2, const Eigen::Vector3f&) {
      if (j != uint32_t(i)) s += weight(d2);
    });
    w[i] = s;
  }
  // indexed max-heap (ties broken by index for determinism)
  std::vector<uint32_t> heap(pts.size()), pos(pts.size());
  std::iota(heap.begin(), heap.end(), 0u);
  auto less = [&](uint32_t a, uint32_t b) { return w[a] < w[b] || (w[a] == w[b] && a > b); };
  auto sift_down = [&](size_t i, size_t n) {
    while (true) {
      size_t l = 2 * i + 1, r = l + 1, m = i;
      if (l < n && less(heap[m], heap[l])) m = l;
      if (r < n && less(heap[m], heap[r])) m = r;
      if (m == i) return;
      std::swap(heap[i], heap[m]);
      pos[heap[i]] = uint32_t(i);
      pos[heap[m]] = uint32_t(m);
      i = m;
    }
  };
  size_t n = heap.size();
  for (size_t i = n / 2; i-- > 0;) sift_down(i, n);
  for (size_t i = 0; i < n; ++i) pos[heap[i]] = uint32_t(i);
  std::vector<char> removed(pts.size(), 0);
  while (n > target) {
    uint32_t top = heap[0];
    removed[top] = 1;
    --n;
    heap[0] = heap[n];
    pos[heap[0]] = 0;
    sift_down(0, n);
    ns.for_each_in_radius(pts[top], R, [&](uint32_t j, float d2, const Eigen::Vector3f&) {
      if (j == top || removed[j]) return;
      w[j] -= weight(d2);
      // weight decreased: move down
      sift_down(pos[j], n);
    });
  }
  std::vector<Sample> out;
  out.reserve(target);
  for (size_t i = 0; i < cand.size(); ++i)
    if (!removed[i]) out.push_back(cand[i]);
  return out;
}

}  // namespace

bool mesh_color_at(const Mesh& m, size_t f, float b0, float b1, float b2, const std::string& source,
                   Eigen::Vector4f& rgba) {
  const auto& t = m.faces[f];
  const int mi = m.face_material.empty() ? -1 : m.face_material[f];
  const Material* mat = mi >= 0 ? &m.materials[size_t(mi)] : nullptr;
  const bool has_tex = mat && mat->texture >= 0 && !m.uvs.empty() && !m.textures[size_t(mat->texture)].empty();
  const bool auto_ = source == "auto";
  auto vertex = [&]() -> Eigen::Vector4f { return m.colors[t[0]] * b0 + m.colors[t[1]] * b1 + m.colors[t[2]] * b2; };
  if ((auto_ || source == "texture") && has_tex) {
    Eigen::Vector2f uv = m.uvs[t[0]] * b0 + m.uvs[t[1]] * b1 + m.uvs[t[2]] * b2;
    rgba = m.textures[size_t(mat->texture)].sample_bilinear(uv.x(), uv.y()).cwiseProduct(mat->base_color);
    if (!m.colors.empty()) rgba = rgba.cwiseProduct(vertex());  // glTF: factor * texture * COLOR_0
    return true;
  }
  if ((auto_ || source == "vertex") && !m.colors.empty()) {
    rgba = vertex();
    if (mat && auto_) rgba = rgba.cwiseProduct(mat->base_color);
    return true;
  }
  if ((auto_ || source == "face") && !m.face_colors.empty()) {
    rgba = m.face_colors[f];
    return true;
  }
  if ((auto_ || source == "material") && mat) {
    rgba = mat->base_color;
    return true;
  }
  return false;
}

PointCloud sample_mesh(const Mesh& mesh, const MeshSampleConfig& cfg, const std::string& name) {
  mesh.validate(name);
  if (mesh.faces.empty()) throw Error(name, "mesh has no triangles");
  std::vector<Sample> samples;
  if (cfg.method == "poisson") {
    const double area = mesh.total_area();
    const double expected = area * cfg.density;
    const size_t target = size_t(std::llround(expected));
    if (double(target) * cfg.poisson_oversample > double(cfg.max_points))
      throw Error(name, "poisson sampling needs " + std::to_string(uint64_t(expected * cfg.poisson_oversample)) +
                            " candidates, more than max_points (check density and mesh units)");
    auto cand = uniform_samples(mesh, cfg.density * cfg.poisson_oversample, cfg.seed, 2, cfg.max_points, name);
    samples = eliminate(mesh, std::move(cand), target, area);
  } else {
    samples = uniform_samples(mesh, cfg.density, cfg.seed, 1, cfg.max_points, name);
  }
  if (samples.empty()) throw Error(name, "sampling produced no points (density too low for the mesh area)");

  // Which colour column: present when the chosen source exists for the mesh.
  bool any_color = false;
  if (cfg.color != "none") {
    for (size_t f = 0; f < mesh.faces.size() && !any_color; ++f) {
      Eigen::Vector4f c;
      any_color = mesh_color_at(mesh, f, 1.f / 3, 1.f / 3, 1.f / 3, cfg.color, c);
    }
    if (!any_color && cfg.color != "auto")
      throw Error(name, "color source '" + cfg.color + "' requested but the mesh has none");
  }

  const std::vector<int32_t> codes = face_label_codes(mesh, cfg.labels, name);
  PointCloud pc;
  pc.origin = mesh.origin;
  pc.crs = mesh.crs;
  const size_t n = samples.size();
  pc.xyz.resize(n);
  if (any_color) pc.rgb.resize(n);
  if (!codes.empty()) pc.classification.resize(n);
  if (cfg.normals) {
    pc.add_extra("normal_x", 9, "face normal x");
    pc.add_extra("normal_y", 9, "face normal y");
    pc.add_extra("normal_z", 9, "face normal z");
  }
  if (cfg.face_index) pc.add_extra("face_index", 5, "index of the mesh face the point lies on");
  // pointers taken after every add_extra (the vector may have grown)
  ExtraDim *nx = pc.find_extra("normal_x"), *ny = pc.find_extra("normal_y"), *nz = pc.find_extra("normal_z"),
           *fi = pc.find_extra("face_index");
#pragma omp parallel for schedule(static)
  for (long long i = 0; i < (long long)n; ++i) {
    const Sample& s = samples[i];
    pc.xyz[i] = position(mesh, s);
    if (any_color) {
      Eigen::Vector4f c(0, 0, 0, 1);
      mesh_color_at(mesh, s.face, s.b0, s.b1, s.b2, cfg.color, c);
      for (int k = 0; k < 3; ++k)
        pc.rgb[i][k] = uint16_t(std::lround(std::clamp(c[k], 0.0f, 1.0f) * 255.0f) * 257);
    }
    if (nx) {
      Eigen::Vector3f nrm = mesh.face_normal(s.face);
      nx->values[i] = nrm.x();
      ny->values[i] = nrm.y();
      nz->values[i] = nrm.z();
    }
    if (fi) fi->values[i] = double(s.face);
    if (!codes.empty()) pc.classification[i] = uint8_t(codes[s.face]);
  }
  pc.validate(name);
  return pc;
}

PointCloud sample_mesh_file(const std::string& path, const MeshSampleConfig& cfg) {
  Mesh m = read_mesh(path, cfg.read_options());
  PointCloud pc = sample_mesh(m, cfg, path);
  log::info(path + ": sampled " + std::to_string(pc.size()) + " points from " + std::to_string(m.faces.size()) +
            " faces (" + cfg.method + ", " + std::to_string(cfg.density) + " pts/m2)");
  return pc;
}

namespace {
std::mutex g_defaults_mutex;
MeshSampleConfig& defaults_storage() {
  static MeshSampleConfig c;
  return c;
}

class MeshPointReader : public PointReader {
 public:
  MeshPointReader(const std::string& path, const MeshSampleConfig& cfg) : cloud_(sample_mesh_file(path, cfg)) {
    header_.format = FileFormat::unknown;
    switch (detect_mesh_format(path)) {
      case MeshFormat::obj: header_.format = FileFormat::obj; break;
      case MeshFormat::ply: header_.format = FileFormat::ply; break;
      case MeshFormat::gltf: header_.format = FileFormat::gltf; break;
      case MeshFormat::glb: header_.format = FileFormat::glb; break;
      case MeshFormat::b3dm: header_.format = FileFormat::b3dm; break;
      case MeshFormat::tileset: header_.format = FileFormat::tileset; break;
      default: break;
    }
    header_.point_count = cloud_.size();
    header_.version = "mesh sampled at " + std::to_string(cfg.density) + " pts/m2 (" + cfg.method + ")";
    cloud_.bounds(header_.min, header_.max);
    header_.bounds_valid = true;
    header_.crs = cloud_.crs;
    header_.has_rgb = cloud_.has_rgb();
    for (const auto& e : cloud_.extra) header_.extra_names.push_back(e.name);
    header_.prototype = cloud_.empty_like();
  }
  const CloudHeader& header() const override { return header_; }
  size_t read(PointCloud& chunk, size_t max_points) override {
    const size_t n = std::min(max_points, cloud_.size() - next_);
    std::vector<size_t> idx(n);
    std::iota(idx.begin(), idx.end(), next_);
    chunk = cloud_.subset(idx);
    next_ += n;
    return n;
  }
  void rewind() override { next_ = 0; }

 private:
  PointCloud cloud_;
  CloudHeader header_;
  size_t next_ = 0;
};
}  // namespace

const MeshSampleConfig& mesh_sample_defaults() {
  std::lock_guard<std::mutex> l(g_defaults_mutex);
  return defaults_storage();
}

void set_mesh_sample_defaults(const MeshSampleConfig& cfg) {
  config::validate(cfg, "mesh sampling options");
  std::lock_guard<std::mutex> l(g_defaults_mutex);
  defaults_storage() = cfg;
}

std::unique_ptr<PointReader> open_mesh_reader(const std::string& path, const MeshSampleConfig& cfg) {
  return std::make_unique<MeshPointReader>(path, cfg);
}

void enable_mesh_inputs() {
  MeshInputHandlers h;
  h.open = [](const std::string& path) { return open_mesh_reader(path, mesh_sample_defaults()); };
  h.read = [](const std::string& path) { return sample_mesh_file(path, mesh_sample_defaults()); };
  h.load_config = [](const std::string& yaml) { set_mesh_sample_defaults(config::load<MeshSampleConfig>(yaml)); };
  set_mesh_input_handlers(h);
}

}  // namespace terraseg
