// LAZ entropy coding: the adaptive binary arithmetic (range) coder of the
// LAZ specification, its adaptive bit and symbol models, and raw bit I/O.
//
// The decoder reads a byte range and never reads outside it: bytes past the
// end read as zero and are counted (overrun), so a truncated or corrupt chunk
// can be detected after decoding. `corrupt` is set when the coded value falls
// outside the coding interval, which valid streams never produce.
// Everything on the per-symbol path is inline (no virtual calls, no
// allocation); the models allocate once when created.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace terraseg::laz {

constexpr uint32_t kMinLength = 0x01000000u;  // renormalise below this interval length
constexpr uint32_t kMaxLength = 0xFFFFFFFFu;
constexpr int kBitLengthShift = 13;           // bit model probabilities in 1/8192
constexpr uint32_t kBitMaxCount = 1u << kBitLengthShift;
constexpr int kSymLengthShift = 15;           // symbol model distribution in 1/32768
constexpr uint32_t kSymMaxCount = 1u << kSymLengthShift;

// Adaptive probability of a 0 bit.
struct BitModel {
  uint32_t bit0_prob = 0, bit0_count = 0, bit_count = 0, update_cycle = 0, until_update = 0;
  BitModel() { reset(); }
  void reset();
  void update();
};

// Adaptive distribution over `symbols` symbols (2..2048). With `decoder_table`
// (decoders of more than 16 symbols) a lookup table narrows the search.
class SymbolModel {
 public:
  explicit SymbolModel(uint32_t symbols = 2, bool decoder_table = false);
  void reset();
  void update();

  uint32_t symbols = 0, last_symbol = 0;
  std::vector<uint32_t> dist, count, table;
  uint32_t total = 0, update_cycle = 0, until_update = 0, table_shift = 0, table_size = 0;
};

class ArithDecoder {
 public:
  // Starts decoding the n bytes at p (reads the first four).
  void init(const uint8_t* p, size_t n) {
    begin_ = cur_ = p;
    end_ = p + n;
    overrun_ = 0;
    corrupt = false;
    length_ = kMaxLength;
    value_ = (uint32_t(byte()) << 24) | (uint32_t(byte()) << 16) | (uint32_t(byte()) << 8) | uint32_t(byte());
  }
  // Bytes consumed, counting those read past the end.
  size_t consumed() const { return static_cast<size_t>(cur_ - begin_) + overrun_; }
  size_t overrun() const { return overrun_; }
  bool corrupt = false;

  uint32_t decode_bit(BitModel& m) {
    const uint32_t x = m.bit0_prob * (length_ >> kBitLengthShift);
    const uint32_t sym = value_ >= x;
    if (!sym) {
      length_ = x;
      ++m.bit0_count;
    } else {
      value_ -= x;
      length_ -= x;
    }
    if (length_ < kMinLength) renorm();
    if (--m.until_update == 0) m.update();
    return sym;
  }

  uint32_t decode_symbol(SymbolModel& m) {
    uint32_t sym, x, y = length_;
    if (!m.table.empty()) {
      length_ >>= kSymLengthShift;
      const uint32_t dv = value_ / length_;
      uint32_t t = dv >> m.table_shift;
      if (t > m.table_size) {  // value outside the interval: corrupt stream
        corrupt = true;
        t = m.table_size;
      }
      sym = m.table[t];
      uint32_t n = m.table[t + 1] + 1;
      while (n > sym + 1) {
        const uint32_t k = (sym + n) >> 1;
        if (m.dist[k] > dv) n = k; else sym = k;
      }
      x = m.dist[sym] * length_;
      if (sym != m.last_symbol) y = m.dist[sym + 1] * length_;
    } else {
      x = sym = 0;
      length_ >>= kSymLengthShift;
      uint32_t n = m.symbols, k = n >> 1;
      do {
        const uint32_t z = length_ * m.dist[k];
        if (z > value_) {
          n = k;
          y = z;
        } else {
          sym = k;
          x = z;
        }
      } while ((k = (sym + n) >> 1) != sym);
    }
    value_ -= x;
    length_ = y - x;
    if (length_ < kMinLength) renorm();
    ++m.count[sym];
    if (--m.until_update == 0) m.update();
    return sym;
  }

  uint32_t read_bits(uint32_t bits) {
    if (bits > 19) {
      const uint32_t lo = read_short();
      return (read_bits(bits - 16) << 16) | lo;
    }
    const uint32_t sym = value_ / (length_ >>= bits);
    value_ -= length_ * sym;
    if (length_ < kMinLength) renorm();
    return sym;
  }
  uint32_t read_short() {
    const uint32_t sym = value_ / (length_ >>= 16);
    value_ -= length_ * sym;
    if (length_ < kMinLength) renorm();
    return sym & 0xFFFFu;
  }
  uint32_t read_int() {
    const uint32_t lo = read_short();
    return (read_short() << 16) | lo;
  }

 private:
  uint8_t byte() {
    if (cur_ < end_) return *cur_++;
    ++overrun_;
    return 0;
  }
  void renorm() {
    do value_ = (value_ << 8) | byte();
    while ((length_ <<= 8) < kMinLength);
  }
  const uint8_t *begin_ = nullptr, *cur_ = nullptr, *end_ = nullptr;
  size_t overrun_ = 0;
  uint32_t value_ = 0, length_ = kMaxLength;
};

class ArithEncoder {
 public:
  // Appends the coded bytes to *out.
  void init(std::vector<uint8_t>* out) {
    out_ = out;
    start_ = out->size();
    base_ = 0;
    length_ = kMaxLength;
  }

  void encode_bit(BitModel& m, uint32_t bit) {
    const uint32_t x = m.bit0_prob * (length_ >> kBitLengthShift);
    if (bit == 0) {
      length_ = x;
      ++m.bit0_count;
    } else {
      const uint32_t b = base_;
      base_ += x;
      length_ -= x;
      if (b > base_) carry();
    }
    if (length_ < kMinLength) renorm();
    if (--m.until_update == 0) m.update();
  }

  void encode_symbol(SymbolModel& m, uint32_t sym) {
    const uint32_t b = base_;
    if (sym == m.last_symbol) {
      const uint32_t x = m.dist[sym] * (length_ >> kSymLengthShift);
      base_ += x;
      length_ -= x;
    } else {
      length_ >>= kSymLengthShift;
      const uint32_t x = m.dist[sym] * length_;
      base_ += x;
      length_ = m.dist[sym + 1] * length_ - x;
    }
    if (b > base_) carry();
    if (length_ < kMinLength) renorm();
    ++m.count[sym];
    if (--m.until_update == 0) m.update();
  }

  void write_bits(uint32_t bits, uint32_t sym) {
    if (bits > 19) {
      write_short(sym & 0xFFFFu);
      sym >>= 16;
      bits -= 16;
    }
    const uint32_t b = base_;
    base_ += sym * (length_ >>= bits);
    if (b > base_) carry();
    if (length_ < kMinLength) renorm();
  }
  void write_short(uint32_t sym) {
    const uint32_t b = base_;
    base_ += sym * (length_ >>= 16);
    if (b > base_) carry();
    if (length_ < kMinLength) renorm();
  }
  void write_int(uint32_t v) {
    write_short(v & 0xFFFFu);
    write_short(v >> 16);
  }
  // Flushes the final bytes (the decoder reads four bytes ahead).
  void done();

 private:
  void carry();
  void renorm() {
    do {
      out_->push_back(static_cast<uint8_t>(base_ >> 24));
      base_ <<= 8;
    } while ((length_ <<= 8) < kMinLength);
  }
  std::vector<uint8_t>* out_ = nullptr;
  size_t start_ = 0;
  uint32_t base_ = 0, length_ = kMaxLength;
};

}  // namespace terraseg::laz
