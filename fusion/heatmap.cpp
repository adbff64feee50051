#include "fusion/heatmap.hpp"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"

namespace terraseg::fusion {

namespace {
void colour(double v, double scale, uint8_t rgb[3]) {
  double t = std::clamp(v / scale, -1.0, 1.0);
  // white at 0, red for positive, blue for negative
  double a = std::abs(t);
  if (t >= 0) {
    rgb[0] = 255;
    rgb[1] = uint8_t(255 * (1 - a));
    rgb[2] = uint8_t(255 * (1 - a));
  } else {
    rgb[0] = uint8_t(255 * (1 - a));
    rgb[1] = uint8_t(255 * (1 - a));
    rgb[2] = 255;
  }
}
}  // namespace

void write_seam_heatmap(const std::string& path, const std::vector<HeatmapPanel>& panels, double cell, double band_width,
                        double scale, int ppc) {
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  size_t n = 0;
  for (const auto& p : panels)
    for (const auto& c : p.cells) {
      x0 = std::min(x0, c.x);
      y0 = std::min(y0, c.y);
      x1 = std::max(x1, c.x);
      y1 = std::max(y1, c.y);
      ++n;
    }
  if (n == 0) throw Error(path, "no ground-difference cells to draw");
  const int nx = int(std::ceil((x1 - x0) / cell)) + 2, ny = int(std::ceil((y1 - y0) / cell)) + 2;
  const int pw = nx * ppc, ph = ny * ppc, gap = 12, bar = 24;
  const int W = int(panels.size()) * pw + (int(panels.size()) + 1) * gap;
  const int H = ph + 3 * gap + bar;
  if (W > 20000 || H > 20000) throw Error(path, "heat map would be too large");
  std::vector<uint8_t> img(size_t(W) * H * 3, 235);
  auto put = [&](int x, int y, const uint8_t c[3]) {
    if (x < 0 || y < 0 || x >= W || y >= H) return;
    uint8_t* p = &img[(size_t(y) * W + x) * 3];
    p[0] = c[0];
    p[1] = c[1];
    p[2] = c[2];
  };
  for (size_t k = 0; k < panels.size(); ++k) {
    const int ox = gap + int(k) * (pw + gap), oy = gap;
    const uint8_t bg[3] = {200, 200, 200};
    for (int y = 0; y < ph; ++y)
      for (int x = 0; x < pw; ++x) put(ox + x, oy + y, bg);
    for (const auto& c : panels[k].cells) {
      int i = int(std::floor((c.x - x0) / cell)) + 1, j = int(std::floor((c.y - y0) / cell)) + 1;
      uint8_t rgb[3];
      colour(c.gap, scale, rgb);
      bool border = c.border_distance >= 0 && c.border_distance <= band_width;
      int m = border ? 0 : 1;
      for (int y = m; y < ppc - m; ++y)
        for (int x = m; x < ppc - m; ++x) put(ox + i * ppc + x, oy + (ny - 1 - j) * ppc + y, rgb);
    }
  }
  // Colour bar: -scale .. +scale across the width, tick at 0.
  for (int x = gap; x < W - gap; ++x) {
    double v = -scale + 2 * scale * double(x - gap) / double(W - 2 * gap - 1);
    uint8_t rgb[3];
    colour(v, scale, rgb);
    for (int y = 0; y < bar; ++y) put(x, ph + 2 * gap + y, rgb);
  }
  const uint8_t black[3] = {0, 0, 0};
  for (int y = -4; y < bar + 4; ++y) put(W / 2, ph + 2 * gap + y, black);

  AtomicFile af(path);
  FILE* f = std::fopen(af.temp_path().c_str(), "wb");
  if (!f) throw Error(path, "cannot write the heat map");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (!png || !info || setjmp(png_jmpbuf(png))) {
    if (png) png_destroy_write_struct(&png, info ? &info : nullptr);
    std::fclose(f);
    throw Error(path, "libpng failed to write the heat map");
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, png_uint_32(W), png_uint_32(H), 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < H; ++y) png_write_row(png, &img[size_t(y) * W * 3]);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  if (std::fclose(f) != 0) throw Error(path, "writing the heat map failed");
  af.commit();
}

}  // namespace terraseg::fusion
