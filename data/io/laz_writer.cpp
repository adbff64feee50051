#include "data/io/laz_writer.hpp"

#include <algorithm>
#include <cstring>

namespace terraseg::laz {

LazRecordWriter::LazRecordWriter(int fmt, size_t record_length, uint32_t chunk_size, int threads)
    : vlr_(laszip_vlr_for(fmt, static_cast<int>(record_length), chunk_size)),
      rec_len_(record_length),
      chunk_size_(std::max<uint32_t>(1, chunk_size)),
      threads_(worker_count(threads, 64)) {
  for (int t = 0; t < threads_; ++t) codecs_.push_back(std::make_unique<ChunkCodec>(vlr_, false));
  coded_.resize(static_cast<size_t>(threads_));
}

LazRecordWriter::~LazRecordWriter() = default;

// Encodes the whole chunks in pending_ (and a last partial one when
// pending_ holds fewer than a chunk at finish), one per worker.
void LazRecordWriter::encode_pending(const Sink& put) {
  if (!started_) {
    const uint8_t zero[8] = {0, 0, 0, 0, 0, 0, 0, 0};  // chunk table offset, patched by the caller
    put(zero, 8);
    bytes_ += 8;
    started_ = true;
  }
  const size_t n = pending_.size() / rec_len_;
  const size_t chunks = (n + chunk_size_ - 1) / chunk_size_;
  for_each_chunk(chunks, std::min<int>(threads_, static_cast<int>(chunks)), [&](size_t k, int w) {
    const size_t a = k * chunk_size_, b = std::min(n, a + chunk_size_);
    coded_[k].clear();
    codecs_[static_cast<size_t>(w)]->encode(pending_.data() + a * rec_len_, b - a, coded_[k]);
  });
  for (size_t k = 0; k < chunks; ++k) {
    const size_t a = k * chunk_size_, b = std::min(n, a + chunk_size_);
    put(coded_[k].data(), coded_[k].size());
    bytes_ += coded_[k].size();
    chunk_points_.push_back(b - a);
    chunk_bytes_.push_back(coded_[k].size());
  }
  pending_.clear();
}

void LazRecordWriter::write(const uint8_t* recs, size_t n, const Sink& put) {
  const size_t group = static_cast<size_t>(chunk_size_) * static_cast<size_t>(threads_) * rec_len_;
  size_t bytes = n * rec_len_;
  while (bytes > 0) {
    const size_t k = std::min(bytes, group - pending_.size());
    pending_.insert(pending_.end(), recs, recs + k);
    recs += k;
    bytes -= k;
    if (pending_.size() == group) encode_pending(put);
  }
}

uint64_t LazRecordWriter::finish(const Sink& put) {
  encode_pending(put);
  const uint64_t table_at = bytes_;
  std::vector<uint8_t> table;
  write_chunk_table(table, chunk_points_, chunk_bytes_, false);
  put(table.data(), table.size());
  bytes_ += table.size();
  return table_at;
}

}  // namespace terraseg::laz
