// terraseg-bench-laz [--repeats N] [FORMAT1.laz FORMAT6.laz]
// LAZ decode and encode throughput (data/io/laz_*) beside plain LAS read and
// write of the same points, and the size of the LAZ written against the
// upstream LAZ of the same points. Per file, in the same run:
//   * decode records: las::RecordReader over the LAZ, 1 and all threads;
//     read LAS records of the twin (the same points, uncompressed);
//   * read cloud: read_cloud() of the LAZ and of the LAS twin;
//   * encode: las::transcode(twin.las -> .laz), 1 and all threads, and
//     las::transcode(twin.las -> .las) (plain LAS write of the same records);
//   * write cloud: write_cloud() to .laz and to .las;
//   * sizes: written LAZ, upstream LAZ, LAS twin.
// Medians of N repeats (default 7) of the wall-clock time and of the process
// CPU time (all threads; on a shared, loaded machine the CPU time is the
// steadier figure). Default inputs (run from the repository
// root, or $TERRASEG_REAL_DATA): laz/pairs/lidR-lasR_Topography_pdf1.laz and
// laz/decoded/ignplugin_crop_1_pdf6.laz, with their .las / .decoded.las twins.
#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "data/core/log.hpp"
#include "data/io/io.hpp"
#include "data/io/las_transcode.hpp"

using namespace terraseg;
namespace fs = std::filesystem;

namespace {

double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Median wall-clock seconds and median process CPU seconds (all threads) of f.
struct Timing {
  double wall, cpu;
};
Timing median_timing(int repeats, const std::function<void()>& f) {
  std::vector<double> w, c;
  for (int i = 0; i < repeats; ++i) {
    const auto a = std::chrono::steady_clock::now();
    const double c0 = cpu_now();
    f();
    c.push_back(cpu_now() - c0);
    w.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(w.begin(), w.end());
  std::sort(c.begin(), c.end());
  return {w[w.size() / 2], c[c.size() / 2]};
}

void read_records(const std::string& path) {
  las::RecordReader r(path);
  std::vector<uint8_t> buf(65536 * r.record_length());
  for (uint64_t i = 0; i < r.count(); i += 65536) {
    const size_t k = static_cast<size_t>(std::min<uint64_t>(65536, r.count() - i));
    r.read(buf.data(), k);
  }
}

std::string twin_of(const std::string& laz) {
  const std::string stem = laz.substr(0, laz.size() - 4);
  return fs::exists(stem + ".las") ? stem + ".las" : stem + ".decoded.las";
}

void row(const char* what, Timing t, uint64_t points) {
  const double n = static_cast<double>(points);
  std::printf("| %s | %.1f | %.2f | %.1f | %.2f |\n", what, t.wall * 1e3, n / t.wall / 1e6, t.cpu * 1e3,
              n / t.cpu / 1e6);
}

void bench_file(const std::string& laz, int repeats, const std::string& tmp) {
  const std::string las = twin_of(laz);
  uint64_t n;
  int fmt;
  {
    las::RecordReader r(laz);
    n = r.count();
    fmt = r.point_format();
  }
  const int all = omp_get_max_threads();
  std::printf("\n### %s (point format %d, %llu points, %d threads)\n\n", fs::path(laz).filename().c_str(), fmt,
              static_cast<unsigned long long>(n), all);
  std::printf("| step | wall ms | M points/s (wall) | CPU ms (all threads) | M points per CPU-second |\n|---|---|---|---|---|\n");
  omp_set_num_threads(1);
  row("LAZ decode records, 1 thread", median_timing(repeats, [&] { read_records(laz); }), n);
  omp_set_num_threads(all);
  row("LAZ decode records, all threads", median_timing(repeats, [&] { read_records(laz); }), n);
  row("LAS read records (twin)", median_timing(repeats, [&] { read_records(las); }), n);
  row("LAZ read_cloud", median_timing(repeats, [&] { read_cloud(laz); }), n);
  row("LAS read_cloud (twin)", median_timing(repeats, [&] { read_cloud(las); }), n);
  const std::string out_laz = tmp + "/bench.laz", out_las = tmp + "/bench.las";
  omp_set_num_threads(1);
  row("LAZ encode records, 1 thread", median_timing(repeats, [&] { las::transcode(las, out_laz, nullptr); }), n);
  omp_set_num_threads(all);
  row("LAZ encode records, all threads", median_timing(repeats, [&] { las::transcode(las, out_laz, nullptr); }), n);
  row("LAS write records", median_timing(repeats, [&] { las::transcode(las, out_las, nullptr); }), n);
  const PointCloud c = read_cloud(las);
  row("LAZ write_cloud", median_timing(repeats, [&] { write_cloud(c, tmp + "/cloud.laz"); }), n);
  row("LAS write_cloud", median_timing(repeats, [&] { write_cloud(c, tmp + "/cloud.las"); }), n);
  const double ours = static_cast<double>(fs::file_size(out_laz)), up = static_cast<double>(fs::file_size(laz));
  std::printf("\nsizes: written LAZ %.0f bytes, upstream LAZ %.0f bytes (ratio %.4f), LAS twin %.0f bytes (LAZ = %.1f%% of LAS)\n",
              ours, up, ours / up, static_cast<double>(fs::file_size(las)),
              100.0 * ours / static_cast<double>(fs::file_size(las)));
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 7;
  log::set_quiet(true);
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeats" && i + 1 < argc) repeats = std::max(1, std::atoi(argv[++i]));
    else files.push_back(a);
  }
  if (files.empty()) {
    const char* env = std::getenv("TERRASEG_REAL_DATA");
    const std::string dir = env ? env : "../shared/data/real";
    files = {dir + "/laz/pairs/lidR-lasR_Topography_pdf1.laz", dir + "/laz/decoded/ignplugin_crop_1_pdf6.laz"};
  }
  const std::string tmp = (fs::temp_directory_path() / ("terraseg-bench-laz-" + std::to_string(::getpid()))).string();
  fs::create_directories(tmp);
  try {
    std::printf("terraseg-bench-laz: medians of %d repeats\n", repeats);
    for (const auto& f : files) bench_file(f, repeats, tmp);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    fs::remove_all(tmp);
    return 1;
  }
  fs::remove_all(tmp);
  return 0;
}
