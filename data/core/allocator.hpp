// Allocator settings for runs over large clouds.
#pragma once
#include <cstddef>

namespace terraseg {

// For a process that handles millions of points in many short-lived buffers
// (terraseg-fuse): glibc hands every freed buffer above its mmap threshold
// back to the OS, so the next buffer of that size (a cloud's next transformed
// copy) faults all its pages in again. This serves buffers up to 32 MiB from
// the heap and never trims it, so freed buffers are reused. With
// reserve_bytes > 0 the heap is grown once by that much address space (no
// memory is used until a buffer is written) and marked for transparent huge
// pages: far fewer page faults and TLB misses in the kd-tree searches. Peak
// memory is what is live at once, rounded up to 2 MiB pages where they are
// granted. Returns false (and changes nothing further) off glibc/Linux or
// when glibc refuses a setting.
bool keep_freed_buffers_for_reuse(size_t reserve_bytes = 0);

}  // namespace terraseg
