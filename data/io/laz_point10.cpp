#include "data/io/laz_point10.hpp"
#include "data/io/bytes.hpp"

#include <cstdlib>
#include <cstring>

namespace terraseg::laz {
namespace {

// Context of (number of returns n, return number r) pairs, as the LAZ
// specification tabulates it (invalid pairs get contexts of their own).
constexpr uint8_t kReturnMap[8][8] = {
    {15, 14, 13, 12, 11, 10, 9, 8}, {14, 0, 1, 3, 6, 10, 10, 9},   {13, 1, 2, 4, 7, 11, 11, 10},
    {12, 3, 4, 5, 8, 12, 12, 11},   {11, 6, 7, 8, 9, 13, 13, 12},  {10, 10, 11, 12, 13, 14, 14, 13},
    {9, 10, 11, 12, 13, 14, 15, 14}, {8, 9, 10, 11, 12, 13, 14, 15}};
inline uint32_t return_level(uint32_t n, uint32_t r) { return n > r ? n - r : r - n; }

using bytes::ld;
using bytes::st;

}  // namespace

Point10Codec::Point10Codec(bool dec)
    : decoder_(dec),
      changed_(64, dec),
      intensity_(16, 4, dec),
      scan_rank_{SymbolModel(256, dec), SymbolModel(256, dec)},
      source_(16, 1, dec),
      dx_(32, 2, dec),
      dy_(32, 22, dec),
      z_(32, 20, dec) {}

SymbolModel& Point10Codec::lazy(std::unique_ptr<SymbolModel>* models, uint8_t index) {
  if (!models[index]) models[index] = std::make_unique<SymbolModel>(256, decoder_);
  return *models[index];
}

void Point10Codec::reset(const uint8_t* first) {
  for (int i = 0; i < 16; ++i) {
    mx_[i].reset();
    my_[i].reset();
    last_intensity_[i] = 0;
  }
  for (auto& h : last_height_) h = 0;
  changed_.reset();
  intensity_.reset();
  scan_rank_[0].reset();
  scan_rank_[1].reset();
  source_.reset();
  for (int i = 0; i < 256; ++i) {
    if (bit_byte_[i]) bit_byte_[i]->reset();
    if (class_[i]) class_[i]->reset();
    if (user_[i]) user_[i]->reset();
  }
  dx_.reset();
  dy_.reset();
  z_.reset();
  std::memcpy(last_, first, 20);
  last_[12] = last_[13] = 0;  // intensity is predicted from last_intensity_
}

void Point10Codec::code_xyz_decode(ArithDecoder& d, uint32_t n, uint32_t m, uint32_t l) {
  const uint32_t single = n == 1;
  int32_t diff = dx_.decompress(d, mx_[m].get(), single);
  st(last_, wrap_add(ld<int32_t>(last_), diff));
  mx_[m].add(diff);
  diff = dy_.decompress(d, my_[m].get(), single + k_context(dx_.k(), 20));
  st(last_ + 4, wrap_add(ld<int32_t>(last_ + 4), diff));
  my_[m].add(diff);
  const int32_t z = z_.decompress(d, last_height_[l], single + k_context((dx_.k() + dy_.k()) / 2, 18));
  st(last_ + 8, z);
  last_height_[l] = z;
}

void Point10Codec::decode(ArithDecoder& d, uint8_t* out) {
  const uint32_t cv = d.decode_symbol(changed_);
  if (cv & 32) last_[14] = static_cast<uint8_t>(d.decode_symbol(lazy(bit_byte_, last_[14])));
  const uint32_t r = last_[14] & 7, n = (last_[14] >> 3) & 7, m = kReturnMap[n][r], l = return_level(n, r);
  if (cv) {
    if (cv & 16) last_intensity_[m] = static_cast<uint16_t>(intensity_.decompress(d, last_intensity_[m], m < 3 ? m : 3));
    st(last_ + 12, last_intensity_[m]);
    if (cv & 8) last_[15] = static_cast<uint8_t>(d.decode_symbol(lazy(class_, last_[15])));
    if (cv & 4) last_[16] = u8_fold(static_cast<int>(d.decode_symbol(scan_rank_[(last_[14] >> 6) & 1])) + last_[16]);
    if (cv & 2) last_[17] = static_cast<uint8_t>(d.decode_symbol(lazy(user_, last_[17])));
    if (cv & 1) st(last_ + 18, static_cast<uint16_t>(source_.decompress(d, ld<uint16_t>(last_ + 18), 0)));
  }
  code_xyz_decode(d, n, m, l);
  std::memcpy(out, last_, 20);
}

void Point10Codec::encode(ArithEncoder& e, const uint8_t* p) {
  const uint32_t r = p[14] & 7, n = (p[14] >> 3) & 7, m = kReturnMap[n][r], l = return_level(n, r);
  const uint16_t inten = ld<uint16_t>(p + 12);
  const uint32_t cv = (uint32_t(last_[14] != p[14]) << 5) | (uint32_t(last_intensity_[m] != inten) << 4) |
                      (uint32_t(last_[15] != p[15]) << 3) | (uint32_t(last_[16] != p[16]) << 2) |
                      (uint32_t(last_[17] != p[17]) << 1) | uint32_t(ld<uint16_t>(last_ + 18) != ld<uint16_t>(p + 18));
  e.encode_symbol(changed_, cv);
  if (cv & 32) e.encode_symbol(lazy(bit_byte_, last_[14]), p[14]);
  if (cv & 16) {
    intensity_.compress(e, last_intensity_[m], inten, m < 3 ? m : 3);
    last_intensity_[m] = inten;
  }
  if (cv & 8) e.encode_symbol(lazy(class_, last_[15]), p[15]);
  if (cv & 4) e.encode_symbol(scan_rank_[(p[14] >> 6) & 1], u8_fold(p[16] - last_[16]));
  if (cv & 2) e.encode_symbol(lazy(user_, last_[17]), p[17]);
  if (cv & 1) source_.compress(e, ld<uint16_t>(last_ + 18), ld<uint16_t>(p + 18), 0);
  const uint32_t single = n == 1;
  int32_t diff = wrap_sub(ld<int32_t>(p), ld<int32_t>(last_));
  dx_.compress(e, mx_[m].get(), diff, single);
  mx_[m].add(diff);
  diff = wrap_sub(ld<int32_t>(p + 4), ld<int32_t>(last_ + 4));
  dy_.compress(e, my_[m].get(), diff, single + k_context(dx_.k(), 20));
  my_[m].add(diff);
  const int32_t z = ld<int32_t>(p + 8);
  z_.compress(e, last_height_[l], z, single + k_context((dx_.k() + dy_.k()) / 2, 18));
  last_height_[l] = z;
  std::memcpy(last_, p, 20);
}

BytesCodec::BytesCodec(size_t n, bool dec) : last_(n, 0) {
  m_.reserve(n);
  for (size_t i = 0; i < n; ++i) m_.emplace_back(256, dec);
}

void BytesCodec::reset(const uint8_t* first) {
  for (auto& m : m_) m.reset();
  std::memcpy(last_.data(), first, last_.size());
}

PointwiseChunkCodec::PointwiseChunkCodec(const LaszipVlr& vlr, bool dec)
    : point_(dec), gps_(false, dec), rgb_(dec) {
  for (const auto& it : vlr.items) {
    if (it.type == kItemGps11) {
      has_gps_ = true;
      gps_at_ = rec_len_;
    } else if (it.type == kItemRgb12) {
      has_rgb_ = true;
      rgb_at_ = rec_len_;
    } else if (it.type == kItemByte) {
      bytes_at_ = rec_len_;
      bytes_ = std::make_unique<BytesCodec>(it.size, dec);
    }
    rec_len_ += it.size;
  }
}

void PointwiseChunkCodec::reset(const uint8_t* first) {
  point_.reset(first);
  if (has_gps_) gps_.reset(ld<uint64_t>(first + gps_at_));
  if (has_rgb_) {
    uint16_t c[3] = {ld<uint16_t>(first + rgb_at_), ld<uint16_t>(first + rgb_at_ + 2), ld<uint16_t>(first + rgb_at_ + 4)};
    rgb_.reset(c);
  }
  if (bytes_) bytes_->reset(first + bytes_at_);
}

void PointwiseChunkCodec::decode(const uint8_t* data, size_t size, size_t n, uint8_t* out) {
  if (n == 0) return;
  if (size < rec_len_ + 4) throw CorruptChunk("chunk of " + std::to_string(size) + " bytes is too short");
  std::memcpy(out, data, rec_len_);
  reset(out);
  dec_.init(data + rec_len_, size - rec_len_);
  for (size_t i = 1; i < n; ++i) {
    uint8_t* p = out + i * rec_len_;
    point_.decode(dec_, p);
    if (has_gps_) st(p + gps_at_, gps_.decode(dec_));
    if (has_rgb_) {
      uint16_t c[3];
      rgb_.decode(dec_, c);
      std::memcpy(p + rgb_at_, c, 6);
    }
    if (bytes_) bytes_->decode(dec_, p + bytes_at_);
  }
  if (dec_.corrupt || dec_.overrun() > 0 || dec_.consumed() != size - rec_len_)
    throw CorruptChunk("the coded stream does not decode (" + std::to_string(dec_.consumed()) + " of " +
                       std::to_string(size - rec_len_) + " bytes used)");
}

void PointwiseChunkCodec::encode(const uint8_t* recs, size_t n, std::vector<uint8_t>& out) {
  if (n == 0) return;
  out.insert(out.end(), recs, recs + rec_len_);
  reset(recs);
  enc_.init(&out);
  for (size_t i = 1; i < n; ++i) {
    const uint8_t* p = recs + i * rec_len_;
    point_.encode(enc_, p);
    if (has_gps_) gps_.encode(enc_, ld<uint64_t>(p + gps_at_));
    if (has_rgb_) {
      const uint16_t c[3] = {ld<uint16_t>(p + rgb_at_), ld<uint16_t>(p + rgb_at_ + 2), ld<uint16_t>(p + rgb_at_ + 4)};
      rgb_.encode(enc_, c);
    }
    if (bytes_) bytes_->encode(enc_, p + bytes_at_);
  }
  enc_.done();
}

}  // namespace terraseg::laz
