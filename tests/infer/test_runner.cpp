// The whole inference job on small synthetic scenes with a randomly
// initialised (seeded) model: completeness (every point, every field
// unchanged except classification), halo ownership against the whole-cloud
// voxelizer, PLY and probabilities paths, error on a missing checkpoint.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "data/io/io.hpp"
#include "data/io/las_transcode.hpp"
#include "data/tiles/voxel.hpp"
#include "infer/runner.hpp"
#include "infer/writeback.hpp"
#include "model/hierarchy.hpp"
#include "test_support.hpp"

using namespace terraseg;

namespace {

CheckpointMeta small_meta() {
  CheckpointMeta m;
  m.norm.names = voxel_feature_names();
  m.norm.mean.assign(m.norm.names.size(), 0.f);
  m.norm.std.assign(m.norm.names.size(), 1.f);
  for (NetConfig* n : {&m.ground_net, &m.split_net}) {
    n->depth = 2;
    n->base_channels = 8;
    n->point_channels = 8;
    n->head_channels = 8;
  }
  m.voxel.tile_xy = 32;  // 16 m tiles so that the scene spans several tiles
  m.voxel.halo = 4;
  m.voxel.tile_z = 48;
  return m;
}

// Ground + box buildings + blob trees, 70 x 50 m, with many LAS columns.
PointCloud scene(size_t n_target = 30000, bool colour = true) {
  PointCloud c;
  c.origin = Eigen::Vector3d(770000.0, 6270000.0, 40.0);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> U(0, 1);
  for (size_t i = 0; i < n_target; ++i) {
    float x = 70 * U(rng), y = 50 * U(rng), z = 0.02f * x + 0.05f * U(rng);
    int cls = 2;
    if (x > 10 && x < 25 && y > 10 && y < 30) {
      z += 8;
      cls = 6;
    } else if (std::hypot(x - 45, y - 25) < 5) {
      z += 3 + 6 * U(rng);
      cls = 5;
    }
    c.xyz.push_back({x, y, z});
    c.classification.push_back(static_cast<uint8_t>(cls));
    c.intensity.push_back(static_cast<uint16_t>(i * 7 % 65536));
    c.return_number.push_back(1 + i % 3);
    c.number_of_returns.push_back(3);
    c.gps_time.push_back(1e5 + i * 0.001);
    c.point_source_id.push_back(static_cast<uint16_t>(i % 5));
    c.user_data.push_back(static_cast<uint8_t>(i % 251));
    c.scan_angle.push_back(static_cast<int16_t>(int(i % 200) - 100));
    if (colour)
      c.rgb.push_back({uint16_t(cls == 6 ? 50000 : 10000), uint16_t(cls == 5 ? 40000 : 20000),
                       uint16_t(i % 65536)});
  }
  return c;
}

// A seeded random model, saved and loaded back (load() puts the networks in
// eval mode, so predictions are deterministic).
Hierarchy make_model(const test::TempDir& dir, uint64_t seed, const CheckpointMeta& meta = small_meta()) {
  const std::string p = dir.file("ckpt" + std::to_string(seed));
  Hierarchy(meta, seed).save(p);
  return Hierarchy::load(p);
}

std::vector<uint8_t> slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

InferConfig quiet_config() {
  InferConfig cfg;
  cfg.threads = 2;
  return cfg;
}

}  // namespace

TEST(Runner, LasCompletenessEveryFieldUnchangedButClassification) {
  test::TempDir dir;
  const std::string in = dir.file("in.las"), out = dir.file("out.las");
  write_cloud(scene(), in);
  Hierarchy model = make_model(dir, 1);
  InferConfig cfg = quiet_config();
  cfg.bucket_buffer_mb = 1;  // many flushes
  InferReport rep = run_inference(in, out, model, cfg);
  EXPECT_TRUE(rep.las_patched);
  EXPECT_EQ(rep.points, 30000u);
  EXPECT_EQ(rep.unlabelled, 0u);
  EXPECT_GT(rep.tiles_processed, 4u);
  // Byte level: identical except the classification byte of each record.
  auto a = slurp(in), b = slurp(out);
  ASSERT_EQ(a.size(), b.size());
  uint32_t offset;
  uint16_t rec_len;
  std::memcpy(&offset, &a[96], 4);
  std::memcpy(&rec_len, &a[105], 2);
  const int fmt = a[104] & 0x3F;
  const size_t cls_off = fmt >= 6 ? 16 : 15;
  size_t diff_elsewhere = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i] == b[i]) continue;
    const bool is_cls = i >= offset && (i - offset) % rec_len == cls_off;
    if (!is_cls) ++diff_elsewhere;
  }
  EXPECT_EQ(diff_elsewhere, 0u);
  // Decoded: same points and columns; classification in {2, 5, 6}.
  PointCloud ca = read_cloud(in), cb = read_cloud(out);
  ASSERT_EQ(ca.size(), cb.size());
  for (size_t i = 0; i < ca.size(); ++i) {
    ASSERT_EQ(ca.world(i), cb.world(i));
    ASSERT_EQ(ca.intensity[i], cb.intensity[i]);
    ASSERT_EQ(ca.gps_time[i], cb.gps_time[i]);
    ASSERT_EQ(ca.rgb[i], cb.rgb[i]);
    const int c = cb.classification[i];
    ASSERT_TRUE(c == 2 || c == 5 || c == 6) << c;
  }
}

TEST(Runner, HaloPointsResolvedByOwningTileLikeTheWholeCloudVoxelizer) {
  test::TempDir dir;
  const std::string in = dir.file("in.las"), out = dir.file("out.las");
  write_cloud(scene(20000, false), in);
  CheckpointMeta meta = small_meta();
  Hierarchy model = make_model(dir, 3, meta);
  InferConfig cfg = quiet_config();
  cfg.post.ground_components.enabled = false;
  cfg.post.crf.enabled = false;
  cfg.post.building_clean.enabled = false;
  cfg.post.ground_hybrid.enabled = false;  // post-processing would change labels the reference does not see
  run_inference(in, out, model, cfg);
  // Reference: whole cloud in memory, each point labelled by the tile whose core holds it.
  PointCloud ref = read_cloud(in);
  Eigen::Vector3d mn, mx;
  ref.bounds(mn, mx);
  ref.set_origin(Eigen::Vector3d(ref.origin.x(), ref.origin.y(), std::floor(mn.z())));
  std::vector<PointVoxel> owner;
  auto tiles = voxelize_cloud(ref, meta.voxel, nullptr, &owner);
  std::vector<TilePrediction> preds;
  for (const auto& t : tiles) preds.push_back(model.predict(t));
  PointCloud got = read_cloud(out);
  ClassMap map;
  size_t agree = 0;
  for (size_t i = 0; i < ref.size(); ++i) {
    ASSERT_GE(owner[i].tile, 0);
    const uint8_t cls = preds[owner[i].tile].labels[owner[i].voxel];
    agree += map.to_asprs(cls) == got.classification[i];
  }
  EXPECT_GE(double(agree) / ref.size(), 0.995) << agree << " of " << ref.size();
}

TEST(Runner, DeterministicAcrossThreadsAndBuffers) {
  test::TempDir dir;
  const std::string in = dir.file("in.las");
  write_cloud(scene(15000), in);
  Hierarchy model = make_model(dir, 2);
  InferConfig c1 = quiet_config(), c2 = quiet_config();
  c1.threads = 1;
  c2.threads = 2;
  c2.bucket_buffer_mb = 1;
  run_inference(in, dir.file("a.las"), model, c1);
  run_inference(in, dir.file("b.las"), model, c2);
  EXPECT_EQ(slurp(dir.file("a.las")), slurp(dir.file("b.las")));
  // One tile per forward pass instead of batches: same labels (up to float
  // rounding in the batched GEMMs).
  InferConfig c3 = quiet_config();
  c3.batch_tiles = 1;
  run_inference(in, dir.file("c.las"), model, c3);
  PointCloud a = read_cloud(dir.file("a.las")), c = read_cloud(dir.file("c.las"));
  size_t same = 0;
  for (size_t i = 0; i < a.size(); ++i) same += a.classification[i] == c.classification[i];
  EXPECT_GE(double(same) / a.size(), 0.999) << same << " of " << a.size();
}

TEST(Runner, PlyAndProbabilities) {
  test::TempDir dir;
  PointCloud s = scene(12000);
  write_cloud(s, dir.file("in.ply"));
  Hierarchy model = make_model(dir, 4);
  InferConfig cfg = quiet_config();
  cfg.probabilities = true;
  InferReport rep = run_inference(dir.file("in.ply"), dir.file("out.ply"), model, cfg);
  EXPECT_FALSE(rep.las_patched);
  PointCloud a = read_cloud(dir.file("in.ply")), b = read_cloud(dir.file("out.ply"));
  ASSERT_EQ(a.size(), b.size());
  const ExtraDim* pg = b.find_extra("prob_ground");
  const ExtraDim* pb = b.find_extra("prob_building");
  const ExtraDim* pt = b.find_extra("prob_tree");
  ASSERT_TRUE(pg && pb && pt);
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_NEAR((a.world(i) - b.world(i)).norm(), 0.0, 1e-6);
    ASSERT_EQ(a.rgb[i], b.rgb[i]);
    ASSERT_EQ(a.intensity[i], b.intensity[i]);
    const int c = b.classification[i];
    ASSERT_TRUE(c == 2 || c == 5 || c == 6);
    ASSERT_NEAR(pg->values[i] + pb->values[i] + pt->values[i], 1.0, 0.02);
  }
  // LAS with probabilities goes through the writer and keeps the fields too.
  write_cloud(s, dir.file("in.las"));
  rep = run_inference(dir.file("in.las"), dir.file("out.las"), model, cfg);
  EXPECT_FALSE(rep.las_patched);
  PointCloud c = read_cloud(dir.file("in.las")), d = read_cloud(dir.file("out.las"));
  ASSERT_EQ(c.size(), d.size());
  ASSERT_TRUE(d.find_extra("prob_tree"));
  for (size_t i = 0; i < c.size(); ++i) {
    ASSERT_EQ(c.world(i), d.world(i));
    ASSERT_EQ(c.gps_time[i], d.gps_time[i]);
    ASSERT_EQ(c.scan_angle[i], d.scan_angle[i]);
    ASSERT_EQ(c.user_data[i], d.user_data[i]);
    ASSERT_EQ(c.point_source_id[i], d.point_source_id[i]);
  }
}

TEST(Runner, FeetInputVoxelizedInMetres) {
  // The same scene in international feet (coordinates / 0.3048, CRS feet)
  // must give the same labels as the metre version.
  test::TempDir dir;
  PointCloud m = scene(15000, false);
  PointCloud f = m;
  f.origin /= 0.3048;
  for (auto& p : f.xyz) p /= 0.3048f;
  f.crs.horizontal_units = f.crs.vertical_units = LinearUnit::foot_international;
  f.crs.wkt =
      "PROJCS[\"NAD83 / Oregon Lambert (ft)\",GEOGCS[\"NAD83\",DATUM[\"North_American_Datum_1983\","
      "SPHEROID[\"GRS 1980\",6378137,298.257222101]],PRIMEM[\"Greenwich\",0],UNIT[\"degree\",0.0174532925199433]],"
      "PROJECTION[\"Lambert_Conformal_Conic_2SP\"],PARAMETER[\"standard_parallel_1\",43],"
      "PARAMETER[\"standard_parallel_2\",45.5],PARAMETER[\"latitude_of_origin\",41.75],"
      "PARAMETER[\"central_meridian\",-120.5],PARAMETER[\"false_easting\",1312335.958],"
      "PARAMETER[\"false_northing\",0],UNIT[\"foot\",0.3048]]";
  write_cloud(m, dir.file("m.las"));
  Hierarchy model = make_model(dir, 5);
  InferConfig cfg = quiet_config();
  write_cloud(f, dir.file("f.las"));
  auto hdr_units = open_reader(dir.file("f.las"))->header().crs.horizontal_units;
  if (hdr_units != LinearUnit::foot_international && hdr_units != LinearUnit::foot_us)
    GTEST_SKIP() << "the LAS writer does not record feet for a CRS without WKT";
  InferReport rf = run_inference(dir.file("f.las"), dir.file("fo.las"), model, cfg);
  InferReport rm = run_inference(dir.file("m.las"), dir.file("mo.las"), model, cfg);
  EXPECT_NEAR(rf.xy_metres_per_unit, 0.3048, 1e-9);
  EXPECT_NEAR(rf.z_metres_per_unit, 0.3048, 1e-9);
  EXPECT_EQ(rf.tiles, rm.tiles);
  PointCloud a = read_cloud(dir.file("fo.las")), b = read_cloud(dir.file("mo.las"));
  size_t agree = 0;
  for (size_t i = 0; i < a.size(); ++i) agree += a.classification[i] == b.classification[i];
  EXPECT_GE(double(agree) / a.size(), 0.99);
}

TEST(Runner, BinaryErrorsOnMissingCheckpointWithoutOutput) {
  test::TempDir dir;
  write_cloud(scene(2000), dir.file("in.las"));
  auto r = test::run_binary("terraseg-infer", {"--input", dir.file("in.las"), "--output", dir.file("out.las"),
                                                "--checkpoint", dir.file("nope"), "--quiet"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("nope"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("out.las")));
  // An incompatible checkpoint: a model.yaml that is not one.
  std::filesystem::create_directories(dir.file("bad"));
  std::ofstream(dir.file("bad/model.yaml")) << "not: a checkpoint\n";
  r = test::run_binary("terraseg-infer", {"--input", dir.file("in.las"), "--output", dir.file("out.las"),
                                           "--checkpoint", dir.file("bad"), "--quiet"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("bad"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("out.las")));
  // Missing input.
  r = test::run_binary("terraseg-infer", {"--input", dir.file("none.las"), "--output", dir.file("out.las")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("none.las"), std::string::npos);
}

TEST(Runner, BinaryRefusesToOverwriteItsInputUnlessInPlace) {
  test::TempDir dir;
  write_cloud(scene(2000), dir.file("in.las"));
  make_model(dir, 5);
  const auto before = slurp(dir.file("in.las"));
  std::filesystem::create_hard_link(dir.file("in.las"), dir.file("link.las"));
  for (const std::string& out : {dir.file("in.las"), dir.path() + "/./in.las", dir.file("link.las")}) {
    auto r = test::run_binary("terraseg-infer", {"--input", dir.file("in.las"), "--output", out, "--checkpoint",
                                                  dir.file("ckpt5"), "--quiet"});
    EXPECT_EQ(r.exit_code, 1) << out;
    EXPECT_NE(r.err.find("is also an input"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--in-place"), std::string::npos) << r.err;
  }
  EXPECT_EQ(slurp(dir.file("in.las")), before) << "the input was modified";
  // A missing output folder is named.
  auto r = test::run_binary("terraseg-infer", {"--input", dir.file("in.las"), "--output", dir.file("no/such/o.las"),
                                                "--checkpoint", dir.file("ckpt5"), "--quiet"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("output folder does not exist: " + dir.file("no/such")), std::string::npos) << r.err;
  // --in-place: the input is replaced by the segmented cloud, same points.
  r = test::run_binary("terraseg-infer", {"--input", dir.file("in.las"), "--output", dir.file("in.las"),
                                           "--checkpoint", dir.file("ckpt5"), "--quiet", "--in-place"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_cloud(dir.file("in.las")).size(), 2000u);
}

TEST(Writeback, LegacyFormatPatchKeepsClassFlags) {
  // LAS 1.2 point format 1: classification shares its byte with the
  // synthetic / key-point / withheld flags, which must survive.
  test::TempDir dir;
  PointCloud c = scene(3000, false);
  c.flags.resize(c.size());
  for (size_t i = 0; i < c.size(); ++i) c.flags[i] = static_cast<uint8_t>(i % 8);  // bits 0-2: class flags
  WriteOptions wo;
  wo.las_point_format = 1;
  wo.las_version_minor = 2;
  write_cloud(c, dir.file("in.las"), wo);
  LabelStore store(dir.path(), c.size(), false);
  for (size_t i = 0; i < c.size(); ++i) store.set(i, i % 4 == 3 ? kIgnore : static_cast<uint8_t>(i % 3));
  ClassMap map;
  EXPECT_TRUE(write_labelled(dir.file("in.las"), dir.file("out.las"), store, map));
  auto a = slurp(dir.file("in.las")), b = slurp(dir.file("out.las"));
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a[104] & 0x3F, 1);
  uint32_t offset;
  uint16_t rec_len;
  std::memcpy(&offset, &a[96], 4);
  std::memcpy(&rec_len, &a[105], 2);
  for (size_t i = 0; i < a.size(); ++i) {
    const bool is_cls = i >= offset && (i - offset) % rec_len == 15;
    if (!is_cls) {
      ASSERT_EQ(a[i], b[i]) << "byte " << i;
    } else {
      const size_t p = (i - offset) / rec_len;
      ASSERT_EQ(a[i] & 0xE0, b[i] & 0xE0) << "flags of point " << p;
      const int want = p % 4 == 3 ? map.out_unlabelled : map.to_asprs(static_cast<uint8_t>(p % 3));
      ASSERT_EQ(b[i] & 0x1F, want) << "point " << p;
    }
  }
  PointCloud d = read_cloud(dir.file("out.las"));
  for (size_t i = 0; i < c.size(); ++i) ASSERT_EQ(d.flags[i] & 7, c.flags[i] & 7);
}

// Records of a LAS or LAZ file, decoded.
std::vector<uint8_t> records(const std::string& path) {
  las::RecordReader r(path);
  std::vector<uint8_t> b(static_cast<size_t>(r.count()) * r.record_length());
  r.read(b.data(), static_cast<size_t>(r.count()));
  return b;
}

TEST(Runner, LazInputGivesTheClassesOfItsLasTwinAndWritesLaz) {
  test::TempDir dir;
  PointCloud c = scene(12000);
  WriteOptions wo;
  wo.las_point_format = 7;
  wo.laz_chunk_size = 5000;
  write_cloud(c, dir.file("in.las"), wo);
  write_cloud(c, dir.file("in.laz"), wo);
  Hierarchy model = make_model(dir, 3);
  InferConfig cfg = quiet_config();
  InferReport a = run_inference(dir.file("in.las"), dir.file("a.las"), model, cfg);
  InferReport b = run_inference(dir.file("in.laz"), dir.file("b.laz"), model, cfg);
  InferReport d = run_inference(dir.file("in.laz"), dir.file("d.las"), model, cfg);
  EXPECT_TRUE(b.las_patched);
  EXPECT_EQ(a.unlabelled, b.unlabelled);
  const std::vector<uint8_t> in = records(dir.file("in.laz")), ra = records(dir.file("a.las")),
                             rb = records(dir.file("b.laz")), rd = records(dir.file("d.las"));
  EXPECT_EQ(ra, rb);  // same classes, same records
  EXPECT_EQ(ra, rd);
  ASSERT_EQ(in.size(), rb.size());
  size_t changed = 0, elsewhere = 0;
  for (size_t i = 0; i < in.size(); ++i) {
    if (in[i] == rb[i]) continue;
    if (i % 36 == 16) ++changed;  // format 7: 36-byte records, class at byte 16
    else ++elsewhere;
  }
  EXPECT_EQ(elsewhere, 0u);
  EXPECT_GT(changed, 0u);
  EXPECT_EQ(detect_format(dir.file("b.laz")), FileFormat::laz);
  EXPECT_LT(std::filesystem::file_size(dir.file("b.laz")), std::filesystem::file_size(dir.file("a.las")));
}

TEST(Runner, DefaultModelOnARealLazMatchesItsLasTwin) {
  // terraseg-infer with models/default on a small real LAZ (849 points, format
  // 8 with 5 extra bytes, one tile) and its LAS twin.
  const std::string laz = test::real_file("laz/decoded/ignpdaltools_crop_duplicate_pdf8.laz");
  const std::string model = test::source_dir() + "/models/default";
  if (laz.empty() || !std::filesystem::exists(laz)) GTEST_SKIP() << "LAZ test data absent";
  if (!std::filesystem::exists(model + "/model.yaml")) GTEST_SKIP() << "models/default absent";
  test::TempDir dir;
  const std::string las = laz.substr(0, laz.size() - 4) + ".decoded.las";
  test::RunResult r1 = test::run_binary("terraseg-infer", {"--quiet", "-c", model, "-i", las, "-o", dir.file("a.las")});
  ASSERT_EQ(r1.exit_code, 0) << r1.err;
  test::RunResult r2 = test::run_binary("terraseg-infer", {"--quiet", "-c", model, "-i", laz, "-o", dir.file("b.laz")});
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_EQ(detect_format(dir.file("b.laz")), FileFormat::laz);
  const std::vector<uint8_t> a = records(dir.file("a.las")), b = records(dir.file("b.laz"));
  EXPECT_EQ(a, b);
  const std::vector<uint8_t> in = records(laz);
  const size_t rec_len = las::RecordReader(laz).record_length();
  ASSERT_EQ(in.size(), b.size());
  size_t relabelled = 0;
  for (size_t i = 0; i < in.size(); ++i) {
    if (i % rec_len == 16) relabelled += in[i] != b[i];
    else ASSERT_EQ(in[i], b[i]) << "byte " << i % rec_len << " of point " << i / rec_len;
  }
  EXPECT_GT(relabelled, 0u);
}

TEST(Runner, RealFilesCompleteAndFeetInMetres) {
  TERRASEG_REQUIRE_REAL_DATA();
  test::TempDir dir;
  Hierarchy model = make_model(dir, 6);
  InferConfig cfg = quiet_config();
  for (const char* rel : {"isprs/samp11.las", "rgb/autzen_trim.las"}) {
    const std::string in = test::real_file(rel), out = dir.file("out.las");
    InferReport rep = run_inference(in, out, model, cfg);
    EXPECT_TRUE(rep.las_patched) << rel;
    EXPECT_EQ(rep.unlabelled, 0u) << rel;
    if (std::string(rel) == "rgb/autzen_trim.las") {
      EXPECT_NEAR(rep.xy_metres_per_unit, 0.3048, 1e-6);
      EXPECT_TRUE(rep.used_rgb);
    }
    auto a = slurp(in), b = slurp(out);
    ASSERT_EQ(a.size(), b.size()) << rel;
    uint32_t offset;
    uint16_t rec_len;
    std::memcpy(&offset, &a[96], 4);
    std::memcpy(&rec_len, &a[105], 2);
    const size_t cls_off = (a[104] & 0x3F) >= 6 ? 16 : 15;
    size_t diff = 0;
    for (size_t i = 0; i < a.size(); ++i)
      if (a[i] != b[i] && !(i >= offset && (i - offset) % rec_len == cls_off)) ++diff;
    EXPECT_EQ(diff, 0u) << rel;
  }
}

TEST(Runner, DefaultCheckpointResolution) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.file("m/default"));
  std::ofstream(dir.file("m/default/model.yaml")) << "format_version: 1\n";
  setenv("TERRASEG_MODELS", dir.file("m").c_str(), 1);
  EXPECT_EQ(default_checkpoint("terraseg-infer"), dir.file("m/default"));
  unsetenv("TERRASEG_MODELS");
  // Without the variable: <binary dir>/../../models/default, else ./models/default.
  const std::string d = default_checkpoint("terraseg-infer");
  EXPECT_NE(d.find("models/default"), std::string::npos) << d;
}

TEST(Runner, SparseInputIsVoxelizedCoarserOnlyByAMultiScaleCheckpoint) {
  // 700 points on 70 x 50 m: 0.2 pts/m^2, so density.* asks for sqrt(2 / 0.2) = 3.16 -> x3, clamped to x2.5.
  test::TempDir dir;
  write_cloud(scene(700, false), dir.file("sparse.las"));
  InferConfig cfg = quiet_config();
  ASSERT_TRUE(cfg.density.enabled);  // the default
  Hierarchy single = make_model(dir, 7);  // voxel_scales [1]: trained at one grid
  InferReport r1 = run_inference(dir.file("sparse.las"), dir.file("o1.las"), single, cfg);
  EXPECT_TRUE(r1.density.measured);
  EXPECT_EQ(r1.density.scale, 1.0);
  EXPECT_TRUE(r1.density.single_scale_checkpoint);
  CheckpointMeta meta = small_meta();
  meta.voxel_scales = {1.0, 2.0, 4.0};
  Hierarchy multi = make_model(dir, 8, meta);
  InferReport r2 = run_inference(dir.file("sparse.las"), dir.file("o2.las"), multi, cfg);
  EXPECT_EQ(r2.density.scale, 2.5);
  EXPECT_FALSE(r2.density.single_scale_checkpoint);
  EXPECT_LT(r2.tiles, r1.tiles);
  EXPECT_EQ(read_cloud(dir.file("o2.las")).size(), 700u);
  cfg.density.enabled = false;
  InferReport r3 = run_inference(dir.file("sparse.las"), dir.file("o3.las"), multi, cfg);
  EXPECT_EQ(r3.density.scale, 1.0);
  EXPECT_EQ(r3.tiles, r1.tiles);
}
