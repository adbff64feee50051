// Issue 17 acceptance: a labelled PLY mesh with face labels and no texture
// file is sampled with its labels (terraseg-mesh-sample), segmented
// (terraseg-infer with its own checkpoint choice: models/colour for these coloured points when shipped), labelled back (terraseg-mesh-label)
// and scored by point and by face area (terraseg-eval --mesh): the README
// "Meshes" command sequence (experiments/mesh_labelled_roundtrip.sh).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "data/io/io.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_face_labels.hpp"
#include "data/synth/synth.hpp"
#include "data/synth/synth_mesh.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace terraseg;
using namespace terraseg::test;

namespace {
std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
double number_after(const std::string& text, const std::string& key) {
  const size_t at = text.find(key);
  if (at == std::string::npos) return -1;
  return std::stod(text.substr(at + key.size()));
}
}  // namespace

TEST(MeshPipeline, LabelledPlyWithoutTextureSampleInferLabelBack) {
  TempDir d;
  SynthConfig c;
  c.style = "aircraft";
  c.seed = 7;
  c.size_m = 50;
  c.mesh_labels = "sum";
  write_synth_mesh(SynthScene(c), d.file("city.ply"));
  {  // the tile's texture did not ship: the header names one, the file is absent
    std::string s = slurp(d.file("city.ply"));
    s.insert(s.find("element vertex"), "comment TextureFile city_texture.jpg\n");
    std::ofstream(d.file("city.ply"), std::ios::binary | std::ios::trunc) << s;
  }
  const std::string cfg = source_dir() + "/configs/mesh-sum.yaml";
  auto r = run_binary("terraseg-mesh-sample",
                      {"--mesh-config", cfg, d.file("city.ply"), d.file("points.las"), "--density", "8", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  PointCloud pts = read_cloud(d.file("points.las"));
  ASSERT_TRUE(pts.has_classification());
  ASSERT_NE(pts.find_extra("face_index"), nullptr);
  std::map<int, size_t> truth_codes;
  for (uint8_t k : pts.classification) truth_codes[k]++;
  for (int code : {2, 5, 6}) EXPECT_GT(truth_codes[code], 100u) << "SUM labels mapped to ASPRS code " << code;

  r = run_binary("terraseg-infer", {"--input", d.file("points.las"), "--output", d.file("pred.las")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("points sampled from a mesh: the floating-ground test is off"), std::string::npos) << r.err;
  PointCloud pred = read_cloud(d.file("pred.las"));
  ASSERT_EQ(pred.size(), pts.size());
  const ExtraDim* fi = pred.find_extra("face_index");
  ASSERT_NE(fi, nullptr) << "face_index must survive terraseg-infer";

  r = run_binary("terraseg-mesh-label", {"--mesh-config", cfg, d.file("city.ply"), d.file("pred.las"),
                                         d.file("out/city"), "--output", "ply", "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  MeshReadOptions ro;
  ro.require_textures = false;
  Mesh truth_mesh = read_mesh(d.file("city.ply"), ro), back = read_mesh(d.file("out/city.ply"), ro);
  ASSERT_EQ(back.face_count(), truth_mesh.face_count());
  const FaceProperty* lab = back.find_face_property("label");
  ASSERT_NE(lab, nullptr);
  // every face voted by points carries the majority predicted code of its points
  std::vector<std::map<int, int>> votes(back.face_count());
  for (size_t i = 0; i < pred.size(); ++i) votes[size_t(fi->values[i])][pred.classification[i]]++;
  size_t voted = 0;
  for (size_t f = 0; f < votes.size(); ++f) {
    if (votes[f].empty()) continue;
    ++voted;
    int best = -1, bn = 0;
    for (const auto& [code, n] : votes[f])
      if (n > bn) best = code, bn = n;
    ASSERT_EQ(lab->values[f], best) << "face " << f;
  }
  EXPECT_GT(voted, back.face_count() / 2);

  // scores by point and by face area; the face-area accuracy recomputed from the two labelled meshes
  r = run_binary("terraseg-eval", {"--mesh-config", cfg, "--truth", d.file("points.las"), "--pred", d.file("pred.las"),
                                   "--mesh", d.file("city.ply"), "-q"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double point_acc = number_after(r.out, "\naccuracy "), area_acc = number_after(r.out, "face-area accuracy ");
  ASSERT_GE(point_acc, 0) << r.out;
  ASSERT_GE(area_acc, 0) << r.out;
  MeshLabelSourceConfig sum;
  sum.source = "property";
  sum.map = {"0=1", "1=2", "2=5", "3=6", "4=9", "5=64", "6=65"};
  const auto truth_faces = face_label_codes(truth_mesh, sum, "city.ply");
  double area = 0, agree = 0;
  for (size_t f = 0; f < truth_faces.size(); ++f) {
    const int t = truth_faces[f];
    if (votes[f].empty() || (t != 2 && t != 5 && t != 6)) continue;
    const int p = lab->values[f] == 3 || lab->values[f] == 4 ? 5 : lab->values[f];  // tree codes 3-5
    area += truth_mesh.face_area(f);
    agree += p == t ? truth_mesh.face_area(f) : 0.0;
  }
  EXPECT_NEAR(area_acc, agree / area, 1e-3) << r.out;
  EXPECT_GT(area_acc, 1.0 / 3.0) << "no better than chance over three classes:\n" << r.out;
}
