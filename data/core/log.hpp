// Progress and logging: everything goes to stderr through here, so that
// set_quiet(true) (the binaries' --quiet) silences all of it.
#pragma once
#include <chrono>
#include <cstdint>
#include <string>

namespace terraseg::log {

void set_quiet(bool quiet);
bool quiet();
// One line to stderr ("terraseg: <msg>") unless quiet.
void info(const std::string& msg);
// Always printed (even when quiet).
void warn(const std::string& msg);

// A progress counter for long steps; prints at most ~4 times a second,
// and only when stderr is not silenced.  Thread-safe `add`.
class Progress {
 public:
  Progress(std::string label, uint64_t total);
  ~Progress();
  void add(uint64_t n);
  void set(uint64_t done);
  void finish();

 private:
  void print(bool final_line);
  std::string label_;
  uint64_t total_;
  uint64_t done_ = 0;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace terraseg::log
