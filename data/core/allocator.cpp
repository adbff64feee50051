#include "data/core/allocator.hpp"

#if defined(__GLIBC__) && defined(__linux__)
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#endif

namespace terraseg {

bool keep_freed_buffers_for_reuse(size_t reserve_bytes) {
#if defined(__GLIBC__) && defined(__linux__)
  // 32 MiB is glibc's ceiling for the mmap threshold on 64-bit.
  if (mallopt(M_MMAP_THRESHOLD, 32 << 20) != 1 || mallopt(M_TRIM_THRESHOLD, -1) != 1) return false;
  if (reserve_bytes == 0) return true;
  // The next heap extension carries reserve_bytes of padding: force it with a
  // block larger than what the young heap has left, then mark the range.
  if (mallopt(M_TOP_PAD, int(reserve_bytes)) != 1) return false;
  auto* start = static_cast<char*>(sbrk(0));
  void* block = std::malloc(16 << 20);
  auto* end = static_cast<char*>(sbrk(0));
  std::free(block);
  mallopt(M_TOP_PAD, 64 << 20);
  const uintptr_t huge = uintptr_t(2) << 20;
  const uintptr_t lo = (reinterpret_cast<uintptr_t>(start) + huge - 1) & ~(huge - 1);
  const uintptr_t hi = reinterpret_cast<uintptr_t>(end) & ~(huge - 1);
  if (block && start != reinterpret_cast<char*>(-1) && hi > lo)
    madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
  return true;
#else
  (void)reserve_bytes;
  return false;
#endif
}

}  // namespace terraseg
