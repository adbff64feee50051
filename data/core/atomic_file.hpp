// Write-then-rename: outputs never exist half-written.
//   AtomicFile out(path);            // picks "<path>.tmp-<pid>-<n>" beside it
//   write everything to out.temp_path();
//   out.commit();                    // rename onto path
// If commit() is never reached (exception), the destructor removes the temp.
#pragma once
#include <string>

namespace terraseg {

class AtomicFile {
 public:
  explicit AtomicFile(std::string final_path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::string& temp_path() const { return temp_; }
  const std::string& final_path() const { return final_; }
  // Renames temp onto final; throws terraseg::Error on failure.
  void commit();
  bool committed() const { return committed_; }

 private:
  std::string final_;
  std::string temp_;
  bool committed_ = false;
};

}  // namespace terraseg
