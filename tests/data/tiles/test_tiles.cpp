#include <H5Cpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "data/io/io.hpp"
#include "data/tiles/prepare.hpp"
#include "data/tiles/tiles_h5.hpp"
#include "test_support.hpp"

using namespace terraseg;

namespace {
// Ground plane, two box buildings, a tree blob; ASPRS 2/6/5 (+ some 1).
PointCloud make_scene(uint32_t seed, double size = 90.0, double density = 6.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  PointCloud c;
  c.origin = Eigen::Vector3d(652000, 6860000, 40);
  auto add = [&](double x, double y, double z, uint8_t cls) {
    c.xyz.emplace_back(float(x), float(y), float(z));
    c.classification.push_back(cls);
  };
  auto in_b = [](double x, double y) {
    return (x > 15 && x < 35 && y > 20 && y < 38) || (x > 50 && x < 62 && y > 55 && y < 80);
  };
  for (size_t i = 0; i < size_t(size * size * density); ++i) {
    double x = u(rng) * size, y = u(rng) * size;
    if (in_b(x, y)) add(x, y, x < 40 ? 9.0 : 15.0, 6);
    else if (std::hypot(x - 70, y - 20) < 6) add(x, y, 4 + 3 * u(rng), 5);
    else add(x, y, 0.02 * x + 0.1 * u(rng), u(rng) < 0.03 ? 1 : 2);
  }
  return c;
}

std::array<int64_t, 4> core_counts(const TileStoreReader& r, int rotation) {
  std::array<int64_t, 4> c{0, 0, 0, 0};
  for (size_t i = 0; i < r.size(); ++i) {
    if (r.info(i).rotation != rotation) continue;
    VoxelTile t = r.read(i);
    for (size_t v = 0; v < t.num_voxels(); ++v)
      if (t.in_core(t.coords[v][0], t.coords[v][1])) c[t.labels[v] < 3 ? t.labels[v] : 3]++;
  }
  return c;
}

// Rotation preserves per-class core voxel counts within this relative tolerance.
// Ground (horizontal surfaces) is nearly invariant; walls and crowns are
// re-discretised, which changes their voxel count (a 45 degree wall crosses up
// to sqrt(2) x more columns). Measured: <= 2.2% per class on all of
// montpellier/, <= 6.5% (building) on the two-file subset below.
constexpr double kRotationTolerance = 0.08;
}  // namespace

TEST(Tiles, RoundTripThroughHdf5) {
  test::TempDir dir;
  PointCloud c = make_scene(1);
  c.rgb.assign(c.size(), {100, 20000, 3000});
  VoxelConfig vc;
  ClassMap cm;
  auto tiles = voxelize_cloud(c, vc, &cm);
  ASSERT_GT(tiles.size(), 2u);
  TileStoreMeta meta;
  meta.voxel = vc;
  meta.crs_epsg = 2154;
  meta.crs_wkt = "PROJCS[\"test\"]";
  meta.sources = {"a.las", "b.las"};
  std::string path = dir.file("t.h5");
  {
    TileStoreWriter w(path, meta);
    for (auto& t : tiles) {
      t.rotation = 2;
      t.rotation_deg = 120;
      t.scene_centre = Eigen::Vector2d(1.5, 2.5);
      w.write(t);
    }
    EXPECT_FALSE(std::filesystem::exists(path));  // temp name until close
    w.close();
  }
  TileStoreReader r(path);
  ASSERT_EQ(r.size(), tiles.size());
  EXPECT_EQ(r.meta().format_version, 1);
  EXPECT_EQ(r.meta().crs_epsg, 2154);
  EXPECT_EQ(r.meta().crs_wkt, "PROJCS[\"test\"]");
  EXPECT_EQ(r.meta().sources.size(), 2u);
  EXPECT_EQ(r.meta().feature_names, voxel_feature_names());
  EXPECT_DOUBLE_EQ(r.meta().voxel.voxel_size, 0.5);
  EXPECT_EQ(r.meta().class_map.tree, (std::vector<int>{3, 4, 5}));
  for (size_t i = 0; i < tiles.size(); ++i) {
    VoxelTile t = r.read(i);
    EXPECT_EQ(t.tile_ix, tiles[i].tile_ix);
    EXPECT_EQ(t.tile_iy, tiles[i].tile_iy);
    EXPECT_EQ(t.rotation, 2);
    EXPECT_DOUBLE_EQ(t.rotation_deg, 120);
    EXPECT_EQ(t.scene_centre, Eigen::Vector2d(1.5, 2.5));
    EXPECT_EQ(t.origin, tiles[i].origin);
    EXPECT_EQ(t.coords, tiles[i].coords);
    EXPECT_EQ(t.features, tiles[i].features);
    EXPECT_EQ(t.labels, tiles[i].labels);
    EXPECT_EQ(t.point_count, tiles[i].point_count);
    EXPECT_EQ(t.column_anchor, tiles[i].column_anchor);
    EXPECT_EQ(r.read_labels(i), tiles[i].labels);
    EXPECT_EQ(t.nx, 80);
    EXPECT_EQ(t.nz, 96);
  }
  EXPECT_THROW(r.read(tiles.size()), Error);
}

TEST(Tiles, UnclosedWriterLeavesNoFileAndBadFilesAreRefused) {
  test::TempDir dir;
  std::string path = dir.file("t.h5");
  {
    TileStoreWriter w(path, TileStoreMeta());
    VoxelTile bad;
    bad.nx = bad.ny = 3;
    EXPECT_THROW(w.write(bad), Error);
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) ADD_FAILURE() << "left over: " << e.path();
  EXPECT_THROW(TileStoreReader(dir.file("missing.h5")), Error);
  {
    FILE* f = std::fopen(dir.file("junk.h5").c_str(), "wb");
    std::fputs("not hdf5", f);
    std::fclose(f);
  }
  try {
    TileStoreReader r(dir.file("junk.h5"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.h5"), std::string::npos);
  }
  // Wrong format_version.
  {
    TileStoreWriter w(path, TileStoreMeta());
    w.close();
  }
  {
    H5::H5File f(path, H5F_ACC_RDWR);
    H5::Group root = f.openGroup("/");
    root.removeAttr("format_version");
    int v = 99;
    root.createAttribute("format_version", H5::PredType::NATIVE_INT32, H5::DataSpace(H5S_SCALAR))
        .write(H5::PredType::NATIVE_INT32, &v);
  }
  try {
    TileStoreReader r(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("format_version 99"), std::string::npos);
  }
}

TEST(Tiles, PrepareRotationsPreserveClassCountsAndBackProject) {
  test::TempDir dir;
  PointCloud c = make_scene(2);
  write_cloud(c, dir.file("in.las"));
  PrepareConfig cfg;
  cfg.rotations = 6;
  PrepareStats st = prepare_tiles({dir.file("in.las")}, dir.file("t.h5"), cfg);
  EXPECT_EQ(st.input_points, int64_t(c.size()));
  EXPECT_EQ(st.tile_points, int64_t(c.size()) * 6);  // every point in exactly one core per rotation
  EXPECT_GE(st.agreement(), 0.97);
  TileStoreReader r(dir.file("t.h5"));
  EXPECT_EQ(int64_t(r.size()), st.tiles);
  auto base = core_counts(r, 0);
  EXPECT_EQ(base, st.class_voxels[0]);
  for (int rot = 1; rot < 6; ++rot) {
    auto cc = core_counts(r, rot);
    EXPECT_EQ(cc, st.class_voxels[rot]);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(double(cc[k]), double(base[k]), kRotationTolerance * base[k]) << "rotation " << rot << " class " << k;
  }
  // Rotation 1 tiles carry their angle and the scene centre.
  for (size_t i = 0; i < r.size(); ++i) {
    EXPECT_NEAR(r.info(i).rotation_deg, 60.0 * r.info(i).rotation, 1e-9);
  }
}

TEST(Tiles, StreamedBandsGiveTheSameTilesAsInMemory) {
  test::TempDir dir;
  PointCloud c = make_scene(3);
  write_cloud(c, dir.file("in.las"));
  PrepareConfig cfg;
  cfg.rotations = 2;
  PrepareStats a = prepare_tiles({dir.file("in.las")}, dir.file("a.h5"), cfg);
  cfg.max_points_in_memory = 12000;  // forces streaming in several row bands
  cfg.chunk_points = 5000;
  PrepareStats b = prepare_tiles({dir.file("in.las")}, dir.file("b.h5"), cfg);
  EXPECT_EQ(a.passes, 1);
  EXPECT_EQ(b.passes, 3);  // scan, count, bucket: not rotations x bands
  EXPECT_GT(b.bands, 2 * cfg.rotations);
  EXPECT_EQ(a.tiles, b.tiles);
  EXPECT_EQ(a.voxels, b.voxels);
  TileStoreReader ra(dir.file("a.h5")), rb(dir.file("b.h5"));
  ASSERT_EQ(ra.size(), rb.size());
  for (size_t i = 0; i < ra.size(); ++i) {
    VoxelTile ta = ra.read(i), tb = rb.read(i);
    EXPECT_EQ(ta.tile_ix, tb.tile_ix);
    EXPECT_EQ(ta.tile_iy, tb.tile_iy);
    EXPECT_EQ(ta.rotation, tb.rotation);
    EXPECT_EQ(ta.coords, tb.coords);
    EXPECT_EQ(ta.labels, tb.labels);
    EXPECT_EQ(ta.features, tb.features);
    EXPECT_EQ(ta.point_count, tb.point_count);
  }
  // More rotations cost no more passes over the inputs.
  cfg.rotations = 4;
  EXPECT_EQ(prepare_tiles({dir.file("in.las")}, dir.file("c.h5"), cfg).passes, 3);
}

TEST(Tiles, PrepareShardsSplitTheInputsByPoints) {
  test::TempDir dir;
  std::vector<std::string> inputs;
  std::vector<int64_t> sizes;
  for (uint32_t k = 0; k < 5; ++k) {
    PointCloud c = make_scene(10 + k, 30.0 + 10.0 * k);
    inputs.push_back(dir.file("in" + std::to_string(k) + ".las"));
    write_cloud(c, inputs.back());
    sizes.push_back(int64_t(c.size()));
  }
  std::vector<std::string> all;
  std::vector<int64_t> shard_points;
  for (int i = 0; i < 2; ++i) {
    auto part = shard_inputs(inputs, i, 2);
    int64_t pts = 0;
    for (const auto& p : part) {
      all.push_back(p);
      pts += sizes[size_t(std::find(inputs.begin(), inputs.end(), p) - inputs.begin())];
    }
    shard_points.push_back(pts);
  }
  EXPECT_EQ(all, inputs);  // contiguous runs covering every input once, in order
  EXPECT_LE(std::abs(shard_points[0] - shard_points[1]), *std::max_element(sizes.begin(), sizes.end()));
  auto r = test::run_binary("terraseg-prepare", {"--quiet", "--set", "rotations=1", "--shard", "1/2", "--output",
                                                 dir.file("s1.h5"), inputs[0], inputs[1], inputs[2], inputs[3],
                                                 inputs[4]});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(TileStoreReader(dir.file("s1.h5")).meta().sources, shard_inputs(inputs, 1, 2));
  auto bad = test::run_binary("terraseg-prepare", {"--shard", "2/2", "--output", dir.file("x.h5"), inputs[0]});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--shard"), std::string::npos) << bad.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.h5")));
}

TEST(Tiles, OverlappingInputsAreNamedAsOverlaidAndNeighboursAreNot) {
  // Two scenes on the same coordinates (e.g. two terraseg-synth seeds) are overlaid by one call:
  // terraseg-prepare says so, naming both files. A neighbouring tile (shifted by its width) is not.
  test::TempDir dir;
  write_cloud(make_scene(4, 40.0), dir.file("a.las"));
  write_cloud(make_scene(5, 40.0), dir.file("b.las"));
  PointCloud east = make_scene(6, 40.0);
  east.origin.x() += 40.0;
  write_cloud(east, dir.file("east.las"));
  auto r = test::run_binary("terraseg-prepare", {"--quiet", "--set", "rotations=1", "--output", dir.file("ab.h5"),
                                                 dir.file("a.las"), dir.file("b.las")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("b.las: its footprint overlaps"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("a.las's by"), std::string::npos) << r.err;
  auto n = test::run_binary("terraseg-prepare", {"--quiet", "--set", "rotations=1", "--output", dir.file("ae.h5"),
                                                 dir.file("a.las"), dir.file("east.las")});
  ASSERT_EQ(n.exit_code, 0) << n.err;
  EXPECT_EQ(n.err.find("overlaps"), std::string::npos) << n.err;
}

TEST(Tiles, ThinningIsSeededAndThins) {
  test::TempDir dir;
  PointCloud c = make_scene(4);
  write_cloud(c, dir.file("in.las"));
  PrepareConfig cfg;
  cfg.rotations = 1;
  cfg.thin_probability = 1.0;
  cfg.thin_keep_min = cfg.thin_keep_max = 0.25;
  cfg.seed = 7;
  PrepareStats a = prepare_tiles({dir.file("in.las")}, dir.file("a.h5"), cfg);
  PrepareStats b = prepare_tiles({dir.file("in.las")}, dir.file("b.h5"), cfg);
  EXPECT_NEAR(double(a.tile_points), 0.25 * double(c.size()), 0.02 * double(c.size()));
  EXPECT_EQ(a.tile_points, b.tile_points);
  EXPECT_EQ(a.voxels, b.voxels);
  cfg.seed = 8;
  PrepareStats d = prepare_tiles({dir.file("in.las")}, dir.file("d.h5"), cfg);
  EXPECT_NE(a.tile_points, d.tile_points);
}

TEST(Tiles, PrepareRealMontpellierRotations) {
  TERRASEG_REQUIRE_REAL_DATA();
  test::TempDir dir;
  PrepareConfig cfg;
  cfg.rotations = 6;
  PrepareStats st = prepare_tiles(
      {test::real_file("montpellier/77050_627755.las"), test::real_file("montpellier/77055_627755.las")},
      dir.file("t.h5"), cfg);
  std::printf("real montpellier (2 tiles, 6 rotations): back-projection agreement %.4f, %lld tiles\n",
              st.agreement(), (long long)st.tiles);
  EXPECT_GE(st.agreement(), 0.97);
  for (int rot = 1; rot < 6; ++rot)
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(double(st.class_voxels[rot][k]), double(st.class_voxels[0][k]),
                  kRotationTolerance * st.class_voxels[0][k])
          << "rotation " << rot << " class " << k;
  TileStoreReader r(dir.file("t.h5"));
  EXPECT_EQ(r.meta().crs_epsg, 2154);
}

TEST(Tiles, PrepareCliErrors) {
  test::TempDir dir;
  auto res = test::run_binary("terraseg-prepare", {"--output", dir.file("x.h5"), dir.file("missing.las")});
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.err.find("missing.las"), std::string::npos) << res.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("x.h5")));
  std::string bad = dir.file("bad.yaml");
  FILE* f = std::fopen(bad.c_str(), "w");
  std::fputs("rotations: -2\n", f);
  std::fclose(f);
  res = test::run_binary("terraseg-prepare", {"--config", bad, "--output", dir.file("x.h5"), "a.las"});
  EXPECT_NE(res.exit_code, 0);
  EXPECT_NE(res.err.find("rotations"), std::string::npos) << res.err;
}

// The layout h5dump shows is the documented one: every dataset and root
// attribute named in docs/tiles_h5.md's layout table exists, and nothing else.
TEST(Tiles, H5dumpLayoutMatchesDocs) {
  if (std::system("h5dump --version > /dev/null 2>&1") != 0) GTEST_SKIP() << "h5dump not installed";
  test::TempDir dir;
  PointCloud c = make_scene(5, 40.0, 2.0);
  write_cloud(c, dir.file("in.las"));
  PrepareConfig cfg;
  cfg.rotations = 2;
  prepare_tiles({dir.file("in.las")}, dir.file("t.h5"), cfg);
  std::string dump = dir.file("dump.txt");
  ASSERT_EQ(std::system(("h5dump -H " + dir.file("t.h5") + " > " + dump).c_str()), 0);
  std::ifstream in(dump);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // names h5dump lists
  std::set<std::string> shown;
  std::vector<std::pair<size_t, std::string>> stack;  // (indent, group name) of the open groups
  std::istringstream ls(text);
  std::string line;
  while (std::getline(ls, line)) {
    auto q0 = line.find('"'), q1 = line.rfind('"');
    size_t indent = line.find_first_not_of(' ');
    bool group = line.find("GROUP \"") != std::string::npos, dataset = line.find("DATASET \"") != std::string::npos,
         attr = line.find("ATTRIBUTE \"") != std::string::npos;
    if (!group && !dataset && !attr) continue;
    while (!stack.empty() && stack.back().first >= indent) stack.pop_back();
    std::string name = line.substr(q0 + 1, q1 - q0 - 1), path;
    for (auto& g : stack) path += g.second.empty() ? "" : "/" + g.second;
    if (group) stack.push_back({indent, name == "/" ? "" : name});
    else if (dataset) shown.insert(path + "/" + name);
    else if (stack.size() == 1) shown.insert("/@" + name);
  }
  // names the docs list
  std::ifstream docs(test::source_dir() + "/docs/tiles_h5.md");
  ASSERT_TRUE(docs.good());
  std::set<std::string> documented;
  while (std::getline(docs, line)) {
    if (line.rfind("| `/", 0) != 0) continue;
    std::string cell = line.substr(2, line.find('|', 2) - 2);
    bool attr = cell.find(" attr ") != std::string::npos;
    // every `...` in the first cell
    std::vector<std::string> names;
    for (size_t p = cell.find('`'); p != std::string::npos; p = cell.find('`', p + 1)) {
      size_t e = cell.find('`', p + 1);
      names.push_back(cell.substr(p + 1, e - p - 1));
      p = e;
    }
    if (attr) {
      for (size_t k = 1; k < names.size(); ++k) documented.insert("/@" + names[k]);
    } else {
      std::string dirpart = names[0].substr(0, names[0].rfind('/') + 1);
      for (size_t k = 0; k < names.size(); ++k)
        documented.insert(names[k][0] == '/' ? names[k] : dirpart + names[k]);
    }
  }
  EXPECT_GT(documented.size(), 25u);
  for (const auto& d : documented) EXPECT_TRUE(shown.count(d)) << "documented but not in the file: " << d;
  for (const auto& s : shown) EXPECT_TRUE(documented.count(s)) << "in the file but not documented: " << s;
}
