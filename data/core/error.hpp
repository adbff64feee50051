// terraseg::Error — the one error type: "<file or context>: <what is wrong>".
// Binaries print what() on one line and exit non-zero (see data/cli_util.hpp).
#pragma once
#include <stdexcept>
#include <string>

namespace terraseg {

class Error : public std::runtime_error {
 public:
  Error(const std::string& where, const std::string& what)
      : std::runtime_error(where.empty() ? what : where + ": " + what), where_(where) {}
  const std::string& where() const { return where_; }

 private:
  std::string where_;
};

}  // namespace terraseg
