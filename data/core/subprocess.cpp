#include "data/core/subprocess.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "data/core/error.hpp"

extern char** environ;

namespace terraseg {

int start_process(const std::string& program, const std::vector<std::string>& args, const std::string& stderr_file,
                  const std::vector<std::string>* env) {
  std::vector<std::string> all{program};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_copy = env ? *env : std::vector<std::string>();
  std::vector<char*> envp;
  for (auto& e : env_copy) envp.push_back(e.data());
  envp.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, stderr_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, program.c_str(), &fa, nullptr, argv.data(), env ? envp.data() : environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw Error(program, std::string("cannot run: ") + std::strerror(rc));
  return int(pid);
}

int wait_process(int pid, const std::string& program) {
  int status = 0;
  while (waitpid(pid_t(pid), &status, 0) < 0)
    if (errno != EINTR) throw Error(program, std::string("waiting for it failed: ") + std::strerror(errno));
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

ProcessResult run_process(const std::string& program, const std::vector<std::string>& args,
                          const std::string& stderr_file) {
  ProcessResult r;
  r.exit_code = wait_process(start_process(program, args, stderr_file), program);
  std::ifstream is(stderr_file);
  std::ostringstream ss;
  ss << is.rdbuf();
  r.err = ss.str();
  return r;
}

std::string running_binary_folder() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : self.parent_path().string();
}

std::string sibling_binary(const std::string& name) {
  const std::string dir = running_binary_folder();
  if (dir.empty()) throw Error("/proc/self/exe", "cannot find the running binary's folder");
  return (std::filesystem::path(dir) / name).string();
}

}  // namespace terraseg
