// Per-run scratch folders that survive nothing: "<parent>/.terraseg-infer-XXXXXX"
// holds the bucket and label files of one run, an "owner.lock" file the run
// keeps locked (flock) while it lives, and "owner.pid" ("<pid> <host>").
// The kernel drops the lock when the owner dies, also on kill -9, so the next
// run that opens a scratch folder in the same parent removes every folder
// whose lock it can take (remove_stale). Folders without a lock file (older
// builds) are removed once they are an hour old.
#pragma once
#include <string>

namespace terraseg {

class RunScratch {
 public:
  // parent: the configured folder, "" = $TMPDIR, else /tmp (default_parent).
  explicit RunScratch(const std::string& parent);
  ~RunScratch();  // removes the folder and releases the lock
  RunScratch(const RunScratch&) = delete;
  RunScratch& operator=(const RunScratch&) = delete;
  const std::string& path() const { return path_; }

  static std::string default_parent(const std::string& configured);
  // Removes the scratch folders of dead runs in `parent`; returns how many.
  static int remove_stale(const std::string& parent);

 private:
  std::string path_;
  int lock_fd_ = -1;
};

}  // namespace terraseg
