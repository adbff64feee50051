// I/O benchmark: LAS read+write throughput on a generated N-point file
// (default 10M, LAS 1.4 point format 6 written by our writer), its ratio to
// `cp` of the same bytes in the same run, and the peak RSS of a process that
// reads the whole file into a PointCloud (and of one that streams it).
//
//   terraseg-bench-io [--points N] [--dir /tmp] [--repeats 3]
//
// Each measured run is a fresh child process (exec of this binary), so its
// getrusage peak RSS is that of the read+write alone. Files are in the page
// cache for every contender (ours and cp alike): this measures CPU cost of
// decoding/encoding against a plain copy, not the disk.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "data/core/error.hpp"
#include "data/io/io.hpp"

using namespace terraseg;
using Clock = std::chrono::steady_clock;

namespace {

double secs(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }
long peak_rss_kb() {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss;
}
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Child modes: print "read_s write_s base_rss_kb read_peak_kb peak_rss_kb points"
// (base = peak RSS before any I/O: the loaded shared libraries).
int child_whole(const std::string& in, const std::string& out) {
  const long base = peak_rss_kb();
  auto t0 = Clock::now();
  PointCloud c = read_cloud(in);
  auto t1 = Clock::now();
  const long read_peak = peak_rss_kb();
  write_cloud(c, out);
  auto t2 = Clock::now();
  std::printf("%.6f %.6f %ld %ld %ld %zu\n", secs(t0, t1), secs(t1, t2), base, read_peak, peak_rss_kb(), c.size());
  return 0;
}
int child_stream(const std::string& in, const std::string& out) {
  const long base = peak_rss_kb();
  auto r = open_reader(in);
  auto w = open_writer(out, r->header().prototype);
  PointCloud chunk;
  size_t n = 0;
  double tr = 0, tw = 0;
  while (true) {
    auto a = Clock::now();
    size_t k = r->read(chunk, 1 << 20);
    auto b = Clock::now();
    tr += secs(a, b);
    if (!k) break;
    w->write(chunk);
    tw += secs(b, Clock::now());
    n += k;
  }
  auto a = Clock::now();
  w->close();
  tw += secs(a, Clock::now());
  const long peak = peak_rss_kb();
  std::printf("%.6f %.6f %ld %ld %ld %zu\n", tr, tw, base, peak, peak, n);
  return 0;
}

struct Run {
  double read_s = 0, write_s = 0;
  long base_kb = 0, read_peak_kb = 0, rss_kb = 0;
  size_t points = 0;
};
Run run_child(const char* self, const char* mode, const std::string& in, const std::string& out) {
  std::string cmd = std::string("'") + self + "' " + mode + " '" + in + "' '" + out + "'";
  std::FILE* p = popen(cmd.c_str(), "r");
  if (!p) throw Error("bench", "cannot start child");
  Run r;
  int got = std::fscanf(p, "%lf %lf %ld %ld %ld %zu", &r.read_s, &r.write_s, &r.base_kb, &r.read_peak_kb, &r.rss_kb,
                        &r.points);
  int rc = pclose(p);
  if (got != 6 || rc != 0) throw Error("bench", std::string("child run failed: ") + mode);
  return r;
}

PointCloud generate(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1000.f), h(0.f, 40.f);
  PointCloud c;
  c.origin = {770000.0, 6277000.0, 30.0};
  c.xyz.resize(n);
  c.intensity.resize(n);
  c.classification.resize(n);
  c.return_number.resize(n);
  c.number_of_returns.resize(n);
  c.flags.resize(n);
  c.user_data.resize(n);
  c.scan_angle.resize(n);
  c.point_source_id.resize(n);
  c.gps_time.resize(n);
  const uint8_t cls[] = {1, 2, 2, 2, 3, 4, 5, 5, 6, 6};
  for (size_t i = 0; i < n; ++i) {
    c.xyz[i] = {u(rng), u(rng), h(rng)};
    c.intensity[i] = static_cast<uint16_t>(rng());
    c.classification[i] = cls[rng() % 10];
    c.number_of_returns[i] = 1 + rng() % 3;
    c.return_number[i] = 1 + rng() % c.number_of_returns[i];
    c.scan_angle[i] = static_cast<int16_t>(static_cast<int>(rng() % 6001) - 3000);
    c.point_source_id[i] = 7;
    c.gps_time[i] = 3.2e8 + i * 2e-6;
  }
  c.crs.wkt = "PROJCS[\"RGF93 v1 / Lambert-93\",UNIT[\"metre\",1],AUTHORITY[\"EPSG\",\"2154\"]]";
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc == 4 && std::string(argv[1]) == "--child-whole") return child_whole(argv[2], argv[3]);
    if (argc == 4 && std::string(argv[1]) == "--child-stream") return child_stream(argv[2], argv[3]);
    size_t n = 10'000'000;
    std::string dir = "/tmp";
    int repeats = 3;
    for (int i = 1; i + 1 < argc; i += 2) {
      std::string a = argv[i];
      if (a == "--points") n = std::stoull(argv[i + 1]);
      else if (a == "--dir") dir = argv[i + 1];
      else if (a == "--repeats") repeats = std::max(1, std::atoi(argv[i + 1]));
      else throw Error("bench", "unknown option " + a);
    }
    const std::string self = "/proc/self/exe";
    char exe[4096];
    ssize_t len = readlink(self.c_str(), exe, sizeof exe - 1);
    if (len <= 0) throw Error("bench", "cannot find own executable");
    exe[len] = 0;
    const std::string base = dir + "/terraseg-bench-io-" + std::to_string(getpid());
    const std::string in = base + "-in.las", out = base + "-out.las", cp_out = base + "-cp.las";
    auto t_start = Clock::now();

    double gen_write_s;
    {
      PointCloud c = generate(n, 42);
      auto a = Clock::now();
      write_cloud(c, in);
      gen_write_s = secs(a, Clock::now());
    }
    const double bytes = static_cast<double>(std::filesystem::file_size(in));
    std::printf("file: %s, %zu points, %.1f MB (LAS 1.4 point format 6); first write %.3f s\n", in.c_str(), n,
                bytes / 1e6, gen_write_s);

    std::vector<double> cp_s, wr_s, wr_rw, st_rw, wr_r, wr_w;
    long rss_whole = 0, rss_stream = 0, rss_read = 0, base_whole = 0, base_stream = 0;
    for (int k = 0; k < repeats; ++k) {
      auto a = Clock::now();
      std::string cmd = "cp '" + in + "' '" + cp_out + "'";
      if (std::system(cmd.c_str()) != 0) throw Error("bench", "cp failed");
      cp_s.push_back(secs(a, Clock::now()));
      std::filesystem::remove(cp_out);

      Run w = run_child(exe, "--child-whole", in, out);
      if (w.points != n) throw Error("bench", "whole read returned a wrong count");
      wr_r.push_back(w.read_s);
      wr_w.push_back(w.write_s);
      wr_rw.push_back(w.read_s + w.write_s);
      rss_whole = std::max(rss_whole, w.rss_kb);
      rss_read = std::max(rss_read, w.read_peak_kb);
      base_whole = std::max(base_whole, w.base_kb);
      std::filesystem::remove(out);

      Run s = run_child(exe, "--child-stream", in, out);
      if (s.points != n) throw Error("bench", "streamed read returned a wrong count");
      st_rw.push_back(s.read_s + s.write_s);
      rss_stream = std::max(rss_stream, s.rss_kb);
      base_stream = std::max(base_stream, s.base_kb);
      std::filesystem::remove(out);
    }
    const double cp = median(cp_s), rw = median(wr_rw), srw = median(st_rw);
    std::printf("repeats: %d (medians below)\n", repeats);
    std::printf("cp of the same bytes:          %.3f s  (%.0f MB/s)\n", cp, bytes / cp / 1e6);
    std::printf("read_cloud (whole):            %.3f s  %.2f Mpts/s\n", median(wr_r), n / median(wr_r) / 1e6);
    std::printf("write_cloud (whole):           %.3f s  %.2f Mpts/s\n", median(wr_w), n / median(wr_w) / 1e6);
    std::printf("read+write (whole):            %.3f s  %.2f Mpts/s  = %.2fx the time of cp\n", rw, n / rw / 1e6, rw / cp);
    std::printf("read+write (streamed, 1M chunks): %.3f s  %.2f Mpts/s  = %.2fx the time of cp\n", srw, n / srw / 1e6,
                srw / cp);
    auto mb = [](long kb) { return kb / 1024.0; };
    std::printf("peak RSS of the child before any I/O (shared libraries): %.1f MB\n", mb(base_whole));
    std::printf("peak RSS, after read_cloud:    %.1f MB; added by the read %.1f MB = %.2fx the file size\n",
                mb(rss_read), mb(rss_read - base_whole), (rss_read - base_whole) * 1024.0 / bytes);
    std::printf("peak RSS, whole read+write:    %.1f MB; added %.1f MB = %.2fx the file size\n", mb(rss_whole),
                mb(rss_whole - base_whole), (rss_whole - base_whole) * 1024.0 / bytes);
    std::printf("peak RSS, streamed read+write: %.1f MB; added %.1f MB = %.2fx the file size\n", mb(rss_stream),
                mb(rss_stream - base_stream), (rss_stream - base_stream) * 1024.0 / bytes);
    std::filesystem::remove(in);
    std::printf("total bench time %.1f s\n", secs(t_start, Clock::now()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "terraseg-bench-io: %s\n", e.what());
    return 1;
  }
  return 0;
}
