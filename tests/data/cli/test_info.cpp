// terraseg-info on every file of ../shared/data/real: exact point counts and
// class histograms (measured), checked also against the rounded figures of
// ../shared/data/README.md; autzen reports feet; bad files exit non-zero
// with one line naming the file.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <set>

#include "data/core/json.hpp"
#include "data/test_io_util.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::test;

namespace {

struct Info {
  int exit_code = -1;
  uint64_t points = 0;
  std::map<int, uint64_t> classes;
  std::string json, err;
};

Info info(const std::string& file) {
  RunResult r = run_binary("terraseg-info", {"--json", "--quiet", file});
  Info i;
  i.exit_code = r.exit_code;
  i.json = r.out;
  i.err = r.err;
  if (i.exit_code != 0) return i;
  const terraseg::Json j = terraseg::parse_json(r.out, file);
  i.points = j.at("point_count").get<uint64_t>();
  for (const auto& [cls, n] : j.at("classes").items()) i.classes[std::stoi(cls)] = n.get<uint64_t>();
  return i;
}

struct Expected {
  const char* file;
  uint64_t points;
  std::map<int, uint64_t> classes;
};

// Measured with terraseg-info (exact). Sums per README group are checked below.
const std::vector<Expected> kExpected = {
    {"delft/ahn3_delft_2.las", 208432, {{1, 86308}, {2, 87130}, {6, 33312}, {9, 568}, {26, 1114}}},
    {"isprs/samp11.las", 38010, {{1, 16224}, {2, 21786}}},
    {"isprs/samp12.las", 52119, {{1, 25428}, {2, 26691}}},
    {"montpellier/77050_627755.las", 73355, {{1, 1344}, {2, 13881}, {3, 187}, {4, 1190}, {5, 29514}, {6, 27239}}},
    {"montpellier/77050_627760.las", 56035, {{1, 4783}, {2, 33568}, {3, 379}, {4, 933}, {5, 12154}, {6, 4148}, {64, 70}}},
    {"montpellier/77055_627755.las", 72770, {{1, 2264}, {2, 39468}, {3, 682}, {4, 729}, {5, 5152}, {6, 24362}, {64, 113}}},
    {"montpellier/77055_627760.las", 60653, {{1, 581}, {2, 22343}, {3, 2497}, {4, 2449}, {5, 17875}, {6, 14908}}},
    {"montpellier/77060_627755.las", 83518, {{1, 4436}, {2, 32663}, {3, 2347}, {4, 3335}, {5, 19871}, {6, 20839}, {64, 27}}},
    {"montpellier/77060_627760.las", 59606, {{1, 3195}, {2, 21975}, {3, 1811}, {4, 2184}, {5, 12582}, {6, 17859}}},
    {"montpellier_dense/mnx_bat.las", 137379, {{1, 2430}, {2, 33888}, {3, 17836}, {4, 5179}, {5, 60410}, {6, 17636}}},
    {"montpellier_dense/mnx_bridge.las", 249582,
     {{1, 4508}, {2, 105034}, {3, 11722}, {4, 14753}, {5, 77555}, {9, 24}, {17, 10542}, {65, 1419}, {66, 24006}, {67, 19}}},
    {"montpellier_dense/mnx_crop_1.las", 210582,
     {{1, 1405}, {2, 126450}, {3, 1163}, {4, 2491}, {5, 66454}, {6, 12122}, {65, 497}}},
    {"montpellier_dense/mnx_crop_2.las", 221565,
     {{1, 223}, {2, 64856}, {3, 6540}, {4, 9106}, {5, 125650}, {9, 14940}, {65, 250}}},
    {"rgb/autzen_trim.las", 110000, {{1, 83893}, {2, 26107}}},
    {"rgb/lidarprod_870000_6618000.las", 70840, {{1, 29593}, {2, 34316}, {6, 6494}, {208, 427}, {214, 10}}},
    {"rgb/redrocks_drone_photogrammetry.ply", 43041, {}},
    {"rgb/sample_c.las", 14408, {{2, 1368}, {3, 93}, {4, 29}, {5, 7}, {6, 12525}, {11, 2}, {14, 45}, {31, 339}}},
    {"sparse/semis_2021_0382_6565.las", 218731,
     {{1, 9218}, {2, 109483}, {3, 2299}, {4, 5952}, {5, 42105}, {6, 49553}, {9, 1}, {17, 24}, {65, 89}, {67, 7}}},
    {"stbarth/stbarth_100m.las", 249120, {{1, 114784}, {2, 30825}, {5, 49196}, {6, 54277}, {7, 38}}},
    {"toronto/ttp_2015.las", 89815, {{2, 45955}, {3, 25416}, {4, 656}, {5, 17788}}},
    {"toronto/ttp_2023.las", 81515, {{1, 37966}, {2, 41915}, {7, 37}, {9, 1592}, {18, 5}}},
    {"regions/corsica_1216477_6051706.las", 30392, {{1, 3}, {2, 25133}, {3, 177}, {4, 307}, {5, 343}, {9, 4425}, {65, 4}}},
    {"regions/mississippi_mvk_thin_usft.las", 6280, {{1, 129}, {2, 1693}, {4, 141}, {5, 578}, {9, 37}, {12, 3702}}},
    {"regions/pyrenees_698000_6259242.las", 37805,
     {{1, 355}, {2, 22859}, {3, 929}, {4, 1816}, {5, 9974}, {17, 1333}, {65, 539}}},
    {"regions/savoie_semis_2022_0906_6665.las", 64572, {{1, 96}, {2, 4820}, {3, 1192}, {4, 959}, {5, 57505}}},
    {"regions/warsaw_small.las", 3000, {{0, 433}, {2, 1381}, {3, 257}, {4, 27}, {5, 902}}},
};

// A figure as the README writes it: value with the half-unit of its last digit.
struct Rounded {
  std::vector<const char*> files;  // summed over these
  std::vector<int> codes;          // empty: point count; else summed class counts
  uint64_t value;
  uint64_t tol;
};
const std::vector<Rounded> kReadme = {
    {{"montpellier/77050_627755.las", "montpellier/77050_627760.las", "montpellier/77055_627755.las",
      "montpellier/77055_627760.las", "montpellier/77060_627755.las", "montpellier/77060_627760.las"},
     {}, 405937, 0},
    {{"montpellier/77050_627755.las", "montpellier/77050_627760.las", "montpellier/77055_627755.las",
      "montpellier/77055_627760.las", "montpellier/77060_627755.las", "montpellier/77060_627760.las"},
     {2}, 164000, 500},
    {{"montpellier/77050_627755.las", "montpellier/77050_627760.las", "montpellier/77055_627755.las",
      "montpellier/77055_627760.las", "montpellier/77060_627755.las", "montpellier/77060_627760.las"},
     // README says "3/4/5:130k", which contradicts its own total: 164k + 130k + 109k + 17k = 420k
     // > 405,937 points. The classes add up with 115,871 (163,898 + 115,871 + 109,355 + 16,603 +
     // 210 class-64 = 405,937), so that is what is asserted; reported to the lead.
     {3, 4, 5}, 116000, 500},
    {{"montpellier/77050_627755.las", "montpellier/77050_627760.las", "montpellier/77055_627755.las",
      "montpellier/77055_627760.las", "montpellier/77060_627755.las", "montpellier/77060_627760.las"},
     {6}, 109000, 500},
    {{"montpellier/77050_627755.las", "montpellier/77050_627760.las", "montpellier/77055_627755.las",
      "montpellier/77055_627760.las", "montpellier/77060_627755.las", "montpellier/77060_627760.las"},
     {1}, 17000, 500},
    {{"montpellier_dense/mnx_bat.las", "montpellier_dense/mnx_crop_1.las", "montpellier_dense/mnx_crop_2.las",
      "montpellier_dense/mnx_bridge.las"},
     {}, 819108, 0},
    {{"montpellier_dense/mnx_bat.las"}, {2}, 34000, 500},
    {{"montpellier_dense/mnx_bat.las"}, {3, 4, 5}, 83000, 500},
    {{"montpellier_dense/mnx_bat.las"}, {6}, 18000, 500},
    {{"montpellier_dense/mnx_crop_1.las"}, {6}, 12000, 500},
    {{"montpellier_dense/mnx_crop_2.las"}, {9}, 15000, 500},
    {{"montpellier_dense/mnx_bridge.las"}, {17}, 10500, 50},
    {{"sparse/semis_2021_0382_6565.las"}, {}, 218731, 0},
    {{"sparse/semis_2021_0382_6565.las"}, {2}, 109000, 500},
    {{"sparse/semis_2021_0382_6565.las"}, {3, 4, 5}, 50000, 500},
    {{"sparse/semis_2021_0382_6565.las"}, {6}, 50000, 500},
    {{"stbarth/stbarth_100m.las"}, {}, 249120, 0},
    {{"stbarth/stbarth_100m.las"}, {1}, 115000, 500},
    {{"stbarth/stbarth_100m.las"}, {2}, 31000, 500},
    {{"stbarth/stbarth_100m.las"}, {5}, 49000, 500},
    {{"stbarth/stbarth_100m.las"}, {6}, 54000, 500},
    {{"delft/ahn3_delft_2.las"}, {}, 208432, 0},
    {{"delft/ahn3_delft_2.las"}, {2}, 87000, 500},
    {{"delft/ahn3_delft_2.las"}, {6}, 33000, 500},
    {{"delft/ahn3_delft_2.las"}, {1}, 86000, 500},
    {{"isprs/samp11.las"}, {}, 38010, 0},
    {{"isprs/samp12.las"}, {}, 52119, 0},
    {{"toronto/ttp_2015.las"}, {}, 89815, 0},
    {{"toronto/ttp_2023.las"}, {}, 81515, 0},
    {{"rgb/sample_c.las"}, {}, 14408, 0},
    {{"rgb/sample_c.las"}, {6}, 12500, 50},
    {{"rgb/sample_c.las"}, {2}, 1400, 50},
    {{"rgb/autzen_trim.las"}, {}, 110000, 0},
    {{"rgb/autzen_trim.las"}, {1}, 84000, 500},
    {{"rgb/autzen_trim.las"}, {2}, 26000, 500},
    {{"rgb/lidarprod_870000_6618000.las"}, {}, 70840, 0},
    {{"rgb/lidarprod_870000_6618000.las"}, {1}, 30000, 500},
    {{"rgb/lidarprod_870000_6618000.las"}, {2}, 34000, 500},
    {{"rgb/lidarprod_870000_6618000.las"}, {6}, 6500, 50},
    {{"rgb/redrocks_drone_photogrammetry.ply"}, {}, 43000, 500},
    {{"regions/savoie_semis_2022_0906_6665.las"}, {}, 64572, 0},
    {{"regions/savoie_semis_2022_0906_6665.las"}, {2}, 4800, 50},
    {{"regions/savoie_semis_2022_0906_6665.las"}, {3, 4, 5}, 59700, 50},
    {{"regions/corsica_1216477_6051706.las"}, {}, 30392, 0},
    {{"regions/corsica_1216477_6051706.las"}, {2}, 25000, 500},
    {{"regions/corsica_1216477_6051706.las"}, {9}, 4400, 50},
    {{"regions/corsica_1216477_6051706.las"}, {3, 4, 5}, 800, 50},
    {{"regions/pyrenees_698000_6259242.las"}, {}, 37805, 0},
    {{"regions/pyrenees_698000_6259242.las"}, {2}, 22900, 50},
    {{"regions/pyrenees_698000_6259242.las"}, {3, 4, 5}, 12700, 50},
    {{"regions/pyrenees_698000_6259242.las"}, {17}, 1300, 50},
    {{"regions/mississippi_mvk_thin_usft.las"}, {}, 6280, 0},
    {{"regions/mississippi_mvk_thin_usft.las"}, {2}, 1700, 50},
    {{"regions/mississippi_mvk_thin_usft.las"}, {4, 5}, 700, 50},
    {{"regions/mississippi_mvk_thin_usft.las"}, {12}, 3700, 50},
    {{"regions/warsaw_small.las"}, {}, 3000, 0},
    {{"regions/warsaw_small.las"}, {0}, 433, 0},
    {{"regions/warsaw_small.las"}, {2}, 1400, 50},
    {{"regions/warsaw_small.las"}, {3, 4, 5}, 1200, 50},
};
// Classes the README says are present (counts not given).
const std::vector<std::pair<const char*, std::vector<int>>> kPresent = {
    {"montpellier/77050_627760.las", {64}},
    {"delft/ahn3_delft_2.las", {9, 26}},
    {"isprs/samp11.las", {1, 2}},
    {"isprs/samp12.las", {1, 2}},
    {"toronto/ttp_2015.las", {2, 3, 4, 5}},
    {"toronto/ttp_2023.las", {1, 2, 7, 9, 18}},
    {"rgb/lidarprod_870000_6618000.las", {208, 214}},
};

}  // namespace

TEST(Info, EveryRealFileMatchesCountsAndHistograms) {
  TERRASEG_REQUIRE_REAL_DATA();
  const std::string dir = real_data_dir();
  std::vector<std::string> files;
  // laz/ holds third-party LAS twins of LAZ files, whose README gives no figures: the LAZ
  // tests compare them record by record with their compressed twins instead.
  for (const auto& ext : {".las", ".ply"})
    for (const auto& p : files_with_ext(dir, ext))
      if (std::filesystem::relative(p, dir).string().rfind("laz/", 0) != 0) files.push_back(p);
  std::set<std::string> expected_files;
  for (const auto& e : kExpected) expected_files.insert(e.file);
  std::set<std::string> seen;
  std::map<std::string, Info> got;
  for (const auto& f : files) {
    std::string rel = std::filesystem::relative(f, dir).string();
    SCOPED_TRACE(rel);
    Info i = info(f);
    ASSERT_EQ(i.exit_code, 0) << i.err;
    EXPECT_TRUE(expected_files.count(rel)) << "new real file without expected figures";
    seen.insert(rel);
    got[rel] = i;
  }
  EXPECT_EQ(seen, expected_files);
  for (const auto& e : kExpected) {
    SCOPED_TRACE(e.file);
    ASSERT_TRUE(got.count(e.file));
    EXPECT_EQ(got[e.file].points, e.points);
    EXPECT_EQ(got[e.file].classes, e.classes);
  }
  for (const auto& r : kReadme) {
    uint64_t sum = 0;
    for (const char* f : r.files) {
      const Info& i = got[f];
      if (r.codes.empty())
        sum += i.points;
      else
        for (int c : r.codes) sum += i.classes.count(c) ? i.classes.at(c) : 0;
    }
    uint64_t diff = sum > r.value ? sum - r.value : r.value - sum;
    EXPECT_LE(diff, r.tol) << r.files[0] << (r.codes.empty() ? " points" : " class " + std::to_string(r.codes[0]))
                           << ": measured " << sum << ", README " << r.value;
  }
  for (const auto& [f, codes] : kPresent)
    for (int c : codes) EXPECT_TRUE(got[f].classes.count(c)) << f << " class " << c;

  // Units and colour.
  const std::string& autzen = got["rgb/autzen_trim.las"].json;
  EXPECT_NE(autzen.find("\"horizontal_units\": \"foot\""), std::string::npos) << autzen;
  EXPECT_NE(autzen.find("\"vertical_units\": \"foot\""), std::string::npos);
  EXPECT_NE(autzen.find("\"rgb\": {\"present\": true, \"nonzero\": true"), std::string::npos);
  const std::string& mont = got["montpellier/77050_627755.las"].json;
  EXPECT_NE(mont.find("\"epsg\": 2154"), std::string::npos);
  EXPECT_NE(mont.find("\"horizontal_units\": \"metre\""), std::string::npos);
  EXPECT_NE(mont.find("\"rgb\": {\"present\": true, \"nonzero\": false"), std::string::npos) << "README: fields present, all zero";
  EXPECT_NE(got["montpellier_dense/mnx_bat.las"].json.find("\"rgb\": {\"present\": false"), std::string::npos);
  EXPECT_NE(got["toronto/ttp_2015.las"].json.find("\"epsg\": 26917"), std::string::npos);
  EXPECT_NE(got["rgb/sample_c.las"].json.find("\"rgb\": {\"present\": true, \"nonzero\": true"), std::string::npos);
  EXPECT_NE(got["rgb/redrocks_drone_photogrammetry.ply"].json.find("\"rgb\": {\"present\": true, \"nonzero\": true"),
            std::string::npos);
  EXPECT_NE(got["montpellier_dense/mnx_crop_2.las"].json.find("\"extra_dims\": [{"), std::string::npos);
  // Version and format.
  EXPECT_NE(got["stbarth/stbarth_100m.las"].json.find("\"version\": \"1.2\""), std::string::npos);
  EXPECT_NE(got["stbarth/stbarth_100m.las"].json.find("\"point_format\": 1"), std::string::npos);
  EXPECT_NE(got["rgb/lidarprod_870000_6618000.las"].json.find("\"point_format\": 8"), std::string::npos);
}

TEST(Info, HumanTextReportsFeet) {
  TERRASEG_REQUIRE_REAL_DATA();
  RunResult r = run_binary("terraseg-info", {real_file("rgb/autzen_trim.las")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("points:        110000"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("horizontal foot"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("las 1.2, point format 3"), std::string::npos) << r.out;
}

TEST(Info, BadFilesAndCorruptLazExitNonZeroWithOneLine) {
  TempDir t;
  std::vector<std::string> bad;
  if (!real_data_dir().empty()) {  // a LAZ cut short
    const std::string z = slurp_file(real_file("laz/77050_627755.laz"));
    spit_file(t.file("cut.laz"), z.substr(0, z.size() / 2));
    bad.push_back(t.file("cut.laz"));
  }
  PointCloud c = make_cloud(50, 3);
  write_cloud(c, t.file("good.las"));
  std::string good = slurp_file(t.file("good.las"));
  spit_file(t.file("trunc.las"), good.substr(0, good.size() - 11));
  std::string sig = good;
  sig[0] = 'X';
  spit_file(t.file("sig.las"), sig);
  std::string fmt = good;
  fmt[104] = 5;
  spit_file(t.file("fmt.las"), fmt);
  spit_file(t.file("nan.ply"), "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 nan 2\n");
  for (const char* n : {"trunc.las", "sig.las", "fmt.las", "nan.ply", "missing.las"}) bad.push_back(t.file(n));
  for (const auto& f : bad) {
    RunResult r = run_binary("terraseg-info", {"--json", f});
    EXPECT_NE(r.exit_code, 0) << f;
    EXPECT_NE(r.err.find(f), std::string::npos) << r.err;
    std::string e = r.err;
    while (!e.empty() && e.back() == '\n') e.pop_back();
    EXPECT_EQ(e.find('\n'), std::string::npos) << "more than one line: " << r.err;
    if (f.find(".laz") != std::string::npos) EXPECT_NE(r.err.find("LAZ"), std::string::npos) << r.err;
  }
  // Zero points: reported as 0, exit non-zero.
  write_cloud(c.empty_like(), t.file("zero.las"));
  RunResult z = run_binary("terraseg-info", {"--json", t.file("zero.las")});
  EXPECT_NE(z.exit_code, 0);
  EXPECT_NE(z.out.find("\"point_count\": 0"), std::string::npos) << z.out;
  EXPECT_NE(z.err.find("no points"), std::string::npos) << z.err;
  // Usage error.
  EXPECT_EQ(run_binary("terraseg-info", {}).exit_code, 2);
}
