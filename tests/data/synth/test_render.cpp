#include <gtest/gtest.h>

#include <filesystem>

#include "data/io/io.hpp"
#include "data/synth/render.hpp"
#include "test_support.hpp"

using namespace terraseg;

namespace {
// Left half ground (2) at z 0, right half building (6) at z 5; a grid of points.
PointCloud halves(double step = 0.25) {
  PointCloud c;
  c.origin = Eigen::Vector3d(1000, 2000, 10);
  for (double x = 0; x < 40; x += step)
    for (double y = 0; y < 20; y += step) {
      bool right = x >= 20;
      c.xyz.emplace_back(float(x), float(y), right ? 5.f : 0.f);
      c.classification.push_back(right ? 6 : 2);
      c.rgb.push_back({uint16_t(right ? 60000 : 1000), 1000, 1000});
    }
  return c;
}
bool reddish(const std::array<uint8_t, 3>& p) { return p[0] > p[1] + 60 && p[0] > p[2] + 60; }
}  // namespace

TEST(Render, TopClassColoursFollowTheClasses) {
  PointCloud c = halves();
  RenderConfig cfg;
  cfg.width = 200;
  Image img = render_cloud(c, cfg);
  EXPECT_EQ(img.width, 200);
  EXPECT_NEAR(img.height, 100, 2);
  auto l = img.get(50, img.height / 2), r = img.get(150, img.height / 2);
  EXPECT_TRUE(reddish(r)) << int(r[0]) << "," << int(r[1]) << "," << int(r[2]);
  EXPECT_FALSE(reddish(l));
  EXPECT_GT(l[0], l[2]);  // ground brown
  cfg.color = "rgb";
  Image rgb = render_cloud(c, cfg);
  EXPECT_GT(rgb.get(150, rgb.height / 2)[0], 200);
  EXPECT_LT(rgb.get(50, rgb.height / 2)[0], 30);
}

TEST(Render, ErrorModeCountsAndMarksWrongPoints) {
  PointCloud truth = halves(), pred = truth;
  size_t flipped = 0;
  for (size_t i = 0; i < pred.size(); ++i)
    if (pred.xyz[i].x() < 10 && pred.classification[i] == 2) pred.classification[i] = 6, ++flipped;
  RenderConfig cfg;
  cfg.color = "error";
  cfg.width = 200;
  RenderStats st;
  Image img = render_cloud(pred, cfg, &truth, &st);
  EXPECT_EQ(st.errors, int64_t(flipped));
  EXPECT_EQ(st.compared, int64_t(pred.size()));
  EXPECT_TRUE(reddish(img.get(20, img.height / 2)));    // wrong: predicted building
  EXPECT_FALSE(reddish(img.get(150, img.height / 2)));  // right: pale
  EXPECT_THROW(render_cloud(pred, cfg), Error);          // error mode without truth
  PointCloud shifted = truth;
  for (auto& p : shifted.xyz) p.x() += 1;
  EXPECT_THROW(render_cloud(pred, cfg, &shifted), Error);
}

TEST(Render, ObliqueAndHeightAndPngRoundTrip) {
  test::TempDir dir;
  PointCloud c = halves();
  RenderConfig cfg;
  cfg.view = "oblique";
  cfg.color = "height";
  cfg.width = 160;
  Image img = render_cloud(c, cfg);
  int filled = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) filled += img.get(x, y) != std::array<uint8_t, 3>{250, 250, 250};
  EXPECT_GT(filled, img.width * img.height / 5);
  write_png(img, dir.file("a.png"));
  Image back = read_png(dir.file("a.png"));
  EXPECT_EQ(back.width, img.width);
  EXPECT_EQ(back.height, img.height);
  EXPECT_EQ(back.rgb, img.rgb);
}

TEST(Render, CliStreamsFilesAndRefusesBadInput) {
  test::TempDir dir;
  PointCloud truth = halves(0.5), pred = truth;
  for (size_t i = 0; i < pred.size(); i += 10) pred.classification[i] = 5;
  write_cloud(truth, dir.file("t.las"));
  write_cloud(pred, dir.file("p.las"));
  auto r = test::run_binary("terraseg-render", {dir.file("p.las"), "--output", dir.file("e.png"), "--color", "error",
                                                "--truth", dir.file("t.las"), "--view", "oblique", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("errors " + std::to_string((pred.size() + 9) / 10)), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir.file("e.png")));
  r = test::run_binary("terraseg-render", {dir.file("p.las"), "--output", dir.file("x.png"), "--color", "error"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.png")));
  r = test::run_binary("terraseg-render", {dir.file("missing.las"), "--output", dir.file("x.png")});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("missing.las"), std::string::npos);
  PointCloud fewer = truth.subset({0, 1, 2});
  write_cloud(fewer, dir.file("f.las"));
  r = test::run_binary("terraseg-render",
                       {dir.file("p.las"), "--output", dir.file("x.png"), "--color", "error", "--truth", dir.file("f.las")});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.png")));
}
