// LAZ integer compressor: codes an integer as a corrector to a prediction.
// The corrector's bit count k is coded with a per-context symbol model, then
// the corrector within its interval [-(2^k - 1), 2^k] with a model per k (the
// top `bits_high` bits modelled, lower bits raw). Values wrap modulo 2^bits.
#pragma once
#include <cstdint>
#include <vector>

#include "data/io/laz_arith.hpp"

namespace terraseg::laz {

class IntegerCodec {
 public:
  IntegerCodec(uint32_t bits, uint32_t contexts, bool decoder, uint32_t bits_high = 8);
  void reset();  // initial models (start of a chunk)
  // Bit count of the last corrector coded.
  uint32_t k() const { return k_; }

  int32_t decompress(ArithDecoder& d, int32_t pred, uint32_t context) {
    uint32_t real = static_cast<uint32_t>(pred) + static_cast<uint32_t>(read_corrector(d, mbits_[context]));
    if (corr_range_) {
      const int64_t r = static_cast<int32_t>(real);
      if (r < 0) real += corr_range_;
      else if (real >= corr_range_) real -= corr_range_;
    }
    return static_cast<int32_t>(real);
  }

  void compress(ArithEncoder& e, int32_t pred, int32_t real, uint32_t context) {
    int32_t corr = static_cast<int32_t>(static_cast<uint32_t>(real) - static_cast<uint32_t>(pred));
    if (corr_range_) {
      if (corr < corr_min_) corr += static_cast<int32_t>(corr_range_);
      else if (corr > corr_max_) corr -= static_cast<int32_t>(corr_range_);
    }
    write_corrector(e, corr, mbits_[context]);
  }

 private:
  int32_t read_corrector(ArithDecoder& d, SymbolModel& mbits) {
    k_ = d.decode_symbol(mbits);
    if (k_ == 0) return static_cast<int32_t>(d.decode_bit(corr0_));
    uint32_t c;
    if (k_ <= bits_high_) {
      c = d.decode_symbol(corr_[k_]);
    } else {
      const uint32_t k1 = k_ - bits_high_;
      c = d.decode_symbol(corr_[k_]);
      c = (c << k1) | d.read_bits(k1);
    }
    const uint64_t half = uint64_t(1) << (k_ - 1);
    if (c >= half) return static_cast<int32_t>(c + 1u);
    return static_cast<int32_t>(static_cast<uint32_t>(c - static_cast<uint32_t>((uint64_t(1) << k_) - 1)));
  }
  void write_corrector(ArithEncoder& e, int32_t c, SymbolModel& mbits);

  uint32_t bits_, contexts_, bits_high_, corr_bits_ = 32, corr_range_ = 0;
  int32_t corr_min_ = INT32_MIN, corr_max_ = INT32_MAX;
  std::vector<SymbolModel> mbits_;
  BitModel corr0_;
  std::vector<SymbolModel> corr_;  // index 1..corr_bits (0 unused)
  uint32_t k_ = 0;
};

// Running median of the last five values (the coordinate-difference
// predictor): insertion alternates between the low and the high end.
struct Median5 {
  int32_t v[5] = {0, 0, 0, 0, 0};
  bool high = true;
  void reset() {
    v[0] = v[1] = v[2] = v[3] = v[4] = 0;
    high = true;
  }
  int32_t get() const { return v[2]; }
  void add(int32_t x) {
    if (high) {
      if (x < v[2]) {
        v[4] = v[3];
        v[3] = v[2];
        if (x < v[0]) {
          v[2] = v[1];
          v[1] = v[0];
          v[0] = x;
        } else if (x < v[1]) {
          v[2] = v[1];
          v[1] = x;
        } else {
          v[2] = x;
        }
      } else {
        if (x < v[3]) {
          v[4] = v[3];
          v[3] = x;
        } else {
          v[4] = x;
        }
        high = false;
      }
    } else {
      if (v[2] < x) {
        v[0] = v[1];
        v[1] = v[2];
        if (v[4] < x) {
          v[2] = v[3];
          v[3] = v[4];
          v[4] = x;
        } else if (v[3] < x) {
          v[2] = v[3];
          v[3] = x;
        } else {
          v[2] = x;
        }
      } else {
        if (v[1] < x) {
          v[0] = v[1];
          v[1] = x;
        } else {
          v[0] = x;
        }
        high = true;
      }
    }
  }
};

// Wrapping 32-bit sum and difference (coordinates and GPS deltas wrap).
inline int32_t wrap_add(int32_t a, int32_t b) {
  return static_cast<int32_t>(static_cast<uint32_t>(a) + static_cast<uint32_t>(b));
}
inline int32_t wrap_sub(int32_t a, int32_t b) {
  return static_cast<int32_t>(static_cast<uint32_t>(a) - static_cast<uint32_t>(b));
}
inline int32_t wrap_mul(int32_t a, int32_t b) {
  return static_cast<int32_t>(static_cast<uint32_t>(a) * static_cast<uint32_t>(b));
}
// Context of the y and z correctors from the bit count of the x (and y) ones.
inline uint32_t k_context(uint32_t k, uint32_t cap) { return k < cap ? (k & ~1u) : cap; }

}  // namespace terraseg::laz
