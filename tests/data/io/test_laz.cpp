// LAZ decoding and encoding (data/io/laz_*): every real LAZ decodes to the
// records of its upstream LAS twin byte for byte, every written LAZ decodes
// back to the records written, written files are about as small as the
// upstream ones, and corrupt LAZ (a corpus made here, plus seeded random
// truncations and bit flips) gets one-line errors naming the file.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>

#include "data/io/las_io.hpp"
#include "data/io/las_transcode.hpp"
#include "data/io/laz_vlr.hpp"
#include "data/test_io_util.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::test;
namespace fs = std::filesystem;

namespace {

struct Records {
  int format = -1;
  size_t length = 0;
  std::vector<uint8_t> bytes;
};

Records records_of(const std::string& path) {
  las::RecordReader r(path);
  Records out{r.point_format(), r.record_length(), {}};
  out.bytes.resize(static_cast<size_t>(r.count()) * r.record_length());
  r.read(out.bytes.data(), static_cast<size_t>(r.count()));
  return out;
}

// The upstream LAS twin of a LAZ in laz/pairs (x.las) or laz/decoded (x.decoded.las).
std::string twin_of(const std::string& laz) {
  const std::string stem = laz.substr(0, laz.size() - 4);
  return laz.find("/decoded/") != std::string::npos ? stem + ".decoded.las" : stem + ".las";
}

std::vector<std::string> real_laz_files() {
  std::vector<std::string> out;
  for (const char* d : {"laz/pairs", "laz/decoded"}) {
    const std::string dir = real_file(d);
    if (!dir.empty() && fs::is_directory(dir))
      for (const auto& f : files_with_ext(dir, ".laz")) out.push_back(f);
  }
  return out;
}

#define REQUIRE_LAZ_DATA(files)                                                                        \
  do {                                                                                                 \
    if ((files).empty()) GTEST_SKIP() << "no LAZ test data at ../shared/data/real/laz/{pairs,decoded}"; \
  } while (0)

void expect_same_records(const Records& a, const Records& b, const std::string& what) {
  ASSERT_EQ(a.format, b.format) << what;
  ASSERT_EQ(a.length, b.length) << what;
  ASSERT_EQ(a.bytes.size(), b.bytes.size()) << what;
  if (a.bytes != b.bytes) {
    size_t i = 0;
    while (a.bytes[i] == b.bytes[i]) ++i;
    FAIL() << what << ": records differ first in point " << i / a.length << ", byte " << i % a.length;
  }
}

// A cloud whose fields exercise the coders: pulses of 1-5 returns sharing a
// GPS time, two interleaved flight lines, time jumps, scanner channels
// (formats 6-8), runs of equal values and a few extremes.
PointCloud varied_cloud(size_t n, uint32_t seed, int fmt) {
  PointCloud c = make_cloud(n, seed, fmt == 2 || fmt == 3 || fmt == 7 || fmt == 8, fmt == 8,
                            fmt == 1 || fmt == 3 || fmt >= 6);
  std::mt19937 rng(seed);
  double t[2] = {3.0e8, 3.5e8};
  size_t i = 0;
  while (i < n) {
    const int line = (i / 700) % 2;
    t[line] += (rng() % 50 == 0) ? 1e4 : 1e-5 * (1 + rng() % 3);
    const uint8_t returns = static_cast<uint8_t>(1 + rng() % 5);
    for (uint8_t r = 1; r <= returns && i < n; ++r, ++i) {
      c.number_of_returns[i] = returns;
      c.return_number[i] = r;
      if (!c.gps_time.empty()) c.gps_time[i] = t[line];
      if (fmt < 6) c.classification[i] %= 32;
      if (i % 300 < 100) c.intensity[i] = 1000;   // runs of equal values
      if (i % 997 == 0) c.xyz[i].z() = 10000.f;   // outliers
    }
  }
  return c;
}

WriteOptions format_options(int fmt) {
  WriteOptions o;
  o.las_point_format = fmt;
  o.las_version_minor = fmt >= 6 ? 4 : 2;
  return o;
}

}  // namespace

TEST(Laz, RealFilesDecodeToTheirTwinsByteForByte) {
  const std::vector<std::string> files = real_laz_files();
  REQUIRE_LAZ_DATA(files);
  size_t compared = 0;
  for (const auto& laz : files) {
    SCOPED_TRACE(laz);
    expect_same_records(records_of(laz), records_of(twin_of(laz)), laz);
    ++compared;
  }
  const std::string ign = real_file("laz/77050_627755.laz");
  if (fs::exists(ign)) {
    expect_same_records(records_of(ign), records_of(real_file("montpellier/77050_627755.las")), ign);
    ++compared;
  }
  EXPECT_GE(compared, 30u);
}

TEST(Laz, EveryReaderPathReadsLazLikeItsTwin) {
  const std::vector<std::string> files = real_laz_files();
  REQUIRE_LAZ_DATA(files);
  for (const auto& laz : files) {
    SCOPED_TRACE(laz);
    auto a = open_reader(laz);
    auto b = open_reader(twin_of(laz));
    EXPECT_EQ(a->header().format, FileFormat::laz);
    ASSERT_EQ(a->header().point_count, b->header().point_count);
    EXPECT_EQ(a->header().point_format, b->header().point_format);
    EXPECT_EQ(a->header().extra_names, b->header().extra_names);
    PointCloud ca, cb;
    while (a->read(ca, 20000) > 0) {
      ASSERT_EQ(b->read(cb, 20000), ca.size());
      for (size_t i = 0; i < ca.size(); ++i) {
        // same integer grid (the origins may differ by whole steps)
        for (int k = 0; k < 3; ++k)
          ASSERT_EQ(std::llround((ca.origin[k] - cb.origin[k]) / ca.las.scale[k] + ca.xyz[i][k] / ca.las.scale[k]),
                    std::llround(cb.xyz[i][k] / cb.las.scale[k]));
      }
      EXPECT_EQ(ca.classification, cb.classification);
      EXPECT_EQ(ca.intensity, cb.intensity);
      EXPECT_EQ(ca.gps_time, cb.gps_time);
      EXPECT_EQ(ca.rgb, cb.rgb);
      EXPECT_EQ(ca.nir, cb.nir);
      ASSERT_EQ(ca.extra.size(), cb.extra.size());
      for (size_t k = 0; k < ca.extra.size(); ++k) EXPECT_EQ(ca.extra[k].values, cb.extra[k].values);
    }
    EXPECT_EQ(b->read(cb, 1), 0u);
  }
}

TEST(Laz, WrittenLazDecodesBackToTheSameRecordsForEveryFormat) {
  TempDir t;
  for (int fmt : {0, 1, 2, 3, 6, 7, 8}) {
    SCOPED_TRACE("format " + std::to_string(fmt));
    PointCloud c = varied_cloud(5321, 40 + fmt, fmt);
    ExtraDim& e = c.add_extra("height_above_ground", 3, "test");
    e.values.resize(c.size());
    for (size_t i = 0; i < c.size(); ++i) e.values[i] = (i * 7) % 300;
    WriteOptions o = format_options(fmt);
    o.laz_chunk_size = 1000;  // 6 chunks, the last one short
    write_cloud(c, t.file("a.las"), o);
    write_cloud(c, t.file("a.laz"), o);
    const Records las = records_of(t.file("a.las")), laz = records_of(t.file("a.laz"));
    EXPECT_EQ(las.format, fmt);
    expect_same_records(las, laz, "LAS vs LAZ");
    // LAS -> LAZ -> LAS at the record level.
    las::transcode(t.file("a.las"), t.file("b.laz"), nullptr);
    las::transcode(t.file("b.laz"), t.file("b.las"), nullptr);
    expect_same_records(las, records_of(t.file("b.laz")), "transcoded LAZ");
    expect_same_records(las, records_of(t.file("b.las")), "transcoded back to LAS");
    EXPECT_LT(fs::file_size(t.file("b.laz")), fs::file_size(t.file("a.las")));
    // The cloud read back from LAZ equals the one read from LAS.
    PointCloud rl = read_cloud(t.file("a.las")), rz = read_cloud(t.file("a.laz"));
    EXPECT_EQ(rl.xyz, rz.xyz);
    EXPECT_EQ(rl.classification, rz.classification);
    EXPECT_EQ(rl.gps_time, rz.gps_time);
  }
}

TEST(Laz, StreamedWritesZeroAndOnePointFiles) {
  TempDir t;
  PointCloud c = varied_cloud(2500, 7, 7);
  WriteOptions o = format_options(7);
  o.laz_chunk_size = 700;
  {
    auto w = open_writer(t.file("s.laz"), c.empty_like(), o);
    for (size_t a = 0; a < c.size(); a += 333) {  // chunks and writes do not line up
      std::vector<size_t> idx;
      for (size_t i = a; i < std::min(c.size(), a + 333); ++i) idx.push_back(i);
      w->write(c.subset(idx));
    }
    w->close();
  }
  write_cloud(c, t.file("s.las"), o);
  expect_same_records(records_of(t.file("s.las")), records_of(t.file("s.laz")), "streamed");
  // EVLRs after the chunk table.
  {
    PointCloud e = read_cloud(t.file("s.las"));  // with a LAS header, so its records are written
    LasVlr ev;
    ev.user_id = "terraseg_test";
    ev.record_id = 7;
    ev.extended = true;
    ev.data.assign(70000, 3);  // too large for a VLR
    e.las.vlrs.push_back(ev);
    write_cloud(e, t.file("evlr.laz"), o);
    write_cloud(e, t.file("evlr.las"), o);
    expect_same_records(records_of(t.file("evlr.las")), records_of(t.file("evlr.laz")), "with an EVLR");
    const PointCloud back = read_cloud(t.file("evlr.laz"));
    bool found = false;
    for (const auto& v : back.las.vlrs) found |= v.user_id == "terraseg_test" && v.data == ev.data;
    EXPECT_TRUE(found);
  }
  // Zero points.
  write_cloud(c.empty_like(), t.file("zero.laz"), o);
  auto r = open_reader(t.file("zero.laz"));
  EXPECT_EQ(r->header().point_count, 0u);
  PointCloud ch;
  EXPECT_EQ(r->read(ch, 10), 0u);
  // One point, and chunks of one point.
  write_cloud(c.subset({3}), t.file("one.laz"), o);
  EXPECT_EQ(read_cloud(t.file("one.laz")).size(), 1u);
  o.laz_chunk_size = 1;
  write_cloud(c.subset({0, 1, 2, 3, 4}), t.file("ones.laz"), o);
  write_cloud(c.subset({0, 1, 2, 3, 4}), t.file("ones.las"), o);
  expect_same_records(records_of(t.file("ones.las")), records_of(t.file("ones.laz")), "one-point chunks");
}

TEST(Laz, EncodedRealFilesAreNoLargerThanUpstreamPlusTenPercent) {
  const std::vector<std::string> files = real_laz_files();
  REQUIRE_LAZ_DATA(files);
  TempDir t;
  for (const auto& laz : files) {
    SCOPED_TRACE(laz);
    const std::string out = t.file("x.laz");
    las::transcode(twin_of(laz), out, nullptr);
    expect_same_records(records_of(twin_of(laz)), records_of(out), "re-encoded");
    EXPECT_LE(static_cast<double>(fs::file_size(out)), 1.10 * static_cast<double>(fs::file_size(laz)));
  }
}

TEST(Laz, EncoderWritesTheUpstreamChunkBytes) {
  // LASzip 3.4 wrote these with 50,000-point chunks: the same records give the
  // same coded bytes (point data start to the chunk table).
  const std::string a = real_file("laz/pairs/lidR-lasR_Topography_pdf1.laz");
  const std::string b = real_file("laz/decoded/ignplugin_crop_1_pdf6.laz");
  if (a.empty() || !fs::exists(a) || !fs::exists(b)) GTEST_SKIP() << "LAZ test data absent";
  TempDir t;
  for (const auto& laz : {a, b}) {
    SCOPED_TRACE(laz);
    las::transcode(twin_of(laz), t.file("x.laz"), nullptr);
    const std::string up = slurp_file(laz), ours = slurp_file(t.file("x.laz"));
    const uint32_t up_at = peek<uint32_t>(up, 96), our_at = peek<uint32_t>(ours, 96);
    const int64_t up_table = peek<int64_t>(up, up_at), our_table = peek<int64_t>(ours, our_at);
    ASSERT_EQ(up_table - up_at, our_table - our_at);
    EXPECT_TRUE(up.compare(up_at + 8, static_cast<size_t>(up_table - up_at - 8), ours, our_at + 8,
                           static_cast<size_t>(our_table - our_at - 8)) == 0);
  }
}

// ------------------------------------------------------------------ corrupt LAZ

namespace {

std::string one_line_laz_error(const std::string& path) {
  std::string m = error_of([&] {
    auto r = open_reader(path);
    PointCloud c;
    while (r->read(c, 4096) > 0) {
    }
  });
  EXPECT_FALSE(m.empty()) << path << " was read without error";
  EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  EXPECT_NE(m.find(path), std::string::npos) << "error does not name the file: " << m;
  return m;
}

// Offset of the laszip VLR payload in a file written by this writer.
size_t laszip_payload(const std::string& s) {
  size_t p = peek<uint16_t>(s, 94);
  for (uint32_t k = 0; k < peek<uint32_t>(s, 100); ++k) {
    if (s.compare(p + 2, 14, "laszip encoded") == 0) return p + 54;
    p += 54 + peek<uint16_t>(s, p + 20);
  }
  return 0;
}

}  // namespace

TEST(Laz, BadLazCorpusGetsClearErrors) {
  TempDir t;
  WriteOptions o = format_options(1);
  o.laz_chunk_size = 2000;
  write_cloud(varied_cloud(6000, 3, 1), t.file("good.laz"), o);
  const std::string good = slurp_file(t.file("good.laz"));
  const uint32_t at = peek<uint32_t>(good, 96);
  const int64_t table = peek<int64_t>(good, at);
  const size_t vlr = laszip_payload(good);
  ASSERT_GT(vlr, 0u);
  auto variant = [&](const std::string& name, const std::string& bytes) {
    spit_file(t.file(name), bytes);
    return t.file(name);
  };
  struct Case {
    std::string name, bytes, expect;
  };
  std::vector<Case> cases;
  cases.push_back({"truncated.laz", good.substr(0, good.size() / 2), "chunk table"});
  cases.push_back({"no_table.laz", good.substr(0, static_cast<size_t>(table)), "chunk table"});
  std::string s = good;
  patch<int64_t>(s, at, static_cast<int64_t>(good.size()) + 1000);
  cases.push_back({"table_past_end.laz", s, "outside"});
  s = good;
  s[at + 8 + 28 + 500] ^= 0x10;  // inside the coded stream of chunk 0
  cases.push_back({"bitflip.laz", s, "corrupt"});
  s = good;
  s[at + 8 + 28 + 6000] ^= 0x01;
  cases.push_back({"bitflip2.laz", s, "corrupt"});
  s = good;
  patch<uint16_t>(s, vlr, 7);
  cases.push_back({"compressor.laz", s, "compressor"});
  s = good;
  patch<uint16_t>(s, vlr + 34 + 4, 1);  // POINT10 version 1
  cases.push_back({"version.laz", s, "version"});
  s = good;
  patch<uint16_t>(s, vlr + 34, 42);  // unknown item type
  cases.push_back({"item.laz", s, "item"});
  s = good;
  patch<uint32_t>(s, 107, 6001);
  cases.push_back({"count_plus.laz", s, "point count"});
  s = good;
  patch<uint32_t>(s, 107, 3999);
  cases.push_back({"count_minus.laz", s, "point count"});
  s = good;
  s[static_cast<size_t>(table) + 12] ^= 0x55;  // chunk table entries
  cases.push_back({"table_bits.laz", s, "LAZ"});
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string path = variant(c.name, c.bytes);
    const std::string m = one_line_laz_error(path);
    EXPECT_NE(m.find(c.expect), std::string::npos) << m;
    // No partial output from a record-level copy either.
    EXPECT_FALSE(error_of([&] { las::transcode(path, t.file("out.las"), nullptr); }).empty());
    EXPECT_FALSE(fs::exists(t.file("out.las")));
  }
}

TEST(Laz, SeededTruncationsAndBitFlipsNeverCrash) {
  TempDir t;
  struct Seed {
    std::string bytes;
    Records records;
    std::vector<std::pair<uint64_t, uint64_t>> coded;  // coded bytes of each chunk (past its raw record)
  };
  std::vector<Seed> seeds;
  for (int fmt : {3, 8}) {
    WriteOptions o = format_options(fmt);
    o.laz_chunk_size = 400;
    const std::string p = t.file("seed" + std::to_string(fmt) + ".laz");
    write_cloud(varied_cloud(1200, 11, fmt), p, o);
    Seed sd{slurp_file(p), records_of(p), {}};
    const laz::LaszipVlr v = laz::parse_laszip_vlr(
        std::vector<uint8_t>(sd.bytes.begin() + static_cast<long>(laszip_payload(sd.bytes)), sd.bytes.end()), fmt,
        static_cast<int>(sd.records.length), p);
    std::FILE* f = std::fopen(p.c_str(), "rb");
    const laz::ChunkTable ct = laz::read_chunk_table(f, p, sd.bytes.size(), peek<uint32_t>(sd.bytes, 96), 1200, v);
    std::fclose(f);
    for (size_t i = 0; i < ct.start.size(); ++i) sd.coded.push_back({ct.start[i] + 100, ct.start[i] + ct.bytes[i]});
    seeds.push_back(std::move(sd));
  }
  std::mt19937 rng(20261215);
  // A fixed number of runs (deterministic for the seed), with a time cap for slow machines.
  const size_t max_runs = std::getenv("TERRASEG_LAZ_FUZZ_RUNS") ? std::strtoul(std::getenv("TERRASEG_LAZ_FUZZ_RUNS"), nullptr, 10) : 300;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  size_t runs = 0, errors = 0, flips_in_chunks = 0, silent = 0;
  const std::string path = t.file("fuzz.laz");
  while (std::chrono::steady_clock::now() < until && runs < max_runs) {
    const Seed& sd = seeds[runs % seeds.size()];
    std::string s = sd.bytes;
    bool in_chunk = false;
    if (rng() % 3 == 0) {
      s.resize(rng() % s.size());
    } else {
      const int flips = 1 + static_cast<int>(rng() % 3);
      const size_t from = rng() % 4 == 0 ? 0 : peek<uint32_t>(s, 96);
      for (int k = 0; k < flips; ++k) {
        const size_t pos = from + rng() % (s.size() - from);
        s[pos] ^= static_cast<char>(1 << (rng() % 8));
        for (const auto& c : sd.coded) in_chunk |= flips == 1 && pos >= c.first && pos < c.second;
      }
    }
    spit_file(path, s);
    std::string m;
    try {
      auto r = open_reader(path);
      PointCloud c;
      while (r->read(c, 1000) > 0) {
      }
    } catch (const Error& e) {
      m = e.what();
    }
    if (!m.empty()) {
      ++errors;
      EXPECT_EQ(m.find('\n'), std::string::npos) << m;
      EXPECT_NE(m.find(path), std::string::npos) << m;
    }
    if (in_chunk) {
      ++flips_in_chunks;
      if (m.empty() && records_of(path).bytes != sd.records.bytes) ++silent;
    }
    ++runs;
  }
  std::printf("[ fuzz ] %zu runs, %zu errors, %zu single flips in coded streams, %zu decoded silently to other records\n",
              runs, errors, flips_in_chunks, silent);
  EXPECT_GT(runs, 50u);
  EXPECT_GT(errors, runs / 2);
  // A flip inside a chunk's coded stream is caught by the stream-length
  // checks (as in LASzip: LAZ has no checksum), or leaves the records as they
  // were. Fields that are random noise (RGB, intensity, user data here) code
  // at a fixed cost per symbol, so a flip there can decode to other values
  // in the same number of bytes: about 1 in 8 flips in these files.
  EXPECT_GT(flips_in_chunks, 30u);
  EXPECT_LE(silent * 100, flips_in_chunks * 20) << silent << " silent of " << flips_in_chunks;
}
