// Data-parallel training: which process this is, and the collectives the
// trainer needs, over LibTorch's c10d::ProcessGroupGloo on a c10d::TCPStore.
//
// Rank and world size come from the environment:
//   RANK / WORLD_SIZE / MASTER_ADDR / MASTER_PORT   (torchrun's convention), or
//   SLURM_PROCID / SLURM_NTASKS                      (srun; the master address and
//                                                     port come from MASTER_ADDR /
//                                                     MASTER_PORT or the options).
// Without either, the run is one process and no process group is created.
// Rank 0 hosts the TCPStore. All collectives are blocking and must be called
// by every rank in the same order.
#pragma once
#include <memory>
#include <string>
#include <vector>

namespace at {
class Tensor;
}

namespace terraseg {

struct DistSetup {
  int rank = 0, world_size = 1;
  std::string master_addr = "127.0.0.1";
  int master_port = 29500;
  std::string source = "single process";  // which environment gave rank/world
  double timeout_s = 1800;                 // store rendezvous and collective timeout
};

// Reads the environment (see the file comment). `addr` / `port` (when non-empty /
// > 0) are used when the environment names no master. Throws Error on
// inconsistent values (rank outside [0, world), bad port).
DistSetup dist_setup_from_env(const std::string& addr = "", int port = 0);

class ProcessGroup {
 public:
  explicit ProcessGroup(const DistSetup& setup);  // world 1: no-op collectives
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const { return setup_.rank; }
  int world_size() const { return setup_.world_size; }
  bool is_root() const { return setup_.rank == 0; }
  bool distributed() const { return setup_.world_size > 1; }

  // Element-wise sum over ranks, in place (float tensors, contiguous).
  void allreduce_sum(std::vector<at::Tensor>& tensors);
  void allreduce_sum(std::vector<double>& values);
  // Rank 0's values everywhere, in place.
  void broadcast(std::vector<at::Tensor>& tensors);
  void barrier();

 private:
  DistSetup setup_;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace terraseg
