// Rank plumbing and collectives over c10d (Gloo). See distributed.hpp.
#ifndef USE_C10D_GLOO
#define USE_C10D_GLOO
#endif
#include "train/distributed.hpp"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>
#include <torch/torch.h>

#include <chrono>
#include <cstdlib>

#include "data/core/error.hpp"

namespace terraseg {
namespace {

const char* env(const char* name) {
  const char* v = std::getenv(name);
  return v && *v ? v : nullptr;
}

int env_int(const char* name, int fallback) {
  const char* v = env(name);
  if (!v) return fallback;
  char* end = nullptr;
  long x = std::strtol(v, &end, 10);
  if (end == v || *end != '\0' || x < 0 || x > 1000000)
    throw Error(std::string("environment ") + name, std::string("not a non-negative integer: '") + v + "'");
  return int(x);
}

}  // namespace

DistSetup dist_setup_from_env(const std::string& addr, int port) {
  DistSetup s;
  if (!addr.empty()) s.master_addr = addr;
  if (port > 0) s.master_port = port;
  if (env("WORLD_SIZE") || env("RANK")) {
    s.rank = env_int("RANK", 0);
    s.world_size = env_int("WORLD_SIZE", 1);
    s.source = "RANK/WORLD_SIZE";
  } else if (env("SLURM_NTASKS") && env("SLURM_PROCID")) {
    s.rank = env_int("SLURM_PROCID", 0);
    s.world_size = env_int("SLURM_NTASKS", 1);
    s.source = "SLURM_PROCID/SLURM_NTASKS";
  }
  if (const char* a = env("MASTER_ADDR")) s.master_addr = a;
  s.master_port = env_int("MASTER_PORT", s.master_port);
  if (s.world_size < 1) throw Error(s.source, "world size must be at least 1");
  if (s.rank >= s.world_size)
    throw Error(s.source, "rank " + std::to_string(s.rank) + " is outside world size " + std::to_string(s.world_size));
  if (s.master_port < 1 || s.master_port > 65535)
    throw Error("MASTER_PORT", "port " + std::to_string(s.master_port) + " outside 1..65535");
  return s;
}

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg;
};

ProcessGroup::ProcessGroup(const DistSetup& setup) : setup_(setup) {
  if (setup_.world_size <= 1) return;
  impl_ = std::make_unique<Impl>();
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(setup_.timeout_s * 1000));
  const std::string where = "process group (" + setup_.master_addr + ":" + std::to_string(setup_.master_port) +
                            ", rank " + std::to_string(setup_.rank) + "/" + std::to_string(setup_.world_size) + ")";
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<std::uint16_t>(setup_.master_port);
    so.isServer = setup_.rank == 0;
    so.numWorkers = static_cast<std::size_t>(setup_.world_size);
    so.waitWorkers = true;
    so.timeout = timeout;
    impl_->store = c10::make_intrusive<c10d::TCPStore>(setup_.master_addr, so);
    auto opts = c10d::ProcessGroupGloo::Options::create(timeout);
    // The interface that reaches the master: loopback when the master is local.
    const bool local = setup_.master_addr == "127.0.0.1" || setup_.master_addr == "localhost";
    opts->devices.push_back(local ? c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1")
                                  : c10d::ProcessGroupGloo::createDefaultDevice());
    opts->threads = 1;
    impl_->pg = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, setup_.rank, setup_.world_size, opts);
  } catch (const std::exception& e) {
    throw Error(where, std::string("cannot start: ") + e.what());
  }
}

ProcessGroup::~ProcessGroup() = default;

void ProcessGroup::allreduce_sum(std::vector<at::Tensor>& tensors) {
  if (!distributed() || tensors.empty()) return;
  // One flat buffer: one collective per call, the same summation on every rank.
  std::vector<at::Tensor> flat_parts;
  for (auto& t : tensors) flat_parts.push_back(t.detach().reshape({-1}));
  std::vector<at::Tensor> flat{torch::cat(flat_parts)};
  impl_->pg->allreduce(flat)->wait();
  int64_t at = 0;
  for (auto& t : tensors) {
    const int64_t n = t.numel();
    t.detach().copy_(flat[0].narrow(0, at, n).view(t.sizes()));
    at += n;
  }
}

void ProcessGroup::allreduce_sum(std::vector<double>& values) {
  if (!distributed() || values.empty()) return;
  std::vector<at::Tensor> t{torch::tensor(values, torch::kDouble)};
  impl_->pg->allreduce(t)->wait();
  auto acc = t[0].accessor<double, 1>();
  for (size_t i = 0; i < values.size(); ++i) values[i] = acc[static_cast<int64_t>(i)];
}

void ProcessGroup::broadcast(std::vector<at::Tensor>& tensors) {
  if (!distributed() || tensors.empty()) return;
  std::vector<at::Tensor> flat_parts;
  for (auto& t : tensors) flat_parts.push_back(t.detach().reshape({-1}).to(torch::kDouble));
  std::vector<at::Tensor> flat{torch::cat(flat_parts)};
  impl_->pg->broadcast(flat)->wait();
  int64_t at = 0;
  for (auto& t : tensors) {
    const int64_t n = t.numel();
    t.detach().copy_(flat[0].narrow(0, at, n).view(t.sizes()).to(t.scalar_type()));
    at += n;
  }
}

void ProcessGroup::barrier() {
  if (!distributed()) return;
  impl_->pg->barrier()->wait();
}

}  // namespace terraseg
