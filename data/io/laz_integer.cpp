#include "data/io/laz_integer.hpp"

namespace terraseg::laz {

IntegerCodec::IntegerCodec(uint32_t bits, uint32_t contexts, bool decoder, uint32_t bits_high)
    : bits_(bits), contexts_(contexts), bits_high_(bits_high) {
  if (bits_ > 0 && bits_ < 32) {
    corr_bits_ = bits_;
    corr_range_ = 1u << bits_;
    corr_min_ = -static_cast<int32_t>(corr_range_ / 2);
    corr_max_ = corr_min_ + static_cast<int32_t>(corr_range_ - 1);
  }
  mbits_.reserve(contexts_);
  for (uint32_t i = 0; i < contexts_; ++i) mbits_.emplace_back(corr_bits_ + 1, decoder);
  corr_.reserve(corr_bits_ + 1);
  // corr_[k] models correctors of bit length k; k = 0 is a single bit coded with corr0_,
  // so slot 0 stays an unused two-symbol model that keeps the index equal to k.
  corr_.emplace_back(2, decoder);
  for (uint32_t i = 1; i <= corr_bits_; ++i) corr_.emplace_back(1u << (i <= bits_high_ ? i : bits_high_), decoder);
}

void IntegerCodec::reset() {
  for (auto& m : mbits_) m.reset();
  corr0_.reset();
  for (size_t i = 1; i < corr_.size(); ++i) corr_[i].reset();
  k_ = 0;
}

void IntegerCodec::write_corrector(ArithEncoder& e, int32_t c, SymbolModel& mbits) {
  // Smallest k with c in [-(2^k - 1), 2^k].
  uint32_t c1 = c <= 0 ? static_cast<uint32_t>(0) - static_cast<uint32_t>(c) : static_cast<uint32_t>(c) - 1u;
  k_ = 0;
  while (c1) {
    c1 >>= 1;
    ++k_;
  }
  e.encode_symbol(mbits, k_);
  if (k_ == 0) {
    e.encode_bit(corr0_, static_cast<uint32_t>(c));
    return;
  }
  // Into [0, 2^k - 1]: negatives shifted up by 2^k - 1, positives down by one.
  uint32_t u = c < 0 ? static_cast<uint32_t>(c) + static_cast<uint32_t>((uint64_t(1) << k_) - 1)
                     : static_cast<uint32_t>(c) - 1u;
  if (k_ <= bits_high_) {
    e.encode_symbol(corr_[k_], u);
  } else {
    const uint32_t k1 = k_ - bits_high_;
    const uint32_t low = u & ((1u << k1) - 1u);
    e.encode_symbol(corr_[k_], u >> k1);
    e.write_bits(k1, low);
  }
}

}  // namespace terraseg::laz
