// Pointwise chunked LAZ compression of point formats 0-3 (items POINT10,
// GPSTIME11, RGB12 and BYTE for extra bytes, version 2). A chunk is its first
// record raw, then one arithmetic-coded stream of the other records.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <vector>

#include "data/io/laz_arith.hpp"
#include "data/io/laz_fields.hpp"
#include "data/io/laz_integer.hpp"
#include "data/io/laz_vlr.hpp"

namespace terraseg::laz {

// A chunk that does not decode (the reader adds the file and chunk index).
struct CorruptChunk : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The 20-byte core record (x, y, z, intensity, returns/flags, class, scan
// angle rank, user data, point source).
class Point10Codec {
 public:
  explicit Point10Codec(bool decoder);
  void reset(const uint8_t* first);
  void decode(ArithDecoder& d, uint8_t* out);
  void encode(ArithEncoder& e, const uint8_t* rec);

 private:
  SymbolModel& lazy(std::unique_ptr<SymbolModel>* models, uint8_t index);
  void code_xyz_decode(ArithDecoder& d, uint32_t n, uint32_t m, uint32_t l);

  bool decoder_;
  SymbolModel changed_;
  IntegerCodec intensity_;
  SymbolModel scan_rank_[2];
  IntegerCodec source_;
  std::unique_ptr<SymbolModel> bit_byte_[256], class_[256], user_[256];
  IntegerCodec dx_, dy_, z_;
  Median5 mx_[16], my_[16];
  uint16_t last_intensity_[16] = {0};
  int32_t last_height_[8] = {0};
  uint8_t last_[20] = {0};
};

// Extra bytes: each byte as a difference to the last one.
class BytesCodec {
 public:
  BytesCodec(size_t n, bool decoder);
  void reset(const uint8_t* first);
  void decode(ArithDecoder& d, uint8_t* out) {
    for (size_t i = 0; i < last_.size(); ++i) out[i] = last_[i] = u8_fold(last_[i] + static_cast<int>(d.decode_symbol(m_[i])));
  }
  void encode(ArithEncoder& e, const uint8_t* rec) {
    for (size_t i = 0; i < last_.size(); ++i) {
      e.encode_symbol(m_[i], u8_fold(rec[i] - last_[i]));
      last_[i] = rec[i];
    }
  }

 private:
  std::vector<SymbolModel> m_;
  std::vector<uint8_t> last_;
};

// Decodes / encodes whole chunks of one file's records (one instance per thread).
class PointwiseChunkCodec {
 public:
  PointwiseChunkCodec(const LaszipVlr& vlr, bool decoder);
  size_t record_length() const { return rec_len_; }
  // n records from the chunk bytes [data, data + size) into out; throws CorruptChunk.
  void decode(const uint8_t* data, size_t size, size_t n, uint8_t* out);
  // Appends the chunk of n records to out.
  void encode(const uint8_t* recs, size_t n, std::vector<uint8_t>& out);

 private:
  void reset(const uint8_t* first);
  size_t rec_len_ = 0, gps_at_ = 0, rgb_at_ = 0, bytes_at_ = 0;
  bool has_gps_ = false, has_rgb_ = false;
  Point10Codec point_;
  GpsCodec gps_;
  RgbCodec rgb_;
  std::unique_ptr<BytesCodec> bytes_;
  ArithDecoder dec_;
  ArithEncoder enc_;
};

}  // namespace terraseg::laz
