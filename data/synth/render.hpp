// PNG pictures of point clouds and of results (terraseg-render).
//
// Views: "top" (orthographic from above, highest point wins per pixel,
// hill-shaded from the z-buffer) and "oblique" (orthographic, azimuth /
// elevation, depth-buffered, shaded from the depth gradient).
// Colours: "class" (ground brown, building red, tree green, ignored grey),
// "rgb" (the point colours; 8-bit values in 16-bit fields detected),
// "height" (z ramp between the 1st and 99th percentile), "error" (needs a
// truth cloud with the same points in the same order: correct points light
// grey, wrong points coloured by the predicted class with a dark rim effect,
// truth-ignored points pale).
// Input is streamed chunk by chunk (two passes), so any size renders in
// bounded memory (the image buffers).
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/classes.hpp"
#include "data/core/config.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

struct RenderConfig {
  std::string view = "top";     // top | oblique
  std::string color = "class";  // class | rgb | height | error
  int width = 1200;             // image width in pixels (height follows the extent)
  double point_radius = 0;      // splat radius in pixels (0 = from the point density)
  double azimuth = 30;          // oblique: degrees, direction the camera looks from (0 = from the south)
  double elevation = 40;        // oblique: degrees above the horizon
  bool shade = true;            // hill / depth shading
  ClassMap classes;
  template <class V>
  void visit(V& v) {
    v("view", view, "top (from above) or oblique", config::one_of({"top", "oblique"}));
    v("color", color, "class, rgb, height or error (error needs --truth)",
      config::one_of({"class", "rgb", "height", "error"}));
    v("width", width, "image width in pixels", config::in_range(16, 16384));
    v("point_radius", point_radius, "splat radius in pixels (0 = automatic from the point density)",
      config::in_range(0.0, 50.0));
    v("azimuth", azimuth, "oblique view: azimuth in degrees (0 = looking north from the south)",
      config::in_range(-360.0, 360.0));
    v("elevation", elevation, "oblique view: elevation above the horizon in degrees", config::in_range(5.0, 90.0));
    v("shade", shade, "shade the picture from the z / depth buffer");
    v.section("classes", classes, "ASPRS codes of ground / building / tree");
  }
};

struct Image {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // width*height*3, row 0 at the top
  void set(int x, int y, const std::array<uint8_t, 3>& c) {
    size_t k = (size_t(y) * width + x) * 3;
    rgb[k] = c[0], rgb[k + 1] = c[1], rgb[k + 2] = c[2];
  }
  std::array<uint8_t, 3> get(int x, int y) const {
    size_t k = (size_t(y) * width + x) * 3;
    return {rgb[k], rgb[k + 1], rgb[k + 2]};
  }
};

// Writes an 8-bit RGB PNG (AtomicFile).
void write_png(const Image& img, const std::string& path);
// Reads an 8-bit RGB/RGBA PNG (for tests).
Image read_png(const std::string& path);

struct RenderStats {
  int64_t points = 0;
  int64_t errors = 0;        // color error: predicted class != truth class (truth not ignored)
  int64_t compared = 0;      // points with a mapped truth class
};

// In-memory cloud (truth optional, same order).
Image render_cloud(const PointCloud& cloud, const RenderConfig& cfg, const PointCloud* truth = nullptr,
                   RenderStats* stats = nullptr);
// Files, streamed: IN (+ TRUTH) -> PNG.
RenderStats render_file(const std::string& input, const std::string& output_png, const RenderConfig& cfg,
                        const std::string& truth = "");

}  // namespace terraseg
