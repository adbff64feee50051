// Record-level LAS/LAZ copy: the output (LAZ when its name ends in .laz,
// else LAS) keeps the input's header, VLRs, EVLRs and every byte of every
// point record, except what the caller's patch changes. Only the container
// fields follow the encoding: the compression bits of the point format, the
// laszip VLR, the offset to the point data and the EVLR start.
// Used by terraseg-infer (classification patch of LAS and LAZ input) and by
// the LAZ tests and benchmark. Written to a temporary name, renamed when
// complete.
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace terraseg::las {

// The point records of a LAS or LAZ file, streamed in blocks.
class RecordReader {
 public:
  explicit RecordReader(const std::string& path);
  ~RecordReader();
  RecordReader(const RecordReader&) = delete;
  RecordReader& operator=(const RecordReader&) = delete;
  int point_format() const;     // 0-10 (compression bits cleared)
  size_t record_length() const;
  uint64_t count() const;
  bool compressed() const;
  // Next n records (n * record_length() bytes) into dst.
  void read(uint8_t* dst, size_t n);

  struct Impl;

 private:
  Impl* impl_;
  friend void transcode(const std::string&, const std::string&,
                        const std::function<void(uint8_t*, size_t, uint64_t)>&);
};

// Copies `input` to `output`; patch(records, n, index of the first) may edit
// each block of records in place before it is written (nullptr: none).
void transcode(const std::string& input, const std::string& output,
               const std::function<void(uint8_t* records, size_t n, uint64_t first)>& patch);

}  // namespace terraseg::las
