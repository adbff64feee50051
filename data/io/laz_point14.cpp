#include "data/io/laz_point14.hpp"
#include "data/io/bytes.hpp"

#include <cstring>

namespace terraseg::laz {
namespace {

// Context of (number of returns n, return number r), as the LAZ
// specification tabulates it for 16 returns (6 contexts).
constexpr uint8_t kReturnMap6[16][16] = {
    {0, 1, 2, 3, 4, 5, 3, 4, 4, 5, 5, 5, 5, 5, 5, 5}, {1, 0, 1, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3},
    {2, 1, 2, 4, 4, 4, 4, 4, 4, 4, 4, 3, 3, 3, 3, 3}, {3, 3, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4}, {5, 3, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4},
    {3, 3, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4, 4}, {4, 3, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4, 4},
    {4, 3, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4, 4}, {5, 3, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4, 4},
    {5, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 4, 4, 4, 4, 4}, {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 4, 4, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5, 4, 4}, {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5, 4},
    {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5, 5}, {5, 3, 3, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 5, 5}};
// Penetration level |n - r|, capped at 7 (8 contexts).
inline uint32_t level8(uint32_t n, uint32_t r) {
  const uint32_t d = n > r ? n - r : r - n;
  return d < 7 ? d : 7;
}
// Single (3) / first (1) / last (2) / intermediate (0) return.
inline uint32_t return_kind(uint32_t r, uint32_t n) { return (r == 1 ? 1u : 0u) + (r >= n ? 2u : 0u); }

using bytes::ld;
using bytes::st;

}  // namespace

void Point14::load(const uint8_t* p) {
  x = ld<int32_t>(p);
  y = ld<int32_t>(p + 4);
  z = ld<int32_t>(p + 8);
  intensity = ld<uint16_t>(p + 12);
  ret = p[14] & 15;
  nret = p[14] >> 4;
  class_flags = p[15] & 15;
  channel = (p[15] >> 4) & 3;
  scan_dir = (p[15] >> 6) & 1;
  edge = p[15] >> 7;
  cls = p[16];
  user = p[17];
  scan = ld<int16_t>(p + 18);
  source = ld<uint16_t>(p + 20);
  gps = ld<uint64_t>(p + 22);
}

void Point14::store(uint8_t* p) const {
  st(p, x);
  st(p + 4, y);
  st(p + 8, z);
  st(p + 12, intensity);
  p[14] = static_cast<uint8_t>(ret | (nret << 4));
  p[15] = static_cast<uint8_t>(class_flags | (channel << 4) | (scan_dir << 6) | (edge << 7));
  p[16] = cls;
  p[17] = user;
  st(p + 18, scan);
  st(p + 20, source);
  st(p + 22, gps);
}

// Everything coded per scanner channel.
struct LayeredChunkCodec::Context {
  Context(bool dec, size_t nbytes)
      : decoder(dec),
        changed{SymbolModel(128, dec), SymbolModel(128, dec), SymbolModel(128, dec), SymbolModel(128, dec),
                SymbolModel(128, dec), SymbolModel(128, dec), SymbolModel(128, dec), SymbolModel(128, dec)},
        channel(3, dec),
        return_same_gps(13, dec),
        dx(32, 2, dec),
        dy(32, 22, dec),
        z(32, 20, dec),
        intensity(16, 4, dec),
        scan(16, 2, dec),
        source(16, 1, dec),
        gps(true, dec),
        rgb(dec),
        nir_used(4, dec),
        nir_diff{SymbolModel(256, dec), SymbolModel(256, dec)},
        last_bytes(nbytes, 0) {
    bytes.reserve(nbytes);
    for (size_t i = 0; i < nbytes; ++i) bytes.emplace_back(256, dec);
  }
  SymbolModel& lazy(std::unique_ptr<SymbolModel>* models, uint32_t index, uint32_t symbols) {
    if (!models[index]) models[index] = std::make_unique<SymbolModel>(symbols, decoder);
    return *models[index];
  }

  bool decoder;
  bool unused = true;
  Point14 last;
  SymbolModel changed[8];
  SymbolModel channel;
  std::unique_ptr<SymbolModel> nret[16], ret[16];
  SymbolModel return_same_gps;
  IntegerCodec dx, dy, z;
  Median5 mx[12], my[12];
  int32_t last_z[8] = {0};
  std::unique_ptr<SymbolModel> cls[64], flags[64], user[64];
  IntegerCodec intensity;
  uint16_t last_intensity[8] = {0};
  IntegerCodec scan, source;
  GpsCodec gps;
  RgbCodec rgb;
  SymbolModel nir_used;
  SymbolModel nir_diff[2];
  uint16_t last_nir = 0;
  std::vector<SymbolModel> bytes;
  std::vector<uint8_t> last_bytes;
};

LayeredChunkCodec::LayeredChunkCodec(const LaszipVlr& vlr, bool dec) : decoder_(dec) {
  for (const auto& it : vlr.items) {
    if (it.type == kItemRgb14 || it.type == kItemRgbNir14) {
      has_rgb_ = true;
      rgb_at_ = rec_len_;
      rgb_layer_ = layers_++;
      if (it.type == kItemRgbNir14) {
        has_nir_ = true;
        nir_at_ = rec_len_ + 6;
        nir_layer_ = layers_++;
      }
    } else if (it.type == kItemByte14) {
      nbytes_ = it.size;
      bytes_at_ = rec_len_;
      bytes_layer_ = layers_;
      layers_ += nbytes_;
    }
    rec_len_ += it.size;
  }
  if (dec) {
    dec_.resize(layers_);
  } else {
    enc_.resize(layers_);
    out_.resize(layers_);
  }
  size_.assign(layers_, 0);
  changed_.assign(layers_, 0);
}

LayeredChunkCodec::~LayeredChunkCodec() = default;

LayeredChunkCodec::Context& LayeredChunkCodec::context(uint32_t c) {
  if (!ctx_[c]) ctx_[c] = std::make_unique<Context>(decoder_, nbytes_);
  return *ctx_[c];
}

// Starts context c from the last state of `seed` (or the chunk's first record).
void LayeredChunkCodec::start_context(uint32_t c, const Context* seed, const uint8_t* first) {
  Context& x = context(c);
  if (seed) {
    x.last = seed->last;
  } else {
    x.last.load(first);
  }
  x.last.gps_change = false;
  for (auto& m : x.changed) m.reset();
  x.channel.reset();
  for (int i = 0; i < 16; ++i) {
    if (x.nret[i]) x.nret[i]->reset();
    if (x.ret[i]) x.ret[i]->reset();
  }
  x.return_same_gps.reset();
  x.dx.reset();
  x.dy.reset();
  for (int i = 0; i < 12; ++i) {
    x.mx[i].reset();
    x.my[i].reset();
  }
  x.z.reset();
  for (auto& v : x.last_z) v = x.last.z;
  for (int i = 0; i < 64; ++i) {
    if (x.cls[i]) x.cls[i]->reset();
    if (x.flags[i]) x.flags[i]->reset();
    if (x.user[i]) x.user[i]->reset();
  }
  x.intensity.reset();
  for (auto& v : x.last_intensity) v = x.last.intensity;
  x.scan.reset();
  x.source.reset();
  x.gps.reset(x.last.gps);
  if (has_rgb_) {
    uint16_t rgb[3];
    if (seed) std::memcpy(rgb, seed->rgb.last(), 6);
    else std::memcpy(rgb, first + rgb_at_, 6);
    x.rgb.reset(rgb);
  }
  if (has_nir_) {
    x.nir_used.reset();
    x.nir_diff[0].reset();
    x.nir_diff[1].reset();
    x.last_nir = seed ? seed->last_nir : ld<uint16_t>(first + nir_at_);
  }
  for (auto& m : x.bytes) m.reset();
  if (nbytes_) std::memcpy(x.last_bytes.data(), seed ? seed->last_bytes.data() : first + bytes_at_, nbytes_);
  x.unused = false;
}

void LayeredChunkCodec::start_chunk(const uint8_t* first) {
  for (auto& c : ctx_)
    if (c) c->unused = true;
  cur_ = (first[15] >> 4) & 3;
  start_context(cur_, nullptr, first);
}

// ---------------------------------------------------------------- decoding

void LayeredChunkCodec::read_layers(const uint8_t* data, size_t size, size_t n) {
  const size_t head = rec_len_ + 4 + 4 * layers_;
  if (size < head) throw CorruptChunk("chunk of " + std::to_string(size) + " bytes is too short");
  const uint32_t count = ld<uint32_t>(data + rec_len_);
  if (count != n)
    throw CorruptChunk("chunk holds " + std::to_string(count) + " points, the chunk table says " + std::to_string(n));
  size_t pos = head;
  for (size_t l = 0; l < layers_; ++l) {
    size_[l] = ld<uint32_t>(data + rec_len_ + 4 + 4 * l);
    if (size_[l] > size - pos) throw CorruptChunk("layer " + std::to_string(l) + " runs past the chunk");
    changed_[l] = size_[l] > 0 && (l != kLayerXY || n > 1);
    if (changed_[l]) dec_[l].init(data + pos, size_[l]);
    pos += size_[l];
  }
  if (pos != size) throw CorruptChunk("layer sizes do not add up to the chunk size");
  if (n > 1 && !changed_[kLayerXY]) throw CorruptChunk("the coordinate layer is empty");
}

void LayeredChunkCodec::check_layers() const {
  for (size_t l = 0; l < layers_; ++l) {
    if (!changed_[l]) continue;
    const ArithDecoder& d = dec_[l];
    if (d.corrupt || d.overrun() > 0 || d.consumed() != size_[l])
      throw CorruptChunk("layer " + std::to_string(l) + " does not decode (" + std::to_string(d.consumed()) + " of " +
                         std::to_string(size_[l]) + " bytes used)");
  }
}

void LayeredChunkCodec::decode(const uint8_t* data, size_t size, size_t n, uint8_t* out) {
  if (n == 0) return;
  read_layers(data, size, n);
  std::memcpy(out, data, rec_len_);
  start_chunk(out);
  for (size_t i = 1; i < n; ++i) decode_point(out + i * rec_len_);
  check_layers();
}

void LayeredChunkCodec::decode_point(uint8_t* rec) {
  ArithDecoder& dxy = dec_[kLayerXY];
  Context* c = ctx_[cur_].get();
  const uint32_t lpr = return_kind(c->last.ret, c->last.nret) + (c->last.gps_change ? 4 : 0);
  const uint32_t cv = dxy.decode_symbol(c->changed[lpr]);
  if (cv & 64) {  // scanner channel changed
    const uint32_t next = (cur_ + dxy.decode_symbol(c->channel) + 1) & 3;
    if (!ctx_[next] || ctx_[next]->unused) start_context(next, c, nullptr);
    cur_ = next;
    c = ctx_[cur_].get();
    c->last.channel = static_cast<uint8_t>(next);
  }
  Point14& p = c->last;
  const uint32_t gpsc = (cv >> 4) & 1;
  if (cv & 4) p.nret = static_cast<uint8_t>(dxy.decode_symbol(c->lazy(c->nret, p.nret, 16)));
  switch (cv & 3) {
    case 1: p.ret = (p.ret + 1) & 15; break;
    case 2: p.ret = (p.ret + 15) & 15; break;
    case 3:
      if (gpsc) p.ret = static_cast<uint8_t>(dxy.decode_symbol(c->lazy(c->ret, p.ret, 16)));
      else p.ret = static_cast<uint8_t>((p.ret + dxy.decode_symbol(c->return_same_gps) + 2) & 15);
      break;
    default: break;
  }
  const uint32_t n = p.nret, r = p.ret, m = kReturnMap6[n][r], l = level8(n, r), cpr = return_kind(r, n);
  const uint32_t single = n == 1, idx = (m << 1) | gpsc;
  int32_t diff = c->dx.decompress(dxy, c->mx[idx].get(), single);
  p.x = wrap_add(p.x, diff);
  c->mx[idx].add(diff);
  diff = c->dy.decompress(dxy, c->my[idx].get(), single + k_context(c->dx.k(), 20));
  p.y = wrap_add(p.y, diff);
  c->my[idx].add(diff);
  if (changed_[kLayerZ]) {
    p.z = c->z.decompress(dec_[kLayerZ], c->last_z[l], single + k_context((c->dx.k() + c->dy.k()) / 2, 18));
    c->last_z[l] = p.z;
  }
  if (changed_[kLayerClass])
    p.cls = static_cast<uint8_t>(dec_[kLayerClass].decode_symbol(c->lazy(c->cls, ((p.cls & 0x1F) << 1) + (cpr == 3), 256)));
  if (changed_[kLayerFlags]) {
    const uint32_t f = dec_[kLayerFlags].decode_symbol(c->lazy(c->flags, p.flags(), 64));
    p.edge = (f >> 5) & 1;
    p.scan_dir = (f >> 4) & 1;
    p.class_flags = f & 15;
  }
  if (changed_[kLayerIntensity]) {
    uint16_t& li = c->last_intensity[(cpr << 1) | gpsc];
    li = static_cast<uint16_t>(c->intensity.decompress(dec_[kLayerIntensity], li, cpr));
    p.intensity = li;
  }
  if (changed_[kLayerScan] && (cv & 8)) p.scan = static_cast<int16_t>(c->scan.decompress(dec_[kLayerScan], p.scan, gpsc));
  if (changed_[kLayerUser]) p.user = static_cast<uint8_t>(dec_[kLayerUser].decode_symbol(c->lazy(c->user, p.user / 4, 256)));
  if (changed_[kLayerSource] && (cv & 32))
    p.source = static_cast<uint16_t>(c->source.decompress(dec_[kLayerSource], p.source, 0));
  if (changed_[kLayerGps] && gpsc) p.gps = c->gps.decode(dec_[kLayerGps]);
  p.store(rec);
  p.gps_change = gpsc != 0;
  decode_others(*c, rec);
}

void LayeredChunkCodec::decode_others(Context& c, uint8_t* rec) {
  if (has_rgb_) {
    uint16_t rgb[3];
    if (changed_[rgb_layer_]) c.rgb.decode(dec_[rgb_layer_], rgb);
    else std::memcpy(rgb, c.rgb.last(), 6);
    std::memcpy(rec + rgb_at_, rgb, 6);
  }
  if (has_nir_) {
    if (changed_[nir_layer_]) {
      ArithDecoder& d = dec_[nir_layer_];
      const uint32_t sym = d.decode_symbol(c.nir_used);
      int lo = c.last_nir & 0xFF, hi = c.last_nir >> 8;
      if (sym & 1) lo = u8_fold(static_cast<int>(d.decode_symbol(c.nir_diff[0])) + lo);
      if (sym & 2) hi = u8_fold(static_cast<int>(d.decode_symbol(c.nir_diff[1])) + hi);
      c.last_nir = static_cast<uint16_t>(lo | (hi << 8));
    }
    st(rec + nir_at_, c.last_nir);
  }
  for (size_t i = 0; i < nbytes_; ++i) {
    if (changed_[bytes_layer_ + i])
      c.last_bytes[i] = u8_fold(c.last_bytes[i] + static_cast<int>(dec_[bytes_layer_ + i].decode_symbol(c.bytes[i])));
    rec[bytes_at_ + i] = c.last_bytes[i];
  }
}

// ---------------------------------------------------------------- encoding

void LayeredChunkCodec::encode(const uint8_t* recs, size_t n, std::vector<uint8_t>& out) {
  if (n == 0) return;
  for (size_t l = 0; l < layers_; ++l) {
    out_[l].clear();
    enc_[l].init(&out_[l]);
    changed_[l] = 0;
  }
  start_chunk(recs);
  for (size_t i = 1; i < n; ++i) encode_point(recs + i * rec_len_);
  out.insert(out.end(), recs, recs + rec_len_);
  uint8_t b4[4];
  st(b4, static_cast<uint32_t>(n));
  out.insert(out.end(), b4, b4 + 4);
  for (size_t l = 0; l < layers_; ++l) {
    enc_[l].done();
    if (l != kLayerXY && !changed_[l]) out_[l].clear();
    st(b4, static_cast<uint32_t>(out_[l].size()));
    out.insert(out.end(), b4, b4 + 4);
  }
  for (size_t l = 0; l < layers_; ++l) out.insert(out.end(), out_[l].begin(), out_[l].end());
}

// Codes the changed-values symbol, the channel switch and the return counts;
// returns the changed values. `to` is the context of the point's channel.
uint32_t LayeredChunkCodec::encode_returns(Context& c, Context& to, const Point14& p, uint32_t lpr) {
  ArithEncoder& e = enc_[kLayerXY];
  const Point14& last = to.last;
  const uint32_t chan = p.channel != cur_;
  const uint32_t gpsc = p.gps != last.gps, psc = p.source != last.source, sac = p.scan != last.scan;
  const uint32_t nch = p.nret != last.nret;
  uint32_t rcode = 3;
  if (p.ret == last.ret) rcode = 0;
  else if (p.ret == ((last.ret + 1) & 15)) rcode = 1;
  else if (p.ret == ((last.ret + 15) & 15)) rcode = 2;
  const uint32_t cv = (chan << 6) | (psc << 5) | (gpsc << 4) | (sac << 3) | (nch << 2) | rcode;
  e.encode_symbol(c.changed[lpr], cv);
  if (chan) e.encode_symbol(c.channel, (p.channel - cur_ - 1) & 3);
  if (nch) e.encode_symbol(to.lazy(to.nret, last.nret, 16), p.nret);
  if (rcode == 3) {
    if (gpsc) e.encode_symbol(to.lazy(to.ret, last.ret, 16), p.ret);
    else e.encode_symbol(to.return_same_gps, (p.ret - last.ret - 2) & 15);
  }
  return cv;
}

void LayeredChunkCodec::encode_point(const uint8_t* rec) {
  Point14 p;
  p.load(rec);
  Context* c = ctx_[cur_].get();
  const uint32_t lpr = return_kind(c->last.ret, c->last.nret) + (c->last.gps_change ? 4 : 0);
  if (p.channel != cur_ && (!ctx_[p.channel] || ctx_[p.channel]->unused)) start_context(p.channel, c, nullptr);
  Context& t = *ctx_[p.channel];
  const uint32_t cv = encode_returns(*c, t, p, lpr);
  cur_ = p.channel;
  Point14& last = t.last;
  const uint32_t gpsc = (cv >> 4) & 1;
  const uint32_t n = p.nret, r = p.ret, m = kReturnMap6[n][r], l = level8(n, r), cpr = return_kind(r, n);
  const uint32_t single = n == 1, idx = (m << 1) | gpsc;
  ArithEncoder& exy = enc_[kLayerXY];
  int32_t diff = wrap_sub(p.x, last.x);
  t.dx.compress(exy, t.mx[idx].get(), diff, single);
  t.mx[idx].add(diff);
  diff = wrap_sub(p.y, last.y);
  t.dy.compress(exy, t.my[idx].get(), diff, single + k_context(t.dx.k(), 20));
  t.my[idx].add(diff);
  t.z.compress(enc_[kLayerZ], t.last_z[l], p.z, single + k_context((t.dx.k() + t.dy.k()) / 2, 18));
  t.last_z[l] = p.z;
  changed_[kLayerZ] |= p.z != last.z;
  enc_[kLayerClass].encode_symbol(t.lazy(t.cls, ((last.cls & 0x1F) << 1) + (cpr == 3), 256), p.cls);
  changed_[kLayerClass] |= p.cls != last.cls;
  enc_[kLayerFlags].encode_symbol(t.lazy(t.flags, last.flags(), 64), p.flags());
  changed_[kLayerFlags] |= p.flags() != last.flags();
  uint16_t& li = t.last_intensity[(cpr << 1) | gpsc];
  t.intensity.compress(enc_[kLayerIntensity], li, p.intensity, cpr);
  li = p.intensity;
  changed_[kLayerIntensity] |= p.intensity != last.intensity;
  if (cv & 8) t.scan.compress(enc_[kLayerScan], last.scan, p.scan, gpsc);
  changed_[kLayerScan] |= (cv >> 3) & 1;
  enc_[kLayerUser].encode_symbol(t.lazy(t.user, last.user / 4, 256), p.user);
  changed_[kLayerUser] |= p.user != last.user;
  if (cv & 32) t.source.compress(enc_[kLayerSource], last.source, p.source, 0);
  changed_[kLayerSource] |= (cv >> 5) & 1;
  if (gpsc) t.gps.encode(enc_[kLayerGps], p.gps);
  changed_[kLayerGps] |= gpsc;
  last = p;
  last.gps_change = gpsc != 0;
  encode_others(t, rec);
}

void LayeredChunkCodec::encode_others(Context& c, const uint8_t* rec) {
  if (has_rgb_) {
    const uint16_t rgb[3] = {ld<uint16_t>(rec + rgb_at_), ld<uint16_t>(rec + rgb_at_ + 2), ld<uint16_t>(rec + rgb_at_ + 4)};
    const uint16_t* l = c.rgb.last();
    changed_[rgb_layer_] |= rgb[0] != l[0] || rgb[1] != l[1] || rgb[2] != l[2];
    c.rgb.encode(enc_[rgb_layer_], rgb);
  }
  if (has_nir_) {
    const uint16_t v = ld<uint16_t>(rec + nir_at_);
    const uint32_t sym = uint32_t((v & 0xFF) != (c.last_nir & 0xFF)) | (uint32_t((v >> 8) != (c.last_nir >> 8)) << 1);
    ArithEncoder& e = enc_[nir_layer_];
    e.encode_symbol(c.nir_used, sym);
    if (sym & 1) e.encode_symbol(c.nir_diff[0], u8_fold((v & 0xFF) - (c.last_nir & 0xFF)));
    if (sym & 2) e.encode_symbol(c.nir_diff[1], u8_fold((v >> 8) - (c.last_nir >> 8)));
    changed_[nir_layer_] |= sym != 0;
    c.last_nir = v;
  }
  for (size_t i = 0; i < nbytes_; ++i) {
    const uint8_t b = rec[bytes_at_ + i];
    enc_[bytes_layer_ + i].encode_symbol(c.bytes[i], u8_fold(b - c.last_bytes[i]));
    changed_[bytes_layer_ + i] |= b != c.last_bytes[i];
    c.last_bytes[i] = b;
  }
}

}  // namespace terraseg::laz
