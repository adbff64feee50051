// Runs another program and waits for it: no shell (arguments are passed as
// they are), stdout discarded, stderr kept. For a step whose work belongs to
// another terraseg binary (terraseg-fuse asks terraseg-infer for the model's
// ground, so that the fusion binary links no LibTorch).
#pragma once
#include <string>
#include <vector>

namespace terraseg {

struct ProcessResult {
  int exit_code = -1;  // the program's exit status; 128 + N when killed by signal N
  std::string err;     // what it wrote on stderr
};

// Runs `program` (a path) with `args`; its stderr goes through `stderr_file`
// (created, then read back). Throws terraseg::Error when it cannot start.
ProcessResult run_process(const std::string& program, const std::vector<std::string>& args,
                          const std::string& stderr_file);

// The path of a terraseg binary installed beside the running one
// (/proc/self/exe's folder), e.g. sibling_binary("terraseg-infer").
std::string sibling_binary(const std::string& name);

}  // namespace terraseg
