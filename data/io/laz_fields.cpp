#include "data/io/laz_fields.hpp"

#include <cmath>

namespace terraseg::laz {
namespace {

constexpr int32_t kMulti = 500;         // largest multiple coded directly
constexpr int32_t kMultiMinus = -10;    // most negative multiple coded directly
constexpr uint32_t kMultiUnchangedV2 = kMulti - kMultiMinus + 1;  // 511 (v2 only)

bool fits32(int64_t d) { return d == static_cast<int64_t>(static_cast<int32_t>(d)); }

int32_t quantize(float f) {
  if (f > 1e9f) f = 1e9f;
  if (f < -1e9f) f = -1e9f;
  return f >= 0 ? static_cast<int32_t>(f + 0.5f) : static_cast<int32_t>(f - 0.5f);
}

}  // namespace

GpsCodec::GpsCodec(bool v3, bool decoder)
    : v3_(v3),
      multi_(v3 ? kMulti - kMultiMinus + 5 : kMulti - kMultiMinus + 6, decoder),
      zero_(v3 ? 5 : 6, decoder),
      ic_(32, 9, decoder),
      zero_diff32_(v3 ? 0 : 1),
      zero_full_(v3 ? 1 : 2),
      multi_full_(v3 ? kMulti - kMultiMinus + 1 : kMulti - kMultiMinus + 2) {}

void GpsCodec::reset(uint64_t first) {
  multi_.reset();
  zero_.reset();
  ic_.reset();
  last_ = next_ = 0;
  for (int k = 0; k < 4; ++k) time_[k] = diff_[k] = extreme_[k] = 0;
  time_[0] = first;
}

void GpsCodec::count_extreme(int32_t diff) {
  if (++extreme_[last_] > 3) {
    diff_[last_] = diff;
    extreme_[last_] = 0;
  }
}

void GpsCodec::decode_full(ArithDecoder& d) {
  next_ = (next_ + 1) & 3;
  const uint32_t hi = static_cast<uint32_t>(ic_.decompress(d, static_cast<int32_t>(time_[last_] >> 32), 8));
  time_[next_] = (uint64_t(hi) << 32) | d.read_int();
  last_ = next_;
  diff_[last_] = 0;
  extreme_[last_] = 0;
}

// Difference coded after a multiplier symbol below 511 (other than 1).
int32_t GpsCodec::decode_multiple(ArithDecoder& d, uint32_t multi) {
  const int32_t last = diff_[last_];
  int32_t diff;
  if (multi == 0) {
    diff = ic_.decompress(d, 0, 7);
    count_extreme(diff);
  } else if (multi < static_cast<uint32_t>(kMulti)) {
    diff = ic_.decompress(d, wrap_mul(static_cast<int32_t>(multi), last), multi < 10 ? 2 : 3);
  } else if (multi == static_cast<uint32_t>(kMulti)) {
    diff = ic_.decompress(d, wrap_mul(kMulti, last), 4);
    count_extreme(diff);
  } else {
    const int32_t m = kMulti - static_cast<int32_t>(multi);
    if (m > kMultiMinus) {
      diff = ic_.decompress(d, wrap_mul(m, last), 5);
    } else {
      diff = ic_.decompress(d, wrap_mul(kMultiMinus, last), 6);
      count_extreme(diff);
    }
  }
  return diff;
}

uint64_t GpsCodec::decode(ArithDecoder& d) {
  for (int hop = 0; hop < 2; ++hop) {
    if (diff_[last_] == 0) {
      const uint32_t sym = d.decode_symbol(zero_);
      if (!v3_ && sym == 0) return time_[last_];
      if (sym == zero_diff32_) {
        diff_[last_] = ic_.decompress(d, 0, 0);
        time_[last_] += static_cast<uint64_t>(static_cast<int64_t>(diff_[last_]));
        extreme_[last_] = 0;
        return time_[last_];
      }
      if (sym == zero_full_) {
        decode_full(d);
        return time_[last_];
      }
      last_ = (last_ + sym - zero_full_) & 3;  // another sequence
    } else {
      const uint32_t sym = d.decode_symbol(multi_);
      if (sym == 1) {
        time_[last_] += static_cast<uint64_t>(static_cast<int64_t>(ic_.decompress(d, diff_[last_], 1)));
        extreme_[last_] = 0;
        return time_[last_];
      }
      if (sym < kMultiUnchangedV2) {
        time_[last_] += static_cast<uint64_t>(static_cast<int64_t>(decode_multiple(d, sym)));
        return time_[last_];
      }
      if (!v3_ && sym == kMultiUnchangedV2) return time_[last_];
      if (sym == multi_full_) {
        decode_full(d);
        return time_[last_];
      }
      last_ = (last_ + sym - multi_full_) & 3;
    }
  }
  d.corrupt = true;  // valid streams switch sequence at most once per point
  return time_[last_];
}

int GpsCodec::switch_sequence(uint64_t t) const {
  for (int i = 1; i < 4; ++i)
    if (fits32(static_cast<int64_t>(t - time_[(last_ + i) & 3]))) return i;
  return 0;
}

void GpsCodec::encode_full(ArithEncoder& e, uint64_t t) {
  ic_.compress(e, static_cast<int32_t>(time_[last_] >> 32), static_cast<int32_t>(t >> 32), 8);
  e.write_int(static_cast<uint32_t>(t));
  next_ = (next_ + 1) & 3;
  last_ = next_;
  diff_[last_] = 0;
  extreme_[last_] = 0;
  time_[last_] = t;
}

void GpsCodec::encode_multiple(ArithEncoder& e, int32_t diff) {
  const int32_t last = diff_[last_];
  const int32_t multi = quantize(static_cast<float>(diff) / static_cast<float>(last));
  if (multi == 1) {
    e.encode_symbol(multi_, 1);
    ic_.compress(e, last, diff, 1);
    extreme_[last_] = 0;
  } else if (multi > 0) {
    if (multi < kMulti) {
      e.encode_symbol(multi_, static_cast<uint32_t>(multi));
      ic_.compress(e, wrap_mul(multi, last), diff, multi < 10 ? 2 : 3);
    } else {
      e.encode_symbol(multi_, kMulti);
      ic_.compress(e, wrap_mul(kMulti, last), diff, 4);
      count_extreme(diff);
    }
  } else if (multi < 0) {
    if (multi > kMultiMinus) {
      e.encode_symbol(multi_, static_cast<uint32_t>(kMulti - multi));
      ic_.compress(e, wrap_mul(multi, last), diff, 5);
    } else {
      e.encode_symbol(multi_, static_cast<uint32_t>(kMulti - kMultiMinus));
      ic_.compress(e, wrap_mul(kMultiMinus, last), diff, 6);
      count_extreme(diff);
    }
  } else {
    e.encode_symbol(multi_, 0);
    ic_.compress(e, 0, diff, 7);
    count_extreme(diff);
  }
}

void GpsCodec::encode(ArithEncoder& e, uint64_t t) {
  const bool zero = diff_[last_] == 0;
  if (!v3_ && t == time_[last_]) {
    e.encode_symbol(zero ? zero_ : multi_, zero ? 0 : kMultiUnchangedV2);
    return;
  }
  const int64_t d64 = static_cast<int64_t>(t - time_[last_]);
  if (fits32(d64)) {
    const int32_t d = static_cast<int32_t>(d64);
    if (zero) {
      e.encode_symbol(zero_, zero_diff32_);
      ic_.compress(e, 0, d, 0);
      diff_[last_] = d;
      extreme_[last_] = 0;
    } else {
      encode_multiple(e, d);
    }
    time_[last_] = t;
    return;
  }
  if (const int i = switch_sequence(t)) {
    e.encode_symbol(zero ? zero_ : multi_, (zero ? zero_full_ : multi_full_) + static_cast<uint32_t>(i));
    last_ = (last_ + static_cast<uint32_t>(i)) & 3;
    encode(e, t);
    return;
  }
  e.encode_symbol(zero ? zero_ : multi_, zero ? zero_full_ : multi_full_);
  encode_full(e, t);
}

RgbCodec::RgbCodec(bool dec)
    : used_(128, dec),
      diff_{SymbolModel(256, dec), SymbolModel(256, dec), SymbolModel(256, dec),
            SymbolModel(256, dec), SymbolModel(256, dec), SymbolModel(256, dec)} {}

void RgbCodec::reset(const uint16_t rgb[3]) {
  used_.reset();
  for (auto& m : diff_) m.reset();
  for (int c = 0; c < 3; ++c) last_[c] = rgb[c];
}

void RgbCodec::decode(ArithDecoder& d, uint16_t out[3]) {
  const uint16_t* l = last_;
  const uint32_t sym = d.decode_symbol(used_);
  int lo = l[0] & 0xFF, hi = l[0] >> 8;
  if (sym & 1) lo = u8_fold(static_cast<int>(d.decode_symbol(diff_[0])) + lo);
  if (sym & 2) hi = u8_fold(static_cast<int>(d.decode_symbol(diff_[1])) + hi);
  out[0] = static_cast<uint16_t>(lo | (hi << 8));
  if (sym & 64) {
    int dl = lo - (l[0] & 0xFF);
    int g_lo = l[1] & 0xFF, b_lo = l[2] & 0xFF;
    if (sym & 4) g_lo = u8_fold(static_cast<int>(d.decode_symbol(diff_[2])) + u8_clamp(dl + (l[1] & 0xFF)));
    if (sym & 16) {
      dl = (dl + g_lo - (l[1] & 0xFF)) / 2;
      b_lo = u8_fold(static_cast<int>(d.decode_symbol(diff_[4])) + u8_clamp(dl + (l[2] & 0xFF)));
    }
    int dh = hi - (l[0] >> 8);
    int g_hi = l[1] >> 8, b_hi = l[2] >> 8;
    if (sym & 8) g_hi = u8_fold(static_cast<int>(d.decode_symbol(diff_[3])) + u8_clamp(dh + (l[1] >> 8)));
    if (sym & 32) {
      dh = (dh + g_hi - (l[1] >> 8)) / 2;
      b_hi = u8_fold(static_cast<int>(d.decode_symbol(diff_[5])) + u8_clamp(dh + (l[2] >> 8)));
    }
    out[1] = static_cast<uint16_t>(g_lo | (g_hi << 8));
    out[2] = static_cast<uint16_t>(b_lo | (b_hi << 8));
  } else {
    out[1] = out[2] = out[0];
  }
  for (int c = 0; c < 3; ++c) last_[c] = out[c];
}

void RgbCodec::encode(ArithEncoder& e, const uint16_t v[3]) {
  const uint16_t* l = last_;
  uint32_t sym = 0;
  for (int c = 0; c < 3; ++c) {
    sym |= uint32_t((l[c] & 0xFF) != (v[c] & 0xFF)) << (2 * c);
    sym |= uint32_t((l[c] >> 8) != (v[c] >> 8)) << (2 * c + 1);
  }
  sym |= uint32_t(v[1] != v[0] || v[2] != v[0]) << 6;
  e.encode_symbol(used_, sym);
  int dl = 0, dh = 0;
  if (sym & 1) {
    dl = (v[0] & 0xFF) - (l[0] & 0xFF);
    e.encode_symbol(diff_[0], u8_fold(dl));
  }
  if (sym & 2) {
    dh = (v[0] >> 8) - (l[0] >> 8);
    e.encode_symbol(diff_[1], u8_fold(dh));
  }
  if (sym & 64) {
    if (sym & 4) e.encode_symbol(diff_[2], u8_fold((v[1] & 0xFF) - u8_clamp(dl + (l[1] & 0xFF))));
    if (sym & 16) {
      dl = (dl + (v[1] & 0xFF) - (l[1] & 0xFF)) / 2;
      e.encode_symbol(diff_[4], u8_fold((v[2] & 0xFF) - u8_clamp(dl + (l[2] & 0xFF))));
    }
    if (sym & 8) e.encode_symbol(diff_[3], u8_fold((v[1] >> 8) - u8_clamp(dh + (l[1] >> 8))));
    if (sym & 32) {
      dh = (dh + (v[1] >> 8) - (l[1] >> 8)) / 2;
      e.encode_symbol(diff_[5], u8_fold((v[2] >> 8) - u8_clamp(dh + (l[2] >> 8))));
    }
  }
  for (int c = 0; c < 3; ++c) last_[c] = v[c];
}

}  // namespace terraseg::laz
