#include "data/geom/raster.hpp"

#include <algorithm>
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

template void window_extreme<float>(std::vector<float>&, int, int, int, Extreme, const float*);
template void window_extreme<double>(std::vector<double>&, int, int, int, Extreme, const double*);
template void opening<float>(std::vector<float>&, int, int, int, const float*);
template void opening<double>(std::vector<double>&, int, int, int, const double*);

}  // namespace terraseg::raster
