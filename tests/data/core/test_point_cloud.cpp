#include <gtest/gtest.h>

#include "data/core/error.hpp"
#include "data/core/point_cloud.hpp"

using namespace terraseg;

TEST(PointCloud, LargeCoordinatesKeepPrecisionInLocalFrame) {
  PointCloud c;
  c.origin = {770500.0, 6277550.0, 40.0};
  c.xyz = {{0.001f, 0.002f, 0.003f}, {12.345f, -7.5f, 1.0f}};
  Eigen::Vector3d w = c.world(1);
  EXPECT_NEAR(w.x(), 770512.345, 1e-6);
  EXPECT_NEAR(w.y(), 6277542.5, 1e-6);
  c.set_origin({770510.0, 6277540.0, 40.0});
  EXPECT_NEAR(c.world(1).x(), 770512.345, 1e-4);
}

TEST(PointCloud, SubsetAndAppendKeepColumns) {
  PointCloud a;
  a.resize(3);
  a.classification = {2, 6, 5};
  a.add_extra("score", 9).values = {0.1, 0.2, 0.3};
  PointCloud b = a.subset({2, 0});
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b.classification[0], 5);
  EXPECT_DOUBLE_EQ(b.find_extra("score")->values[1], 0.1);
  PointCloud c;
  c.resize(2);
  c.rgb = {{1, 2, 3}, {4, 5, 6}};
  a.append(c);
  EXPECT_EQ(a.size(), 5u);
  EXPECT_EQ(a.rgb.size(), 5u);
  EXPECT_EQ(a.rgb[4][2], 6);
  EXPECT_EQ(a.classification.size(), 5u);
  EXPECT_EQ(a.find_extra("score")->values.size(), 5u);
  a.validate("test");
}

TEST(PointCloud, ValidateCatchesNaNAndBadColumns) {
  PointCloud a;
  a.resize(2);
  a.xyz[1].x() = std::nanf("");
  EXPECT_THROW(a.validate("x"), Error);
  a.xyz[1].x() = 0;
  a.intensity = {1};
  EXPECT_THROW(a.validate("x"), Error);
}
