#include "data/io/laz_vlr.hpp"
#include "data/io/bytes.hpp"

#include <sys/types.h>

#include <cerrno>
#include <algorithm>
#include <cstring>

#include "data/core/error.hpp"
#include "data/io/laz_arith.hpp"
#include "data/io/laz_integer.hpp"

namespace terraseg::laz {
namespace {

using bytes::ld;
template <class T>
void st(std::vector<uint8_t>& out, T v) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.insert(out.end(), b, b + sizeof(T));
}

const char* item_name(uint16_t type) {
  switch (type) {
    case kItemByte: return "BYTE";
    case kItemPoint10: return "POINT10";
    case kItemGps11: return "GPSTIME11";
    case kItemRgb12: return "RGB12";
    case kItemWave13: return "WAVEPACKET13";
    case kItemPoint14: return "POINT14";
    case kItemRgb14: return "RGB14";
    case kItemRgbNir14: return "RGBNIR14";
    case kItemWave14: return "WAVEPACKET14";
    case kItemByte14: return "BYTE14";
    default: return nullptr;
  }
}

// The items a point format's records are made of, in order (extra bytes last).
std::vector<LazItem> items_for(int fmt, int record_length) {
  std::vector<LazItem> it;
  const bool v14 = fmt >= 6;
  const uint16_t ver = v14 ? 3 : 2;
  int used = v14 ? 30 : 20;
  it.push_back({v14 ? kItemPoint14 : kItemPoint10, static_cast<uint16_t>(used), ver});
  if (fmt == 1 || fmt == 3) {
    it.push_back({kItemGps11, 8, ver});
    used += 8;
  }
  if (fmt == 2 || fmt == 3 || fmt == 7) {
    it.push_back({v14 ? kItemRgb14 : kItemRgb12, 6, ver});
    used += 6;
  }
  if (fmt == 8) {
    it.push_back({kItemRgbNir14, 8, ver});
    used += 8;
  }
  if (record_length > used)
    it.push_back({v14 ? kItemByte14 : kItemByte, static_cast<uint16_t>(record_length - used), ver});
  return it;
}

void check_items(const LaszipVlr& v, int fmt, int record_length, const std::string& path) {
  for (const auto& i : v.items) {
    const char* name = item_name(i.type);
    if (!name) throw Error(path, "LAZ: unknown compressed item type " + std::to_string(i.type));
    if (i.type == kItemWave13 || i.type == kItemWave14)
      throw Error(path, "LAZ: waveform items are not supported");
  }
  const std::vector<LazItem> want = items_for(fmt, record_length);
  bool same = want.size() == v.items.size();
  for (size_t k = 0; same && k < want.size(); ++k)
    same = want[k].type == v.items[k].type && want[k].size == v.items[k].size;
  if (!same)
    throw Error(path, "LAZ: the compressed items do not match point format " + std::to_string(fmt) + " with " +
                          std::to_string(record_length) + "-byte records");
  for (const auto& i : v.items)
    if (i.version != want.front().version)
      throw Error(path, std::string("LAZ: unsupported version ") + std::to_string(i.version) + " of item " +
                            item_name(i.type) + " (supported: " + std::to_string(want.front().version) + ")");
}

}  // namespace

LaszipVlr parse_laszip_vlr(const std::vector<uint8_t>& d, int fmt, int record_length, const std::string& path) {
  if (d.size() < 34) throw Error(path, "LAZ: the laszip VLR is too short (" + std::to_string(d.size()) + " bytes)");
  LaszipVlr v;
  v.compressor = ld<uint16_t>(d.data());
  v.coder = ld<uint16_t>(d.data() + 2);
  v.version_major = d[4];
  v.version_minor = d[5];
  v.version_revision = ld<uint16_t>(d.data() + 6);
  v.options = ld<uint32_t>(d.data() + 8);
  v.chunk_size = ld<uint32_t>(d.data() + 12);
  v.special_evlr_count = ld<int64_t>(d.data() + 16);
  v.special_evlr_offset = ld<int64_t>(d.data() + 24);
  const uint16_t n = ld<uint16_t>(d.data() + 32);
  if (d.size() < 34 + 6u * n) throw Error(path, "LAZ: the laszip VLR is truncated (" + std::to_string(n) + " items)");
  for (uint16_t k = 0; k < n; ++k) {
    const uint8_t* p = d.data() + 34 + 6 * k;
    v.items.push_back({ld<uint16_t>(p), ld<uint16_t>(p + 2), ld<uint16_t>(p + 4)});
  }
  if (v.coder != 0) throw Error(path, "LAZ: unknown coder " + std::to_string(v.coder) + " (supported: 0, arithmetic)");
  const bool v14 = fmt >= 6;
  if (v.compressor == 0 || v.compressor > kCompressorLayeredChunked)
    throw Error(path, "LAZ: unknown compressor " + std::to_string(v.compressor));
  if (v14 != (v.compressor == kCompressorLayeredChunked))
    throw Error(path, "LAZ: compressor " + std::to_string(v.compressor) + " does not fit point format " +
                          std::to_string(fmt) + " (formats 0-3 are pointwise, 6-8 layered)");
  if (v.compressor != kCompressorPointwise && v.chunk_size == 0) throw Error(path, "LAZ: chunk size 0");
  check_items(v, fmt, record_length, path);
  return v;
}

std::vector<uint8_t> serialize_laszip_vlr(const LaszipVlr& v) {
  std::vector<uint8_t> out;
  st(out, v.compressor);
  st(out, v.coder);
  out.push_back(v.version_major);
  out.push_back(v.version_minor);
  st(out, v.version_revision);
  st(out, v.options);
  st(out, v.chunk_size);
  st(out, v.special_evlr_count);
  st(out, v.special_evlr_offset);
  st(out, static_cast<uint16_t>(v.items.size()));
  for (const auto& i : v.items) {
    st(out, i.type);
    st(out, i.size);
    st(out, i.version);
  }
  return out;
}

LaszipVlr laszip_vlr_for(int fmt, int record_length, uint32_t chunk_size) {
  LaszipVlr v;
  v.compressor = fmt >= 6 ? kCompressorLayeredChunked : kCompressorPointwiseChunked;
  v.chunk_size = chunk_size;
  v.items = items_for(fmt, record_length);
  return v;
}

namespace {

void read_exact(std::FILE* f, const std::string& path, uint64_t off, void* dst, size_t n, const char* what) {
  if (fseeko(f, static_cast<off_t>(off), SEEK_SET) != 0 || std::fread(dst, 1, n, f) != n)
    throw Error(path, std::string("LAZ: cannot read ") + what + (errno ? std::string(": ") + std::strerror(errno) : ""));
}

// Decodes the coded entries of the table into per-chunk points and bytes.
void decode_entries(const std::vector<uint8_t>& coded, uint32_t chunks, bool variable, ChunkTable& t,
                    const std::string& path) {
  ArithDecoder dec;
  dec.init(coded.data(), coded.size());
  IntegerCodec ic(32, 2, true);
  ic.reset();
  int32_t last_points = 0, last_bytes = 0;
  for (uint32_t i = 0; i < chunks; ++i) {
    if (variable) last_points = ic.decompress(dec, last_points, 0);
    last_bytes = ic.decompress(dec, last_bytes, 1);
    t.points.push_back(static_cast<uint32_t>(last_points));
    t.bytes.push_back(static_cast<uint32_t>(last_bytes));
  }
  if (dec.corrupt || dec.overrun() > 4) throw Error(path, "LAZ: the chunk table is corrupt or truncated");
}

}  // namespace

ChunkTable read_chunk_table(std::FILE* f, const std::string& path, uint64_t file_size, uint64_t data_offset,
                            uint64_t count, const LaszipVlr& vlr) {
  ChunkTable t;
  if (vlr.compressor == kCompressorPointwise) {  // one stream, no table
    if (count) {
      t.start.push_back(data_offset);
      t.bytes.push_back(file_size - data_offset);
      t.points.push_back(count);
    }
    return t;
  }
  if (data_offset + 8 > file_size) throw Error(path, "LAZ: file is truncated (no chunk table offset)");
  uint8_t b8[8];
  read_exact(f, path, data_offset, b8, 8, "the chunk table offset");
  int64_t table = ld<int64_t>(b8);
  if (table == -1) {  // written by a streaming writer: offset at the end of the file
    if (file_size < data_offset + 16) throw Error(path, "LAZ: file is truncated (no chunk table)");
    read_exact(f, path, file_size - 8, b8, 8, "the chunk table offset");
    table = ld<int64_t>(b8);
  }
  if (table < static_cast<int64_t>(data_offset + 8) || static_cast<uint64_t>(table) + 8 > file_size)
    throw Error(path, "LAZ: the chunk table offset " + std::to_string(table) + " lies outside the " +
                          std::to_string(file_size) + "-byte file (truncated file?)");
  uint8_t th[8];
  read_exact(f, path, static_cast<uint64_t>(table), th, 8, "the chunk table");
  const uint32_t version = ld<uint32_t>(th), chunks = ld<uint32_t>(th + 4);
  if (version != 0) throw Error(path, "LAZ: unknown chunk table version " + std::to_string(version));
  const uint64_t table_end = static_cast<uint64_t>(table);
  if (chunks > table_end - data_offset)  // every chunk holds at least one byte
    throw Error(path, "LAZ: the chunk table lists " + std::to_string(chunks) + " chunks, more than the file holds");
  const bool variable = vlr.variable_chunks();
  std::vector<uint8_t> coded(static_cast<size_t>(std::min<uint64_t>(file_size - table_end - 8, 20ull * chunks + 64)));
  if (!coded.empty()) read_exact(f, path, table_end + 8, coded.data(), coded.size(), "the chunk table");
  decode_entries(coded, chunks, variable, t, path);
  uint64_t pos = data_offset + 8, total = 0;
  for (uint32_t i = 0; i < chunks; ++i) {
    if (!variable) t.points[i] = std::min<uint64_t>(vlr.chunk_size, count > total ? count - total : 0);
    t.start.push_back(pos);
    if (t.points[i] == 0)
      throw Error(path, "LAZ: point count mismatch: the chunk table lists " + std::to_string(chunks) +
                            " chunks, more than the header's " + std::to_string(count) + " points fill");
    if (t.bytes[i] == 0 || t.bytes[i] > table_end - pos)
      throw Error(path, "LAZ: chunk " + std::to_string(i) + " of " + std::to_string(chunks) +
                            " runs past the chunk table (corrupt chunk table or truncated file)");
    pos += t.bytes[i];
    total += t.points[i];
  }
  if (pos != table_end)
    throw Error(path, "LAZ: the chunk sizes add up to " + std::to_string(pos - data_offset - 8) + " bytes, but the chunks fill " +
                          std::to_string(table_end - data_offset - 8) + " (corrupt chunk table)");
  if (total != count)
    throw Error(path, "LAZ: point count mismatch: the header says " + std::to_string(count) +
                          " points, the chunk table holds " + std::to_string(total));
  return t;
}

void write_chunk_table(std::vector<uint8_t>& out, const std::vector<uint64_t>& points,
                       const std::vector<uint64_t>& bytes, bool variable) {
  st(out, uint32_t(0));
  st(out, static_cast<uint32_t>(bytes.size()));
  if (bytes.empty()) return;
  ArithEncoder enc;
  enc.init(&out);
  IntegerCodec ic(32, 2, false);
  ic.reset();
  int32_t last_points = 0, last_bytes = 0;
  for (size_t i = 0; i < bytes.size(); ++i) {
    if (variable) {
      ic.compress(enc, last_points, static_cast<int32_t>(points[i]), 0);
      last_points = static_cast<int32_t>(points[i]);
    }
    ic.compress(enc, last_bytes, static_cast<int32_t>(bytes[i]), 1);
    last_bytes = static_cast<int32_t>(bytes[i]);
  }
  enc.done();
}

}  // namespace terraseg::laz
