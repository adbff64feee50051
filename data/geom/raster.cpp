#include "data/geom/raster.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace terraseg::raster {

namespace {

// One separable pass: along a row (step 1, length cols) or along a column
// (step cols, length rows). `line(a)` is the index of the first cell of line a.
template <class T>
void pass(const std::vector<T>& in, std::vector<T>& out, int lines, int len, size_t line_step, size_t step,
          int radius, Extreme op, const T* skip) {
  const T none = op == Extreme::min ? std::numeric_limits<T>::infinity() : -std::numeric_limits<T>::infinity();
  for (int a = 0; a < lines; ++a) {
    const size_t base = size_t(a) * line_step;
    for (int b = 0; b < len; ++b) {
      T best = none;
      const int lo = std::max(0, b - radius), hi = std::min(len - 1, b + radius);
      for (int c = lo; c <= hi; ++c) {
        const T v = in[base + size_t(c) * step];
        if (skip && v == *skip) continue;
        best = op == Extreme::min ? std::min(best, v) : std::max(best, v);
      }
      out[base + size_t(b) * step] = best;
    }
  }
}

}  // namespace

template <class T>
void window_extreme(std::vector<T>& grid, int cols, int rows, int radius, Extreme op, const T* skip) {
  if (radius <= 0 && !skip) return;
  std::vector<T> tmp(grid.size());
  pass(grid, tmp, rows, cols, size_t(cols), 1, radius, op, skip);  // along each row
  pass(tmp, grid, cols, rows, 1, size_t(cols), radius, op, skip);  // along each column
}

template <class T>
void opening(std::vector<T>& grid, int cols, int rows, int radius, const T* skip) {
  std::vector<bool> empty;
  if (skip) {
    empty.resize(grid.size());
    for (size_t k = 0; k < grid.size(); ++k) empty[k] = grid[k] == *skip;
  }
  window_extreme(grid, cols, rows, radius, Extreme::min, skip);
  if (skip)
    for (size_t k = 0; k < grid.size(); ++k)
      if (empty[k]) grid[k] = *skip;
  window_extreme(grid, cols, rows, radius, Extreme::max, skip);
}

namespace {
// One offset of a cone-shaped structuring element and its height cost.
template <class T>
struct ConeTap {
  int dr, dc;
  T cost;
};

// One cone-element pass over the round window: min of (v + cost) or max of (v - cost).
template <class T>
void cone_pass(const std::vector<T>& in, std::vector<T>& out, int cols, int rows, const std::vector<ConeTap<T>>& taps,
               Extreme op, const T* skip) {
  const T none = op == Extreme::min ? std::numeric_limits<T>::infinity() : -std::numeric_limits<T>::infinity();
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      T best = none;
      for (const ConeTap<T>& t : taps) {
        const int rr = r + t.dr, cc = c + t.dc;
        if (rr < 0 || rr >= rows || cc < 0 || cc >= cols) continue;
        const T v = in[size_t(rr) * size_t(cols) + size_t(cc)];
        if (skip && v == *skip) continue;
        best = op == Extreme::min ? std::min(best, T(v + t.cost)) : std::max(best, T(v - t.cost));
      }
      out[size_t(r) * size_t(cols) + size_t(c)] = best;
    }
}
}  // namespace

template <class T>
void opening_sloped(std::vector<T>& grid, int cols, int rows, int radius, double cell, double slope,
                    const T* skip) {
  std::vector<ConeTap<T>> taps;
  for (int dr = -radius; dr <= radius; ++dr)
    for (int dc = -radius; dc <= radius; ++dc)
      if (dr * dr + dc * dc <= radius * radius)
        taps.push_back({dr, dc, T(slope * cell * std::sqrt(double(dr * dr + dc * dc)))});
  std::vector<T> eroded(grid.size());
  cone_pass(grid, eroded, cols, rows, taps, Extreme::min, skip);
  if (skip)
    for (size_t k = 0; k < grid.size(); ++k)
      if (grid[k] == *skip) eroded[k] = *skip;
  cone_pass(eroded, grid, cols, rows, taps, Extreme::max, skip);
}

template void opening_sloped<float>(std::vector<float>&, int, int, int, double, double, const float*);
template void opening_sloped<double>(std::vector<double>&, int, int, int, double, double, const double*);
template void window_extreme<float>(std::vector<float>&, int, int, int, Extreme, const float*);
template void window_extreme<double>(std::vector<double>&, int, int, int, Extreme, const double*);
template void opening<float>(std::vector<float>&, int, int, int, const float*);
template void opening<double>(std::vector<double>&, int, int, int, const double*);

}  // namespace terraseg::raster
