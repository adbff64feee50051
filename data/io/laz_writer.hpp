// LAZ point records, encoded in chunks (50,000 points by default; the last
// one shorter) on all cores. The LAS writer hands over raw records and gets
// back the bytes to write after the header: the 8-byte chunk table offset
// (patched by the caller), the chunks, then the chunk table.
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "data/io/laz_chunk.hpp"
#include "data/io/laz_vlr.hpp"

namespace terraseg::laz {

constexpr uint32_t kDefaultChunkSize = 50000;

class LazRecordWriter {
 public:
  using Sink = std::function<void(const uint8_t*, size_t)>;
  // Records of point_format (0-3, 6-8) with record_length bytes (extra bytes
  // as BYTE/BYTE14 items). threads <= 0: as many as OpenMP offers.
  LazRecordWriter(int point_format, size_t record_length, uint32_t chunk_size = kDefaultChunkSize, int threads = 0);
  ~LazRecordWriter();
  const LaszipVlr& vlr() const { return vlr_; }
  // Appends n records; whole groups of chunks are encoded and passed to `put`.
  void write(const uint8_t* recs, size_t n, const Sink& put);
  // Encodes what is left and passes it, then the chunk table, to `put`.
  // Returns the offset of the chunk table from the start of the point data
  // (what the caller writes into the first 8 bytes).
  uint64_t finish(const Sink& put);
  // Bytes passed to `put` so far, the 8-byte offset included.
  uint64_t bytes() const { return bytes_; }

 private:
  void encode_pending(const Sink& put);

  LaszipVlr vlr_;
  size_t rec_len_;
  uint32_t chunk_size_;
  int threads_;
  std::vector<std::unique_ptr<ChunkCodec>> codecs_;
  std::vector<uint8_t> pending_;  // records not yet encoded
  std::vector<std::vector<uint8_t>> coded_;
  std::vector<uint64_t> chunk_points_, chunk_bytes_;
  uint64_t bytes_ = 0;
  bool started_ = false;
};

}  // namespace terraseg::laz
