// LAZ point records, decoded chunk by chunk: the LAS reader asks for the
// next n raw records (as an uncompressed LAS file holds them) and this class
// decodes as many chunks as it needs, several at a time on all cores
// (chunks are independent). Memory: the coded and decoded bytes of one group
// of chunks (about 128k points), whatever the file size.
//
// Errors are terraseg::Error naming the file: a truncated file, a chunk
// table that lies past the end or does not match the point count, a chunk
// that does not decode (bit flips, truncation), an unknown compressor.
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "data/io/laz_chunk.hpp"
#include "data/io/laz_vlr.hpp"

namespace terraseg::laz {

class LazRecordReader {
 public:
  // `f` (not owned) is the open file; the point data starts at data_offset.
  // threads <= 0: as many as OpenMP offers.
  LazRecordReader(std::FILE* f, const std::string& path, uint64_t file_size, uint64_t data_offset,
                  uint64_t point_count, const LaszipVlr& vlr, int threads = 0);
  ~LazRecordReader();
  size_t record_length() const { return rec_len_; }
  // File offset of the first record (stored raw at the start of chunk 0).
  uint64_t first_record_offset() const { return table_.start.empty() ? 0 : table_.start[0]; }
  // The next n records (n * record_length() bytes) into dst.
  void read(uint8_t* dst, size_t n);
  void rewind();

 private:
  void decode_group();

  std::FILE* f_;
  std::string path_;
  LaszipVlr vlr_;
  ChunkTable table_;
  size_t rec_len_ = 0;
  int threads_ = 1;
  size_t next_chunk_ = 0;
  std::vector<std::unique_ptr<ChunkCodec>> codecs_;
  std::vector<uint8_t> coded_, decoded_;
  size_t have_ = 0, used_ = 0;  // records decoded / handed out from decoded_
};

}  // namespace terraseg::laz
