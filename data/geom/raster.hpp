// Square-window min/max filters and the grey-scale opening of a 2D raster.
// The one such helper: used by the voxelizer's DTM (data/tiles), the PMF
// ground filter (data/label) and the floating-ground step
// (infer/ground_components).
//
// A raster is one value per cell, row-major: cell (row, col) is at
// index row * cols + col. Windows are (2 radius + 1)^2 squares clipped at the
// border; min and max are exact, so the separable rows-then-columns passes
// give the same values as a direct square window.
#pragma once

#include <vector>

namespace terraseg::raster {

enum class Extreme { min, max };

// Each cell becomes the min (or max) of its window. Cells equal to *skip
// (when given) are left out of every window; a window with no cell left gives
// +infinity for min and -infinity for max.
template <class T>
void window_extreme(std::vector<T>& grid, int cols, int rows, int radius, Extreme op, const T* skip = nullptr);

// Opening: window min, then window max. With `skip`, the opening is over the
// occupied cells only: skipped cells are left out of both passes and are
// skipped again (reset to *skip) before the max.
template <class T>
void opening(std::vector<T>& grid, int cols, int rows, int radius, const T* skip = nullptr);

}  // namespace terraseg::raster
