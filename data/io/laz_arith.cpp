#include "data/io/laz_arith.hpp"

namespace terraseg::laz {

void BitModel::reset() {
  bit0_count = 1;
  bit_count = 2;
  bit0_prob = 1u << (kBitLengthShift - 1);
  update_cycle = until_update = 4;
}

void BitModel::update() {
  if ((bit_count += update_cycle) > kBitMaxCount) {  // halve the counts
    bit_count = (bit_count + 1) >> 1;
    bit0_count = (bit0_count + 1) >> 1;
    if (bit0_count == bit_count) ++bit_count;
  }
  const uint32_t scale = 0x80000000u / bit_count;
  bit0_prob = (bit0_count * scale) >> (31 - kBitLengthShift);
  update_cycle = (5 * update_cycle) >> 2;
  if (update_cycle > 64) update_cycle = 64;
  until_update = update_cycle;
}

SymbolModel::SymbolModel(uint32_t n, bool decoder_table) : symbols(n), last_symbol(n - 1) {
  if (decoder_table && n > 16) {
    uint32_t table_bits = 3;
    while (n > (1u << (table_bits + 2))) ++table_bits;
    table_size = 1u << table_bits;
    table_shift = kSymLengthShift - table_bits;
    table.assign(table_size + 2, 0);
  }
  dist.assign(n, 0);
  count.assign(n, 1);
  reset();
}

void SymbolModel::reset() {
  total = 0;
  update_cycle = symbols;
  for (auto& c : count) c = 1;
  update();
  until_update = update_cycle = (symbols + 6) >> 1;
}

void SymbolModel::update() {
  if ((total += update_cycle) > kSymMaxCount) {  // halve the counts
    total = 0;
    for (auto& c : count) total += (c = (c + 1) >> 1);
  }
  const uint32_t scale = 0x80000000u / total;
  uint32_t sum = 0;
  if (table.empty()) {
    for (uint32_t k = 0; k < symbols; ++k) {
      dist[k] = (scale * sum) >> (31 - kSymLengthShift);
      sum += count[k];
    }
  } else {
    uint32_t s = 0;
    for (uint32_t k = 0; k < symbols; ++k) {
      dist[k] = (scale * sum) >> (31 - kSymLengthShift);
      sum += count[k];
      const uint32_t w = dist[k] >> table_shift;
      while (s < w) table[++s] = k - 1;
    }
    table[0] = 0;
    while (s <= table_size) table[++s] = symbols - 1;
  }
  update_cycle = (5 * update_cycle) >> 2;
  const uint32_t max_cycle = (symbols + 6) << 3;
  if (update_cycle > max_cycle) update_cycle = max_cycle;
  until_update = update_cycle;
}

void ArithEncoder::carry() {
  size_t p = out_->size();
  while (p > start_) {
    --p;
    uint8_t& b = (*out_)[p];
    if (b == 0xFF) {
      b = 0;
    } else {
      ++b;
      return;
    }
  }
}

void ArithEncoder::done() {
  const uint32_t b = base_;
  bool another_byte = true;
  if (length_ > 2 * kMinLength) {
    base_ += kMinLength;
    length_ = kMinLength >> 1;
  } else {
    base_ += kMinLength >> 1;
    length_ = kMinLength >> 9;
    another_byte = false;
  }
  if (b > base_) carry();
  renorm();
  out_->push_back(0);
  out_->push_back(0);
  if (another_byte) out_->push_back(0);
}

}  // namespace terraseg::laz
