#include "train/plot.hpp"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"

namespace terraseg {
namespace {
struct Canvas {
  int w, h;
  std::vector<uint8_t> px;
  Canvas(int w_, int h_) : w(w_), h(h_), px(size_t(w_) * h_ * 3, 255) {}
  void set(int x, int y, std::array<uint8_t, 3> c) {
    if (x < 0 || y < 0 || x >= w || y >= h) return;
    uint8_t* p = &px[(size_t(y) * w + x) * 3];
    p[0] = c[0];
    p[1] = c[1];
    p[2] = c[2];
  }
  void line(int x0, int y0, int x1, int y1, std::array<uint8_t, 3> c, int thick = 1) {
    int dx = std::abs(x1 - x0), sx = x0 < x1 ? 1 : -1, dy = -std::abs(y1 - y0), sy = y0 < y1 ? 1 : -1;
    int err = dx + dy;
    for (;;) {
      for (int a = 0; a < thick; ++a)
        for (int b = 0; b < thick; ++b) set(x0 + a, y0 + b, c);
      if (x0 == x1 && y0 == y1) break;
      int e2 = 2 * err;
      if (e2 >= dy) {
        err += dy;
        x0 += sx;
      }
      if (e2 <= dx) {
        err += dx;
        y0 += sy;
      }
    }
  }
  // 3x5 glyphs for digits, '.', '-', 'e'; scaled by 2.
  void text(int x, int y, const std::string& s, std::array<uint8_t, 3> c) {
    static const char* glyphs[13] = {"111101101101111", "010110010010111", "111001111100111", "111001111001111",
                                     "101101111001001", "111100111001111", "111100111101111", "111001001001001",
                                     "111101111101111", "111101111001111", "000000000000010", "000000111000000",
                                     "000111101110011"};
    for (char ch : s) {
      int g = ch >= '0' && ch <= '9' ? ch - '0' : ch == '.' ? 10 : ch == '-' ? 11 : ch == 'e' ? 12 : -1;
      if (g >= 0)
        for (int r = 0; r < 5; ++r)
          for (int q = 0; q < 3; ++q)
            if (glyphs[g][r * 3 + q] == '1')
              for (int a = 0; a < 2; ++a)
                for (int b = 0; b < 2; ++b) set(x + q * 2 + a, y + r * 2 + b, c);
      x += 8;
    }
  }
};
bool encode_png(FILE* f, const Canvas& cv) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, static_cast<png_uint_32>(cv.w), static_cast<png_uint_32>(cv.h), 8, PNG_COLOR_TYPE_RGB,
               PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  for (int y = 0; y < cv.h; ++y) png_write_row(png, const_cast<png_bytep>(&cv.px[size_t(y) * cv.w * 3]));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}
std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, std::fabs(v) >= 100 || (std::fabs(v) < 0.01 && v != 0) ? "%.1e" : "%.3f", v);
  return b;
}
}  // namespace

void write_plot_png(const std::string& path, const std::vector<PlotPanel>& panels, int pw, int ph) {
  const int np = std::max<int>(1, static_cast<int>(panels.size()));
  Canvas cv(pw * np, ph);
  const std::array<uint8_t, 3> grey{200, 200, 200}, black{0, 0, 0};
  for (int p = 0; p < static_cast<int>(panels.size()); ++p) {
    const PlotPanel& pan = panels[static_cast<size_t>(p)];
    const int x0 = p * pw + 50, x1 = (p + 1) * pw - 12, y0 = 12, y1 = ph - 24;
    double lo = pan.ymin, hi = pan.ymax;
    size_t n = 0;
    if (!pan.fixed_range) {
      lo = INFINITY;
      hi = -INFINITY;
      for (const auto& s : pan.series)
        for (double v : s.y)
          if (std::isfinite(v)) {
            lo = std::min(lo, v);
            hi = std::max(hi, v);
          }
      if (!std::isfinite(lo)) lo = 0, hi = 1;
      if (hi - lo < 1e-12) hi = lo + 1e-3, lo -= 1e-3;
    }
    for (const auto& s : pan.series) n = std::max(n, s.y.size());
    for (int g = 0; g <= 4; ++g) {
      int y = y1 - (y1 - y0) * g / 4;
      cv.line(x0, y, x1, y, grey);
    }
    cv.line(x0, y0, x0, y1, black);
    cv.line(x0, y1, x1, y1, black);
    cv.line(x1, y0, x1, y1, black);
    cv.line(x0, y0, x1, y0, black);
    cv.text(p * pw + 2, y0, fmt(hi), black);
    cv.text(p * pw + 2, y1 - 10, fmt(lo), black);
    cv.text(x1 - 24, y1 + 6, std::to_string(n), black);
    for (const auto& s : pan.series) {
      int px = -1, py = -1;
      for (size_t i = 0; i < s.y.size(); ++i) {
        if (!std::isfinite(s.y[i])) {
          px = -1;
          continue;
        }
        int x = n > 1 ? x0 + static_cast<int>((x1 - x0) * double(i) / double(n - 1)) : (x0 + x1) / 2;
        double f = (std::clamp(s.y[i], lo, hi) - lo) / (hi - lo);
        int y = y1 - static_cast<int>((y1 - y0) * f);
        if (px >= 0) cv.line(px, py, x, y, s.rgb, 2);
        else cv.line(x, y, x, y, s.rgb, 3);
        px = x;
        py = y;
      }
    }
  }
  AtomicFile out(path);
  FILE* f = std::fopen(out.temp_path().c_str(), "wb");
  if (!f) throw Error(path, "cannot write PNG");
  bool ok = encode_png(f, cv);
  if (std::fclose(f) != 0 || !ok) throw Error(path, "cannot write PNG");
  out.commit();
}

}  // namespace terraseg
