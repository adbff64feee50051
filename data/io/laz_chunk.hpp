// One chunk coder for a file's point records: pointwise (formats 0-3) or
// layered (formats 6-8) by the laszip VLR. One instance per thread.
#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "data/io/laz_point10.hpp"
#include "data/io/laz_point14.hpp"
#include "data/io/laz_vlr.hpp"

namespace terraseg::laz {

class ChunkCodec {
 public:
  ChunkCodec(const LaszipVlr& vlr, bool decoder) {
    if (vlr.layered()) layered_ = std::make_unique<LayeredChunkCodec>(vlr, decoder);
    else pointwise_ = std::make_unique<PointwiseChunkCodec>(vlr, decoder);
  }
  size_t record_length() const { return layered_ ? layered_->record_length() : pointwise_->record_length(); }
  // Throws CorruptChunk.
  void decode(const uint8_t* data, size_t size, size_t n, uint8_t* out) {
    if (layered_) layered_->decode(data, size, n, out);
    else pointwise_->decode(data, size, n, out);
  }
  void encode(const uint8_t* recs, size_t n, std::vector<uint8_t>& out) {
    if (layered_) layered_->encode(recs, n, out);
    else pointwise_->encode(recs, n, out);
  }

 private:
  std::unique_ptr<PointwiseChunkCodec> pointwise_;
  std::unique_ptr<LayeredChunkCodec> layered_;
};

// Worker count for `threads` (<= 0: all OpenMP offers) and n tasks.
inline int worker_count(int threads, size_t n) {
#ifdef _OPENMP
  const int avail = threads > 0 ? threads : omp_get_max_threads();
#else
  const int avail = 1;
  (void)threads;
#endif
  return static_cast<int>(std::max<size_t>(1, std::min<size_t>(n, static_cast<size_t>(avail))));
}

// Runs task(i, worker) for i in [0, n) on `workers` threads; the task must
// not throw (chunk coders record their errors instead).
template <class F>
void for_each_chunk(size_t n, int workers, F&& task) {
#ifdef _OPENMP
#pragma omp parallel for num_threads(workers) schedule(dynamic, 1) if (workers > 1)
  for (long i = 0; i < static_cast<long>(n); ++i) task(static_cast<size_t>(i), omp_get_thread_num());
#else
  (void)workers;
  for (size_t i = 0; i < n; ++i) task(i, 0);
#endif
}

}  // namespace terraseg::laz
