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

// Starts `program` (a path) with `args` and returns at once: stdout to
// /dev/null, stderr to `stderr_file` (created). `env`: its whole environment
// ("KEY=VALUE" entries); null = this process's. Returns the process id;
// throws terraseg::Error when it cannot start.
int start_process(const std::string& program, const std::vector<std::string>& args, const std::string& stderr_file,
                  const std::vector<std::string>* env = nullptr);

// Waits for a started process; returns its exit status (128 + N when killed by signal N).
int wait_process(int pid, const std::string& program);

// start_process + wait_process, with the stderr file read back.
ProcessResult run_process(const std::string& program, const std::vector<std::string>& args,
                          const std::string& stderr_file);

// The folder of the running binary (/proc/self/exe); "" when it cannot be read.
std::string running_binary_folder();

// The path of a terraseg binary installed beside the running one, e.g.
// sibling_binary("terraseg-infer"); throws when the folder cannot be read.
std::string sibling_binary(const std::string& name);

}  // namespace terraseg
