#include "data/core/log.hpp"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace terraseg::log {
namespace {
std::atomic<bool> g_quiet{false};
std::mutex g_mutex;
}  // namespace

void set_quiet(bool q) { g_quiet = q; }
bool quiet() { return g_quiet; }

void info(const std::string& msg) {
  if (g_quiet) return;
  std::lock_guard<std::mutex> lock(g_mutex);
  std::fprintf(stderr, "terraseg: %s\n", msg.c_str());
}

void warn(const std::string& msg) {
  std::lock_guard<std::mutex> lock(g_mutex);
  std::fprintf(stderr, "terraseg: warning: %s\n", msg.c_str());
}

Progress::Progress(std::string label, uint64_t total)
    : label_(std::move(label)), total_(total), start_(std::chrono::steady_clock::now()), last_(start_) {}

Progress::~Progress() { finish(); }

void Progress::add(uint64_t n) {
  std::lock_guard<std::mutex> lock(g_mutex);
  done_ += n;
  print(false);
}

void Progress::set(uint64_t d) {
  std::lock_guard<std::mutex> lock(g_mutex);
  done_ = d;
  print(false);
}

void Progress::finish() {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (finished_) return;
  finished_ = true;
  print(true);
}

void Progress::print(bool final_line) {
  if (g_quiet) return;
  auto now = std::chrono::steady_clock::now();
  if (!final_line && now - last_ < std::chrono::milliseconds(250)) return;
  last_ = now;
  double secs = std::chrono::duration<double>(now - start_).count();
  if (total_ > 0) {
    double pct = 100.0 * static_cast<double>(done_) / static_cast<double>(total_);
    std::fprintf(stderr, "\rterraseg: %s %5.1f%% (%llu/%llu) %.1fs%s", label_.c_str(), pct > 100 ? 100.0 : pct,
                 static_cast<unsigned long long>(done_), static_cast<unsigned long long>(total_), secs,
                 final_line ? "\n" : "");
  } else {
    std::fprintf(stderr, "\rterraseg: %s %llu %.1fs%s", label_.c_str(), static_cast<unsigned long long>(done_), secs,
                 final_line ? "\n" : "");
  }
  std::fflush(stderr);
}

}  // namespace terraseg::log
