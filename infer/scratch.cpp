#include "infer/scratch.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <vector>

#include "data/core/error.hpp"
#include "data/core/log.hpp"

namespace fs = std::filesystem;

namespace terraseg {

namespace {
constexpr const char* kPrefix = ".terraseg-infer-";

std::string host_name() {
  char h[256] = {0};
  if (::gethostname(h, sizeof h - 1) != 0) return "unknown";
  return h;
}

// True when nobody holds the folder's lock (its owner is dead): the lock is
// taken and released again.
bool lock_is_free(const fs::path& lock) {
  const int fd = ::open(lock.c_str(), O_RDWR | O_CLOEXEC);
  if (fd < 0) return false;
  const bool free = ::flock(fd, LOCK_EX | LOCK_NB) == 0;
  ::close(fd);  // releases the lock when we took it
  return free;
}

bool older_than(const fs::path& p, std::chrono::seconds age) {
  std::error_code ec;
  const auto t = fs::last_write_time(p, ec);
  return !ec && fs::file_time_type::clock::now() - t > age;
}
}  // namespace

std::string RunScratch::default_parent(const std::string& configured) {
  if (!configured.empty()) return configured;
  const char* t = std::getenv("TMPDIR");
  return (t && *t) ? std::string(t) : std::string("/tmp");
}

int RunScratch::remove_stale(const std::string& parent) {
  int removed = 0;
  std::error_code ec;
  for (fs::directory_iterator it(parent, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path p = it->path();
    if (p.filename().string().rfind(kPrefix, 0) != 0 || !it->is_directory(ec)) continue;
    const fs::path lock = p / "owner.lock";
    const bool dead = fs::exists(lock, ec) ? lock_is_free(lock) : older_than(p, std::chrono::hours(1));
    if (!dead) continue;
    std::error_code rm;
    fs::remove_all(p, rm);
    if (!rm) ++removed;
  }
  return removed;
}

RunScratch::RunScratch(const std::string& configured) {
  const std::string parent = default_parent(configured);
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) throw Error(parent, "scratch folder (--tmp-dir / temp_dir) does not exist");
  if (int n = remove_stale(parent); n > 0)
    log::info("removed " + std::to_string(n) + " scratch folder(s) of dead runs in " + parent);
  std::string tmpl = (fs::path(parent) / (std::string(kPrefix) + "XXXXXX")).string();
  std::vector<char> b(tmpl.begin(), tmpl.end());
  b.push_back('\0');
  if (!::mkdtemp(b.data())) throw Error(parent, "cannot create a scratch folder here (set --tmp-dir)");
  path_ = b.data();
  // Locked under a temporary name, then renamed: no other run can see an
  // unlocked owner.lock (the lock belongs to the inode, it survives the rename).
  const std::string lock = path_ + "/owner.lock", pending = path_ + "/.owner.lock";
  lock_fd_ = ::open(pending.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd_ < 0 || ::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0 || ::rename(pending.c_str(), lock.c_str()) != 0) {
    fs::remove_all(path_, ec);
    throw Error(lock, "cannot lock the scratch folder");
  }
  std::ofstream(path_ + "/owner.pid") << ::getpid() << " " << host_name() << "\n";
}

RunScratch::~RunScratch() {
  std::error_code ec;
  fs::remove_all(path_, ec);
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

}  // namespace terraseg
