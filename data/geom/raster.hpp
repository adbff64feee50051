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

// Opening with a cone-shaped structuring element of `slope` (height per metre;
// cells `cell` metres apart, distances Euclidean, round window of `radius`
// cells): min of (v + slope * d), then max of (that - slope * d). A surface
// whose slope is at most `slope` is left unchanged, at the raster's border
// too, while a raised block narrower than the window is cut down to about
// slope * its half-width above its surroundings. slope = 0 is the flat
// opening over the same round window. `skip` as in opening().
template <class T>
void opening_sloped(std::vector<T>& grid, int cols, int rows, int radius, double cell, double slope,
                    const T* skip = nullptr);

}  // namespace terraseg::raster
