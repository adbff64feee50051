// Helpers shared by the I/O tests (test_las_io, test_ply_io, test_io_roundtrip, test_info).
#pragma once
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "data/core/error.hpp"
#include "data/io/io.hpp"

namespace terraseg::test {

inline std::string slurp_file(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}
inline void spit_file(const std::string& p, const std::string& data) {
  std::ofstream f(p, std::ios::binary);
  f.write(data.data(), static_cast<std::streamsize>(data.size()));
}
template <class T>
void patch(std::string& s, size_t off, T v) {
  std::memcpy(&s[off], &v, sizeof(T));
}
template <class T>
T peek(const std::string& s, size_t off) {
  T v;
  std::memcpy(&v, &s[off], sizeof(T));
  return v;
}

// A synthetic cloud near Lambert-93 coordinates, all LAS columns present.
inline PointCloud make_cloud(size_t n, uint32_t seed, bool rgb = true, bool nir = false, bool gps = true) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-500.f, 500.f), h(0.f, 60.f);
  PointCloud c;
  c.origin = {770500.0, 6277550.0, 40.0};
  c.resize(n);
  c.intensity.resize(n);
  c.classification.resize(n);
  c.return_number.resize(n);
  c.number_of_returns.resize(n);
  c.flags.resize(n);
  c.user_data.resize(n);
  c.scan_angle.resize(n);
  c.point_source_id.resize(n);
  if (gps) c.gps_time.resize(n);
  if (rgb) c.rgb.resize(n);
  if (nir) c.nir.resize(n);
  const uint8_t classes[] = {1, 2, 3, 4, 5, 6, 9, 17, 64, 65};
  for (size_t i = 0; i < n; ++i) {
    c.xyz[i] = {u(rng), u(rng), h(rng)};
    c.intensity[i] = static_cast<uint16_t>(rng());
    c.classification[i] = classes[rng() % 10];
    c.number_of_returns[i] = static_cast<uint8_t>(1 + rng() % 5);
    c.return_number[i] = static_cast<uint8_t>(1 + rng() % c.number_of_returns[i]);
    c.flags[i] = static_cast<uint8_t>(rng());
    c.user_data[i] = static_cast<uint8_t>(rng());
    c.scan_angle[i] = static_cast<int16_t>(static_cast<int>(rng() % 30001) - 15000);
    c.point_source_id[i] = static_cast<uint16_t>(rng());
    if (gps) c.gps_time[i] = 3e8 + i * 1e-5;
    if (rgb) c.rgb[i] = {static_cast<uint16_t>(rng()), static_cast<uint16_t>(rng()), static_cast<uint16_t>(rng())};
    if (nir) c.nir[i] = static_cast<uint16_t>(rng());
  }
  return c;
}

// Integer grid coordinates of point i under scale/offset.
inline std::array<int64_t, 3> grid(const PointCloud& c, size_t i, const Eigen::Vector3d& scale,
                                   const Eigen::Vector3d& offset) {
  std::array<int64_t, 3> g;
  for (int a = 0; a < 3; ++a)
    g[a] = std::llround((c.origin[a] - offset[a]) / scale[a] + static_cast<double>(c.xyz[i][a]) / scale[a]);
  return g;
}

// Message of the terraseg::Error thrown by f ("" when nothing was thrown).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace terraseg::test
