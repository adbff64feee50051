#include "data/io/laz_reader.hpp"

#include <sys/types.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "data/core/error.hpp"

namespace terraseg::laz {
namespace {

constexpr uint64_t kGroupPoints = 1 << 17;          // points decoded per group (all workers)
constexpr uint64_t kMaxChunkBytes = uint64_t(1) << 31;  // decoded size of one chunk

}  // namespace

LazRecordReader::LazRecordReader(std::FILE* f, const std::string& path, uint64_t file_size, uint64_t data_offset,
                                 uint64_t count, const LaszipVlr& vlr, int threads)
    : f_(f), path_(path), vlr_(vlr) {
  table_ = read_chunk_table(f, path, file_size, data_offset, count, vlr);
  for (const auto& it : vlr.items) rec_len_ += it.size;
  for (size_t i = 0; i < table_.points.size(); ++i)
    if (table_.points[i] * rec_len_ > kMaxChunkBytes)
      throw Error(path, "LAZ: chunk " + std::to_string(i) + " claims " + std::to_string(table_.points[i]) +
                            " points, more than one chunk may hold");
  threads_ = worker_count(threads, table_.points.size());
  for (int t = 0; t < threads_; ++t) codecs_.push_back(std::make_unique<ChunkCodec>(vlr, true));
}

LazRecordReader::~LazRecordReader() = default;

void LazRecordReader::rewind() {
  next_chunk_ = 0;
  have_ = used_ = 0;
}

// Decodes the next group of chunks (one per worker at least) into decoded_.
void LazRecordReader::decode_group() {
  const size_t nchunks = table_.points.size();
  if (next_chunk_ >= nchunks) throw Error(path_, "LAZ: read past the last point");
  size_t end = next_chunk_;
  uint64_t points = 0;
  while (end < nchunks && (end == next_chunk_ || points + table_.points[end] <= kGroupPoints ||
                           end - next_chunk_ < static_cast<size_t>(threads_))) {
    points += table_.points[end];
    ++end;
  }
  const uint64_t from = table_.start[next_chunk_], to = table_.start[end - 1] + table_.bytes[end - 1];
  coded_.resize(static_cast<size_t>(to - from));
  if (fseeko(f_, static_cast<off_t>(from), SEEK_SET) != 0 || std::fread(coded_.data(), 1, coded_.size(), f_) != coded_.size())
    throw Error(path_, "LAZ: file is truncated (chunk " + std::to_string(next_chunk_) + " is missing)");
  decoded_.resize(static_cast<size_t>(points * rec_len_));
  std::vector<uint64_t> at(end - next_chunk_ + 1, 0);
  for (size_t i = next_chunk_; i < end; ++i) at[i - next_chunk_ + 1] = at[i - next_chunk_] + table_.points[i];
  std::vector<std::string> errors(end - next_chunk_);
  const size_t first = next_chunk_;
  for_each_chunk(end - first, std::min<int>(threads_, static_cast<int>(end - first)), [&](size_t k, int w) {
    const size_t c = first + k;
    try {
      codecs_[static_cast<size_t>(w)]->decode(coded_.data() + (table_.start[c] - from), table_.bytes[c],
                                              table_.points[c], decoded_.data() + at[k] * rec_len_);
    } catch (const std::exception& e) {
      errors[k] = e.what();
    }
  });
  for (size_t k = 0; k < errors.size(); ++k)
    if (!errors[k].empty())
      throw Error(path_, "LAZ: chunk " + std::to_string(first + k) + " of " + std::to_string(nchunks) +
                             " is corrupt: " + errors[k]);
  next_chunk_ = end;
  have_ = static_cast<size_t>(points);
  used_ = 0;
}

void LazRecordReader::read(uint8_t* dst, size_t n) {
  while (n > 0) {
    if (used_ == have_) decode_group();
    const size_t k = std::min(n, have_ - used_);
    std::memcpy(dst, decoded_.data() + used_ * rec_len_, k * rec_len_);
    used_ += k;
    dst += k * rec_len_;
    n -= k;
  }
}

}  // namespace terraseg::laz
