#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>

#include "data/io/io.hpp"
#include "data/mesh/mesh.hpp"
#include "data/core/error.hpp"
#include "data/mesh/mesh_face_labels.hpp"
#include "data/synth/synth.hpp"
#include "data/synth/synth_mesh.hpp"
#include "test_support.hpp"

using namespace terraseg;

namespace {
SynthConfig small(const std::string& style, int64_t seed = 3, double size = 80) {
  SynthConfig c;
  c.style = style;
  c.seed = seed;
  c.size_m = size;
  c.density_uav = 20;
  c.density_aircraft = 5;
  return c;
}
}  // namespace

TEST(Synth, DeterministicBySeed) {
  PointCloud a = synthesize_cloud(small("uav", 5)), b = synthesize_cloud(small("uav", 5)),
             c = synthesize_cloud(small("uav", 6));
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.classification, b.classification);
  EXPECT_EQ(a.rgb, b.rgb);
  for (size_t i = 0; i < a.size(); i += 101) ASSERT_EQ(a.xyz[i], b.xyz[i]);
  EXPECT_NE(a.size(), c.size());
  // Same layout in both styles for a seed.
  SynthScene su(small("uav", 5)), sa(small("aircraft", 5));
  EXPECT_EQ(su.num_buildings(), sa.num_buildings());
  EXPECT_EQ(su.num_trees(), sa.num_trees());
}

TEST(Synth, LabelsColoursAndStyles) {
  SynthStats su, sa;
  SynthConfig cu = small("uav", 7, 120), ca = small("aircraft", 7, 120);
  PointCloud u = synthesize_cloud(cu, &su), a = synthesize_cloud(ca, &sa);
  for (const PointCloud* c : {&u, &a}) {
    ASSERT_EQ(c->rgb.size(), c->size());
    ASSERT_EQ(c->classification.size(), c->size());
    for (uint8_t k : c->classification) ASSERT_TRUE(k == 2 || k == 5 || k == 6) << int(k);
    EXPECT_EQ(c->crs.epsg, 2154);
    Eigen::Vector3d mn, mx;
    c->bounds(mn, mx);
    EXPECT_GE(mn.x(), c->origin.x() - 0.5);
    EXPECT_LE(mx.x(), c->origin.x() + 120.5);
  }
  EXPECT_EQ(su.points, int64_t(u.size()));
  EXPECT_EQ(su.ground + su.building + su.tree, su.points);
  EXPECT_GT(su.ground, 0);
  EXPECT_GT(su.building, 0);
  EXPECT_GT(su.tree, 0);
  // aircraft is sparser
  EXPECT_LT(double(a.size()), 0.5 * double(u.size()));

  SynthScene scene(cu);
  int64_t facade = 0, bld = 0, under = 0, tree_blue_low = 0, tree_n = 0;
  for (size_t i = 0; i < u.size(); ++i) {
    double x = u.xyz[i].x(), y = u.xyz[i].y(), z = u.xyz[i].z();
    SynthSurface s = scene.top(x, y);
    if (u.classification[i] == 6) {
      ++bld;
      facade += z < s.z - 1.5;
    }
    if (u.classification[i] == 2 && s.asprs == 5) ++under;
    if (u.classification[i] == 5) {
      ++tree_n;
      tree_blue_low += u.rgb[i][2] / 257 < 60;
    }
  }
  EXPECT_GT(double(facade) / bld, 0.1) << "uav facades";
  EXPECT_GT(under, 100) << "uav: ground seen under the canopy";
  EXPECT_GT(double(tree_blue_low) / tree_n, 0.8) << "uav foliage blue < 60";

  // aircraft: crown sides run down to the ground (tree points low near the crown outline)
  SynthScene sc(ca);
  int64_t low_tree = 0, tree_a = 0, wall_a = 0, bld_a = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    double x = a.xyz[i].x(), y = a.xyz[i].y(), z = a.xyz[i].z();
    if (a.classification[i] == 5) {
      ++tree_a;
      low_tree += z < sc.ground_z(x, y) + 1.0;
    }
    if (a.classification[i] == 6) {
      ++bld_a;
      wall_a += z < sc.top(x, y).z - 1.5;
    }
  }
  EXPECT_GT(double(low_tree) / tree_a, 0.02) << "aircraft blob sides reach the ground";
  EXPECT_LT(double(wall_a) / bld_a, double(facade) / bld) << "aircraft has less facade than uav";
}

TEST(Synth, PointsTargetAndTallBuildings) {
  SynthConfig c = small("aircraft", 9, 150);
  c.points = 200000;
  SynthStats st;
  PointCloud p = synthesize_cloud(c, &st);
  EXPECT_NEAR(double(p.size()), 200000.0, 0.1 * 200000);
  // towers up to max_height exist over enough seeds; heights never exceed it (+roof pitch)
  c.points = 0;
  c.tower_fraction = 0.5;
  c.density_aircraft = 1;
  PointCloud q = synthesize_cloud(c);
  SynthScene sc(c);
  double hmax = 0;
  for (size_t i = 0; i < q.size(); ++i)
    if (q.classification[i] == 6)
      hmax = std::max(hmax, double(q.xyz[i].z()) - sc.ground_z(q.xyz[i].x(), q.xyz[i].y()));
  EXPECT_GT(hmax, 25.0);
  EXPECT_LT(hmax, c.max_height + 6.0);
}

TEST(Synth, StreamsToLasAndWritesMesh) {
  test::TempDir dir;
  SynthConfig c = small("uav", 11, 60);
  c.gen_cell = 20;
  c.mesh_car_fraction = 0, c.mesh_hole_fraction = 0;  // the plain grid
  SynthStats st = synthesize_to_file(c, dir.file("s.las"), dir.file("s.obj"));
  PointCloud mem = synthesize_cloud(c);
  PointCloud f = read_cloud(dir.file("s.las"));
  ASSERT_EQ(f.size(), mem.size());
  EXPECT_EQ(st.points, int64_t(f.size()));
  EXPECT_EQ(f.classification, mem.classification);
  EXPECT_EQ(f.rgb, mem.rgb);
  for (size_t i = 0; i < f.size(); i += 37) EXPECT_LT((f.world(i) - mem.world(i)).norm(), 0.002);
  Mesh m = read_mesh(dir.file("s.obj"));
  int n = int(std::ceil(60 / c.mesh_cell)) + 1;
  EXPECT_GE(m.vertex_count(), size_t(n) * n);  // vertices on a group border are read once per group
  EXPECT_EQ(m.face_count(), size_t(n - 1) * (n - 1) * 2);
  EXPECT_EQ(m.groups.size(), 3u);
  EXPECT_EQ(m.colors.size(), m.vertex_count());
  std::ifstream obj(dir.file("s.obj"));
  std::string line;
  int groups = 0;
  while (std::getline(obj, line)) groups += line.rfind("g ", 0) == 0;
  EXPECT_EQ(groups, 3);
}

TEST(Synth, CliWritesFilesThatInfoReads) {
  test::TempDir dir;
  for (std::string style : {"uav", "aircraft"}) {
    std::string out = dir.file(style + ".las");
    auto r = test::run_binary("terraseg-synth", {"-q", "--output", out, "--seed", "4", "--style", style, "--size-m",
                                                 "50", "--points", "20000"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("points"), std::string::npos);
    auto info = test::run_binary("terraseg-info", {out});
    EXPECT_EQ(info.exit_code, 0) << info.err;
  }
  auto bad = test::run_binary("terraseg-synth", {"--output", dir.file("x.las"), "--style", "satellite"});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("style"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.las")));
}

TEST(Synth, PhotogrammetricMeshesWithLabelledFacesAndDefects) {
  test::TempDir dir;
  SynthConfig c = small("aircraft", 5, 60);
  c.mesh_car_fraction = 1.0;  // every road slot
  SynthScene scene(c);
  Mesh m = synth_surface_mesh(scene);
  ASSERT_FALSE(m.empty());
  const FaceProperty* lab = m.find_face_property("label");
  ASSERT_NE(lab, nullptr);
  ASSERT_EQ(m.face_group.size(), m.face_count());
  ASSERT_EQ(m.face_colors.size(), m.face_count());
  std::map<int, size_t> by_code;
  for (size_t f = 0; f < m.face_count(); ++f) {
    const std::string& g = m.groups[size_t(m.face_group[f])];
    const int expect = g == "ground" ? 2 : g == "building" ? 6 : g == "tree" ? 5 : 64;
    ASSERT_EQ(lab->values[f], expect) << g;
    by_code[expect]++;
  }
  for (int code : {2, 5, 6, 64}) EXPECT_GT(by_code[code], 0u) << code;
  // holes: fewer faces than the full grid, none of them flat ground
  const int n = int(std::ceil(60 / c.mesh_cell)) + 1;
  EXPECT_LT(m.face_count(), size_t(n - 1) * (n - 1) * 2);
  c.mesh_hole_fraction = 0;
  Mesh full = synth_surface_mesh(SynthScene(c));
  EXPECT_EQ(full.face_count(), size_t(n - 1) * (n - 1) * 2);
  // shadows: some vertices darker than without them
  c.mesh_shadows = false;
  Mesh lit = synth_surface_mesh(SynthScene(c));
  size_t darker = 0;
  for (size_t v = 0; v < lit.colors.size(); ++v) darker += full.colors[v][1] < lit.colors[v][1] - 0.01f;
  EXPECT_GT(darker, lit.colors.size() / 50);
  EXPECT_LT(darker, lit.colors.size() / 2);
  // SUM codes, and every format reads back with its labels
  c.mesh_labels = "sum";
  SynthScene sum_scene(c);
  for (const std::string ext : {".ply", ".glb", ".gltf", ".obj"}) {
    const std::string path = dir.file("m" + ext);
    write_synth_mesh(sum_scene, path);
    Mesh r = read_mesh(path);
    EXPECT_EQ(r.face_count(), full.face_count()) << ext;
    Eigen::Vector3d lo, hi;
    r.bounds(lo, hi);
    EXPECT_NEAR(lo.x(), c.origin_x, 1e-3) << ext;
    EXPECT_NEAR(hi.y(), c.origin_y + 60, 1e-3) << ext;
    MeshLabelSourceConfig lc;
    lc.source = "auto";
    lc.map = ext == ".ply" ? std::vector<std::string>{"1=2", "2=5", "3=6", "5=64"}
                           : std::vector<std::string>{"ground=2", "tree=5", "building=6", "vehicle=64"};
    auto codes = face_label_codes(r, lc, path);
    std::map<int, size_t> counts;
    for (int32_t k : codes) counts[k]++;
    EXPECT_EQ(counts[6], std::count(full.find_face_property("label")->values.begin(),
                                    full.find_face_property("label")->values.end(), 6))
        << ext;
  }
  EXPECT_THROW(write_synth_mesh(sum_scene, dir.file("m.stl")), Error);
}

// A steep face (a wall or a crown's skirt, > 2 m of rise) is labelled what stands up there, the
// class under its highest corner: never ground, and the class the scene has at that corner.
TEST(Synth, MeshWallsTakeTheClassOfTheirTop) {
  SynthConfig c = small("uav", 7, 60);
  c.mesh_hole_fraction = 0;
  SynthScene scene(c);
  Mesh m = synth_surface_mesh(scene);
  std::map<std::string, size_t> steep;
  for (size_t f = 0; f < m.face_count(); ++f) {
    const auto& t = m.faces[f];
    const Eigen::Vector3f *hi = &m.vertices[t[0]], *lo = hi;
    for (int k = 1; k < 3; ++k) {
      const Eigen::Vector3f& p = m.vertices[t[k]];
      if (p.z() > hi->z()) hi = &p;
      if (p.z() < lo->z()) lo = &p;
    }
    if (hi->z() - lo->z() <= 2.0f) continue;
    const std::string& g = m.groups[size_t(m.face_group[f])];
    const uint8_t top = scene.top(hi->x(), hi->y()).asprs;
    ASSERT_EQ(g, top == 6 ? "building" : top == 5 ? "tree" : "ground") << "face " << f;
    steep[g]++;
  }
  EXPECT_GT(steep["building"], 100u);
  EXPECT_GT(steep["tree"], 100u);
  EXPECT_EQ(steep["ground"], 0u);
}

TEST(Synth, TerrainRoughnessMakesSteepGroundAndLeavesOtherScenesAlone) {
  // Median ground slope over a 2 m lattice, height per metre.
  auto median_slope = [](const SynthScene& s) {
    std::vector<double> g;
    for (double x = 2; x < 78; x += 2)
      for (double y = 2; y < 78; y += 2)
        g.push_back(std::hypot(s.ground_z(x + 1, y) - s.ground_z(x - 1, y), s.ground_z(x, y + 1) - s.ground_z(x, y - 1)) / 2);
    std::nth_element(g.begin(), g.begin() + g.size() / 2, g.end());
    return g[g.size() / 2];
  };
  SynthConfig city = small("aircraft", 7), mountain = city;
  mountain.terrain_amplitude = 35;
  mountain.terrain_roughness = 8;
  SynthScene sc(city), sm(mountain);
  EXPECT_LT(median_slope(sc), 0.1);
  EXPECT_GT(median_slope(sm), 0.5);
  // The roughness draws from its own generator: the layout of the city is the mountain's too.
  EXPECT_EQ(sc.num_buildings(), sm.num_buildings());
  EXPECT_EQ(sc.num_trees(), sm.num_trees());
  // Validation.
  SynthConfig bad = city;
  EXPECT_THROW(config::apply(bad, YAML::Load("terrain_roughness: -1"), "bad.yaml"), Error);
}
