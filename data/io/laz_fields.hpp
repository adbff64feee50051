// Field coders shared by the pointwise (v2) and layered (v3) LAZ
// compressors: GPS time (four interleaved sequences, differences coded as
// multiples of the last difference) and RGB (byte-wise differences, green and
// blue predicted from red).
#pragma once
#include <cstdint>

#include "data/io/laz_arith.hpp"
#include "data/io/laz_integer.hpp"

namespace terraseg::laz {

class GpsCodec {
 public:
  // v3 (POINT14 layer) has no "unchanged" codes: times are coded only when they change.
  GpsCodec(bool v3, bool decoder);
  void reset(uint64_t first_time_bits);
  // Next time (as the bits of the double).
  uint64_t decode(ArithDecoder& d);
  void encode(ArithEncoder& e, uint64_t time_bits);

 private:
  int32_t decode_multiple(ArithDecoder& d, uint32_t multi);
  void decode_full(ArithDecoder& d);
  void encode_multiple(ArithEncoder& e, int32_t diff);
  void encode_full(ArithEncoder& e, uint64_t t);
  int switch_sequence(uint64_t t) const;  // 1-3: sequence offset whose 32-bit difference fits, 0 none
  void count_extreme(int32_t diff);

  bool v3_;
  SymbolModel multi_, zero_;
  IntegerCodec ic_;
  uint32_t last_ = 0, next_ = 0;
  uint64_t time_[4] = {0, 0, 0, 0};
  int32_t diff_[4] = {0, 0, 0, 0};
  int32_t extreme_[4] = {0, 0, 0, 0};
  // symbol codes (differ between v2 and v3)
  uint32_t zero_diff32_, zero_full_, multi_full_;
};

// RGB as three little-endian uint16 (the NIR coder uses the low/high bytes alone).
class RgbCodec {
 public:
  explicit RgbCodec(bool decoder);
  void reset(const uint16_t rgb[3]);
  void decode(ArithDecoder& d, uint16_t rgb[3]);
  void encode(ArithEncoder& e, const uint16_t rgb[3]);
  const uint16_t* last() const { return last_; }

 private:
  SymbolModel used_;
  SymbolModel diff_[6];
  uint16_t last_[3] = {0, 0, 0};
};

inline uint8_t u8_fold(int v) { return static_cast<uint8_t>(v); }
inline int u8_clamp(int v) { return v <= 0 ? 0 : v >= 255 ? 255 : v; }

}  // namespace terraseg::laz
