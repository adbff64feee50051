// Layered chunked LAZ compression of point formats 6-8 (items POINT14,
// RGB14, RGBNIR14 and BYTE14, version 3). A chunk is its first record raw,
// the point count, the byte size of every layer, then the layers: each field
// group (returns and x/y, z, classification, flags, intensity, scan angle,
// user data, point source, GPS time, RGB, NIR, each extra byte) is its own
// arithmetic-coded stream, empty when the field never changes in the chunk.
// Models are kept per scanner channel (four contexts).
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "data/io/laz_arith.hpp"
#include "data/io/laz_fields.hpp"
#include "data/io/laz_integer.hpp"
#include "data/io/laz_point10.hpp"
#include "data/io/laz_vlr.hpp"

namespace terraseg::laz {

// The fields of a format 6 core record.
struct Point14 {
  int32_t x = 0, y = 0, z = 0;
  uint16_t intensity = 0;
  uint8_t ret = 0, nret = 0, class_flags = 0, channel = 0, scan_dir = 0, edge = 0, cls = 0, user = 0;
  int16_t scan = 0;
  uint16_t source = 0;
  uint64_t gps = 0;
  bool gps_change = false;
  void load(const uint8_t* rec);
  void store(uint8_t* rec) const;
  uint32_t flags() const { return (uint32_t(edge) << 5) | (uint32_t(scan_dir) << 4) | class_flags; }
};

enum Layer14 { kLayerXY, kLayerZ, kLayerClass, kLayerFlags, kLayerIntensity, kLayerScan, kLayerUser,
               kLayerSource, kLayerGps, kLayerFirstOther };

class LayeredChunkCodec {
 public:
  LayeredChunkCodec(const LaszipVlr& vlr, bool decoder);
  ~LayeredChunkCodec();
  size_t record_length() const { return rec_len_; }
  void decode(const uint8_t* data, size_t size, size_t n, uint8_t* out);
  void encode(const uint8_t* recs, size_t n, std::vector<uint8_t>& out);

  struct Context;

 private:
  Context& context(uint32_t c);
  void start_context(uint32_t c, const Context* seed, const uint8_t* first);
  void start_chunk(const uint8_t* first);
  void read_layers(const uint8_t* data, size_t size, size_t n);
  void check_layers() const;
  void decode_point(uint8_t* rec);
  void decode_others(Context& c, uint8_t* rec);
  void encode_point(const uint8_t* rec);
  void encode_others(Context& c, const uint8_t* rec);
  uint32_t encode_returns(Context& c, Context& to, const Point14& p, uint32_t lpr);

  bool decoder_;
  size_t rec_len_ = 0, rgb_at_ = 0, nir_at_ = 0, bytes_at_ = 0, nbytes_ = 0;
  bool has_rgb_ = false, has_nir_ = false;
  size_t layers_ = kLayerFirstOther;
  size_t rgb_layer_ = 0, nir_layer_ = 0, bytes_layer_ = 0;
  std::array<std::unique_ptr<Context>, 4> ctx_;
  uint32_t cur_ = 0;
  std::vector<ArithDecoder> dec_;
  std::vector<ArithEncoder> enc_;
  std::vector<std::vector<uint8_t>> out_;
  std::vector<uint32_t> size_;
  std::vector<char> changed_;
};

}  // namespace terraseg::laz
