// The LAZ "laszip encoded" VLR (record id 22204) and the chunk table.
//
// Point data of a LAZ file: an int64 offset of the chunk table (-1: the
// offset is in the file's last 8 bytes), the chunks, then the chunk table:
// uint32 version 0, uint32 chunk count, and per chunk the point count (only
// for variable chunk sizes) and byte count, coded with the integer
// compressor (32 bits, context 0 points, context 1 bytes; each entry
// predicted by the previous one).
#pragma once
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace terraseg::laz {

enum ItemType : uint16_t {
  kItemByte = 0, kItemPoint10 = 6, kItemGps11 = 7, kItemRgb12 = 8, kItemWave13 = 9,
  kItemPoint14 = 10, kItemRgb14 = 11, kItemRgbNir14 = 12, kItemWave14 = 13, kItemByte14 = 14
};
constexpr uint16_t kCompressorPointwise = 1, kCompressorPointwiseChunked = 2, kCompressorLayeredChunked = 3;
constexpr uint32_t kVariableChunkSize = 0xFFFFFFFFu;
constexpr uint16_t kLaszipRecordId = 22204;
constexpr const char* kLaszipUserId = "laszip encoded";

struct LazItem {
  uint16_t type = 0, size = 0, version = 0;
};

struct LaszipVlr {
  uint16_t compressor = kCompressorPointwiseChunked, coder = 0;
  uint8_t version_major = 3, version_minor = 4;
  uint16_t version_revision = 3;
  uint32_t options = 0, chunk_size = 50000;
  int64_t special_evlr_count = -1, special_evlr_offset = -1;
  std::vector<LazItem> items;
  bool layered() const { return compressor == kCompressorLayeredChunked; }
  bool variable_chunks() const { return chunk_size == kVariableChunkSize; }
};

// Parses the VLR payload and checks it describes `point_format` records of
// `record_length` bytes with compressors this code implements; throws
// terraseg::Error(path, ...) otherwise.
LaszipVlr parse_laszip_vlr(const std::vector<uint8_t>& data, int point_format, int record_length,
                           const std::string& path);
std::vector<uint8_t> serialize_laszip_vlr(const LaszipVlr& v);
// What the writer uses: POINT10/GPSTIME11/RGB12/BYTE v2 (formats 0-3) or
// POINT14/RGB14/RGBNIR14/BYTE14 v3 (formats 6-8).
LaszipVlr laszip_vlr_for(int point_format, int record_length, uint32_t chunk_size);

struct ChunkTable {
  std::vector<uint64_t> start;   // file offset of each chunk
  std::vector<uint64_t> bytes;   // size of each chunk
  std::vector<uint64_t> points;  // points in each chunk
};

// Reads and checks the chunk table of the point data at data_offset (the
// file holds file_size bytes; points end before data_end). Errors name the file.
ChunkTable read_chunk_table(std::FILE* f, const std::string& path, uint64_t file_size, uint64_t data_offset,
                            uint64_t point_count, const LaszipVlr& vlr);
// Appends the coded table (version, count, entries) to out.
void write_chunk_table(std::vector<uint8_t>& out, const std::vector<uint64_t>& points,
                       const std::vector<uint64_t>& bytes, bool variable);

}  // namespace terraseg::laz
