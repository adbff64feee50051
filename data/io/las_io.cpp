#include "data/io/las_io.hpp"
#include "data/io/bytes.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <set>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "data/io/laz_reader.hpp"
#include "data/io/laz_writer.hpp"

namespace terraseg::las {
namespace {

// ---------------------------------------------------------------- bytes
using bytes::ld;
using bytes::st;
std::string fixed_str(const uint8_t* p, size_t n) {
  size_t k = 0;
  while (k < n && p[k]) ++k;
  return std::string(reinterpret_cast<const char*>(p), k);
}
void put_str(uint8_t* p, size_t n, const std::string& s) {
  std::memset(p, 0, n);
  std::memcpy(p, s.data(), std::min(n, s.size()));
}
std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

constexpr int kExtraTypeSize[11] = {0, 1, 1, 2, 2, 4, 4, 8, 8, 4, 8};

double read_typed(const uint8_t* p, int type) {
  switch (type) {
    case 1: return p[0];
    case 2: return static_cast<int8_t>(p[0]);
    case 3: return ld<uint16_t>(p);
    case 4: return ld<int16_t>(p);
    case 5: return ld<uint32_t>(p);
    case 6: return ld<int32_t>(p);
    case 7: return static_cast<double>(ld<uint64_t>(p));
    case 8: return static_cast<double>(ld<int64_t>(p));
    case 9: return ld<float>(p);
    case 10: return ld<double>(p);
    default: return 0.0;
  }
}
template <class T>
T clamp_round(double v) {
  if (!(v == v)) return 0;
  double r = std::nearbyint(v);
  if (r < static_cast<double>(std::numeric_limits<T>::lowest())) return std::numeric_limits<T>::lowest();
  if (r > static_cast<double>(std::numeric_limits<T>::max())) return std::numeric_limits<T>::max();
  return static_cast<T>(r);
}
void write_typed(uint8_t* p, int type, double v) {
  switch (type) {
    case 1: p[0] = clamp_round<uint8_t>(v); break;
    case 2: p[0] = static_cast<uint8_t>(clamp_round<int8_t>(v)); break;
    case 3: st(p, clamp_round<uint16_t>(v)); break;
    case 4: st(p, clamp_round<int16_t>(v)); break;
    case 5: st(p, clamp_round<uint32_t>(v)); break;
    case 6: st(p, clamp_round<int32_t>(v)); break;
    case 7: st(p, v <= 0 ? uint64_t(0) : v >= 1.8446744073709552e19 ? ~uint64_t(0) : static_cast<uint64_t>(std::nearbyint(v))); break;
    case 8: st(p, v <= -9.2233720368547758e18 ? std::numeric_limits<int64_t>::min() : v >= 9.2233720368547758e18 ? std::numeric_limits<int64_t>::max() : static_cast<int64_t>(std::nearbyint(v))); break;
    case 9: st(p, static_cast<float>(v)); break;
    case 10: st(p, v); break;
    default: break;
  }
}

// ---------------------------------------------------------------- extra bytes
struct ExtraIn {
  int offset = 0;  // within the record
  int type = 1;    // 1..10
  double scale = 1, off = 0;
};

// Parses LASF_Spec 4 descriptors into ExtraDims + byte layout; bytes of the
// record not described become u8 dims so the record keeps its size.
void parse_extra_bytes(const std::vector<uint8_t>* vlr, int std_len, int rec_len, std::vector<ExtraDim>& dims,
                       std::vector<ExtraIn>& layout) {
  int pos = std_len;
  std::set<std::string> used;
  auto unique_name = [&](std::string n) {
    if (n.empty()) n = "extra";
    std::string b = n;
    for (int k = 2; used.count(n); ++k) n = b + "_" + std::to_string(k);
    used.insert(n);
    return n;
  };
  auto add = [&](const std::string& name, const std::string& desc, int type, double scale, double off) {
    ExtraDim d;
    d.name = unique_name(name);
    d.description = desc;
    d.las_type = static_cast<uint8_t>(type);
    d.scale = scale;
    d.offset = off;
    dims.push_back(std::move(d));
    layout.push_back({pos, type, scale, off});
    pos += kExtraTypeSize[type];
  };
  if (vlr) {
    size_t n = vlr->size() / 192;
    for (size_t k = 0; k < n; ++k) {
      const uint8_t* d = vlr->data() + 192 * k;
      int type = d[2], opt = d[3];
      std::string name = fixed_str(d + 4, 32), desc = fixed_str(d + 160, 32);
      if (type == 0) {  // undocumented: `opt` bytes
        for (int b = 0; b < opt; ++b) {
          if (pos + 1 > rec_len) return;
          add(opt == 1 ? name : name + "[" + std::to_string(b) + "]", desc, 1, 1.0, 0.0);
        }
        continue;
      }
      if (type > 30) return;  // unknown type: the rest is exposed below
      int base = type <= 10 ? type : (type - 11) % 10 + 1;
      int count = type <= 10 ? 1 : (type - 11) / 10 + 2;
      for (int c = 0; c < count; ++c) {
        if (pos + kExtraTypeSize[base] > rec_len) return;
        double scale = (opt & 8) ? ld<double>(d + 112 + 8 * c) : 1.0;
        double off = (opt & 16) ? ld<double>(d + 136 + 8 * c) : 0.0;
        if (!std::isfinite(scale) || scale == 0) scale = 1.0;
        if (!std::isfinite(off)) off = 0.0;
        add(count == 1 ? name : name + "[" + std::to_string(c) + "]", desc, base, scale, off);
      }
    }
  }
}

// Bytes past the described ones become u8 dims (kept on a round trip) when
// there are at most 16 per point; more are dropped with a warning, since one
// double per byte and point would multiply the memory of a large file.
void parse_extra_bytes_all(const std::string& path, const std::vector<uint8_t>* vlr, int std_len, int rec_len,
                           std::vector<ExtraDim>& dims, std::vector<ExtraIn>& layout) {
  parse_extra_bytes(vlr, std_len, rec_len, dims, layout);
  int pos = layout.empty() ? std_len : layout.back().offset + kExtraTypeSize[layout.back().type];
  if (rec_len - pos > 16) {
    log::warn(path + ": " + std::to_string(rec_len - pos) +
              " undescribed extra bytes per point (no extra-bytes VLR entry) are ignored");
    return;
  }
  while (pos < rec_len) {
    ExtraDim d;
    d.name = "unnamed_extra_byte_" + std::to_string(pos - std_len);
    d.las_type = 1;
    dims.push_back(std::move(d));
    layout.push_back({pos, 1, 1.0, 0.0});
    ++pos;
  }
}

// ---------------------------------------------------------------- reader
struct Layout {
  int fmt = 0;
  bool legacy = true;  // formats 0-5
  int gps = -1, rgb = -1, nir = -1;
};
Layout layout_of(int fmt) {
  Layout l;
  l.fmt = fmt;
  l.legacy = fmt < 6;
  switch (fmt) {
    case 1: l.gps = 20; break;
    case 2: l.rgb = 20; break;
    case 3: l.gps = 20; l.rgb = 28; break;
    case 6: l.gps = 22; break;
    case 7: l.gps = 22; l.rgb = 30; break;
    case 8: l.gps = 22; l.rgb = 30; l.nir = 36; break;
    default: break;
  }
  return l;
}

class LasReader final : public PointReader {
 public:
  explicit LasReader(const std::string& path) : path_(path) {
    try {
      open();
    } catch (...) {
      if (f_) std::fclose(f_);  // the destructor does not run when a constructor throws
      f_ = nullptr;
      throw;
    }
  }
  ~LasReader() override {
    if (f_) std::fclose(f_);
  }
  const CloudHeader& header() const override { return hdr_; }

  size_t read(PointCloud& chunk, size_t max_points) override {
    size_t n = static_cast<size_t>(std::min<uint64_t>(max_points, count_ - next_));
    prepare(chunk, n);
    if (n == 0) return 0;
    decode_into(chunk, 0, n);
    return n;
  }
  void rewind() override {
    next_ = 0;
    if (laz_) laz_->rewind();
    else seek(data_offset_);
  }
  uint64_t count() const { return count_; }
  // Allocates every column of `c` at n points (prototype metadata).
  void prepare(PointCloud& c, size_t n) const {
    c.origin = hdr_.prototype.origin;
    c.crs = hdr_.prototype.crs;
    c.las = hdr_.prototype.las;
    c.xyz.resize(n);
    c.intensity.resize(n);
    c.classification.resize(n);
    c.return_number.resize(n);
    c.number_of_returns.resize(n);
    c.flags.resize(n);
    c.user_data.resize(n);
    c.scan_angle.resize(n);
    c.point_source_id.resize(n);
    if (lay_.gps >= 0) c.gps_time.resize(n); else c.gps_time.clear();
    if (lay_.rgb >= 0) c.rgb.resize(n); else c.rgb.clear();
    if (lay_.nir >= 0) c.nir.resize(n); else c.nir.clear();
    c.las_grid.resize(n);
    c.extra.resize(hdr_.prototype.extra.size());
    for (size_t k = 0; k < c.extra.size(); ++k) {
      const ExtraDim& p = hdr_.prototype.extra[k];
      c.extra[k].name = p.name;
      c.extra[k].description = p.description;
      c.extra[k].las_type = p.las_type;
      c.extra[k].scale = p.scale;
      c.extra[k].offset = p.offset;
      c.extra[k].values.resize(n);
    }
  }
  // Reads the next n records into c at [at, at+n).
  void decode_into(PointCloud& c, size_t at, size_t n) {
    buf_.resize(n * rec_len_);
    size_t got = buf_.size();
    if (laz_) laz_->read(buf_.data(), n);
    else got = std::fread(buf_.data(), 1, buf_.size(), f_);
    if (got != buf_.size())
      throw Error(path_, "file is truncated: point " + std::to_string(next_ + got / rec_len_) + " of " +
                             std::to_string(count_) + " is missing");
    const double sx = hdr_.prototype.las.scale.x(), sy = hdr_.prototype.las.scale.y(),
                 sz = hdr_.prototype.las.scale.z();
    // Records decode independently: in parallel, each into its own slot.
#pragma omp parallel for schedule(static)
    for (long ii = 0; ii < long(n); ++ii) {
      const size_t i = size_t(ii);
      const uint8_t* p = buf_.data() + i * rec_len_;
      const size_t j = at + i;
      c.las_grid[j] = {ld<int32_t>(p), ld<int32_t>(p + 4), ld<int32_t>(p + 8)};
      c.xyz[j] = Eigen::Vector3f(static_cast<float>((int64_t(c.las_grid[j][0]) - o_[0]) * sx),
                                 static_cast<float>((int64_t(c.las_grid[j][1]) - o_[1]) * sy),
                                 static_cast<float>((int64_t(c.las_grid[j][2]) - o_[2]) * sz));
      c.intensity[j] = ld<uint16_t>(p + 12);
      const uint8_t b14 = p[14], b15 = p[15];
      if (lay_.legacy) {
        c.return_number[j] = b14 & 7;
        c.number_of_returns[j] = (b14 >> 3) & 7;
        c.flags[j] = static_cast<uint8_t>(((b15 >> 5) & 7) | (b14 & 0xC0));
        c.classification[j] = b15 & 31;
        c.scan_angle[j] = static_cast<int8_t>(p[16]);
        c.user_data[j] = p[17];
        c.point_source_id[j] = ld<uint16_t>(p + 18);
      } else {
        c.return_number[j] = b14 & 15;
        c.number_of_returns[j] = b14 >> 4;
        c.flags[j] = b15;
        c.classification[j] = p[16];
        c.user_data[j] = p[17];
        c.scan_angle[j] = ld<int16_t>(p + 18);
        c.point_source_id[j] = ld<uint16_t>(p + 20);
      }
      if (lay_.gps >= 0) c.gps_time[j] = ld<double>(p + lay_.gps);
      if (lay_.rgb >= 0)
        c.rgb[j] = {ld<uint16_t>(p + lay_.rgb), ld<uint16_t>(p + lay_.rgb + 2), ld<uint16_t>(p + lay_.rgb + 4)};
      if (lay_.nir >= 0) c.nir[j] = ld<uint16_t>(p + lay_.nir);
      for (size_t k = 0; k < extra_.size(); ++k) {
        const ExtraIn& e = extra_[k];
        c.extra[k].values[j] = read_typed(p + e.offset, e.type) * e.scale + e.off;
      }
    }
    next_ += n;
  }

 private:
  void seek(uint64_t off) {
    if (fseeko(f_, static_cast<off_t>(off), SEEK_SET) != 0) throw Error(path_, "cannot seek: " + std::string(std::strerror(errno)));
  }
  void read_at(uint64_t off, void* dst, size_t n, const char* what) {
    if (off + n > fsize_) throw Error(path_, std::string("file is truncated (") + what + " runs past the end)");
    seek(off);
    if (std::fread(dst, 1, n, f_) != n) throw Error(path_, std::string("cannot read ") + what);
  }

  // What the public header says beyond LasHeaderInfo: sizes, counts, bounds.
  struct RawHeader {
    uint16_t header_size = 0;
    uint32_t nvlr = 0;
    uint8_t raw_fmt = 0;
    uint64_t count = 0;
    Eigen::Vector3d hmin, hmax;
    uint64_t evlr_start = 0;
    uint32_t nevlr = 0;
  };
  // The records that are not kept as VLRs of the cloud: laszip and extra bytes.
  struct SpecialRecords {
    bool laszip = false;
    std::vector<uint8_t> laszip_vlr;
    bool have_extra = false;
    std::vector<uint8_t> extra_vlr;
  };

  // LAS: header, VLRs, point format, EVLRs, point records (LAS or LAZ), extra
  // bytes, CRS, origin; then the summary header.
  void open() {
    RawHeader raw = read_public_header();
    LasHeaderInfo& L = hdr_.prototype.las;
    SpecialRecords sp = read_vlrs(raw);
    const int fmt = check_point_format(raw.raw_fmt, sp.laszip);
    const uint64_t data_end = read_evlrs(raw, sp);
    open_records(raw.count, data_end, sp, fmt);
    parse_extra_bytes_all(path_, sp.have_extra ? &sp.extra_vlr : nullptr, standard_record_length(fmt),
                          static_cast<int>(rec_len_), hdr_.prototype.extra, extra_);
    hdr_.prototype.crs = crs_from_vlrs(L.vlrs, L.global_encoding);
    L.valid = true;
    choose_origin(raw.hmin, raw.hmax);
    summarise(fmt, raw.hmin, raw.hmax);
    if (!laz_) seek(data_offset_);
  }

  // Opens the file and reads the public header block into the prototype's
  // LasHeaderInfo, checking signature, version, sizes, offsets, scales.
  RawHeader read_public_header() {
    f_ = std::fopen(path_.c_str(), "rb");
    if (!f_) throw Error(path_, "cannot open: " + std::string(std::strerror(errno)));
    struct stat sb;
    if (fstat(fileno(f_), &sb) != 0) throw Error(path_, "cannot stat");
    if (S_ISDIR(sb.st_mode)) throw Error(path_, "is a folder, not a LAS file");
    fsize_ = static_cast<uint64_t>(sb.st_size);
    uint8_t h[375] = {0};
    size_t hn = std::fread(h, 1, sizeof h, f_);
    if (hn >= 4 && std::memcmp(h, "LASF", 4) != 0)
      throw Error(path_, "not a LAS file (wrong signature, expected \"LASF\")");
    if (hn < 227)
      throw Error(path_, "file is truncated (" + std::to_string(fsize_) + " bytes; a LAS header needs at least 227)");
    LasHeaderInfo& L = hdr_.prototype.las;
    L.file_source_id = ld<uint16_t>(h + 4);
    L.global_encoding = ld<uint16_t>(h + 6);
    std::memcpy(L.project_guid.data(), h + 8, 16);
    L.version_major = h[24];
    L.version_minor = h[25];
    if (L.version_major != 1 || L.version_minor > 4)
      throw Error(path_, "unsupported LAS version " + std::to_string(L.version_major) + "." +
                             std::to_string(L.version_minor) + " (supported: 1.0-1.4)");
    L.system_identifier = fixed_str(h + 26, 32);
    L.generating_software = fixed_str(h + 58, 32);
    L.creation_day = ld<uint16_t>(h + 90);
    L.creation_year = ld<uint16_t>(h + 92);
    RawHeader r;
    r.header_size = ld<uint16_t>(h + 94);
    data_offset_ = ld<uint32_t>(h + 96);
    first_record_ = data_offset_;
    r.nvlr = ld<uint32_t>(h + 100);
    r.raw_fmt = h[104];
    rec_len_ = ld<uint16_t>(h + 105);
    r.count = ld<uint32_t>(h + 107);
    for (int a = 0; a < 3; ++a) {
      L.scale[a] = ld<double>(h + 131 + 8 * a);
      L.offset[a] = ld<double>(h + 155 + 8 * a);
    }
    r.hmax = Eigen::Vector3d(ld<double>(h + 179), ld<double>(h + 195), ld<double>(h + 211));
    r.hmin = Eigen::Vector3d(ld<double>(h + 187), ld<double>(h + 203), ld<double>(h + 219));
    const size_t min_hs = L.version_minor >= 4 ? 375 : L.version_minor == 3 ? 235 : 227;
    if (r.header_size < min_hs)
      throw Error(path_, "header size " + std::to_string(r.header_size) + " is too small for LAS 1." +
                             std::to_string(L.version_minor) + " (needs " + std::to_string(min_hs) + ")");
    if (r.header_size > fsize_ || hn < std::min<size_t>(min_hs, sizeof h))
      throw Error(path_, "file is truncated (header runs past the end)");
    if (L.version_minor >= 4) {
      r.evlr_start = ld<uint64_t>(h + 235);
      r.nevlr = ld<uint32_t>(h + 243);
      uint64_t c64 = ld<uint64_t>(h + 247);
      if (c64 != 0 || r.count == 0) r.count = c64;
    }
    if (data_offset_ < r.header_size) throw Error(path_, "offset to point data lies inside the header");
    if (data_offset_ > fsize_)
      throw Error(path_, "file is truncated (point data should start at byte " + std::to_string(data_offset_) +
                             " of a " + std::to_string(fsize_) + "-byte file)");
    for (int a = 0; a < 3; ++a)
      if (!std::isfinite(L.scale[a]) || !(L.scale[a] >= 1e-10 && L.scale[a] <= 1e6) || !std::isfinite(L.offset[a]) ||
          std::fabs(L.offset[a]) > 1e15) {
        char b[96];
        std::snprintf(b, sizeof b, "invalid scale/offset in the header (scale %g, offset %g)", L.scale[a], L.offset[a]);
        throw Error(path_, b);
      }
    return r;
  }

  // The VLRs between the header and the point data: kept in L.vlrs, except
  // the laszip and extra-bytes records.
  SpecialRecords read_vlrs(const RawHeader& raw) {
    SpecialRecords sp;
    uint64_t pos = raw.header_size;
    for (uint32_t k = 0; k < raw.nvlr; ++k) {
      if (pos + 54 > data_offset_)
        throw Error(path_, "VLR " + std::to_string(k) + " of " + std::to_string(raw.nvlr) +
                               " runs into the point data (corrupt header)");
      uint8_t vh[54];
      read_at(pos, vh, 54, "VLR header");
      LasVlr v;
      v.user_id = fixed_str(vh + 2, 16);
      v.record_id = ld<uint16_t>(vh + 18);
      uint16_t len = ld<uint16_t>(vh + 20);
      v.description = fixed_str(vh + 22, 32);
      if (pos + 54 + len > data_offset_)
        throw Error(path_, "VLR " + std::to_string(k) + " runs into the point data (corrupt header)");
      v.data.resize(len);
      if (len) read_at(pos + 54, v.data.data(), len, "VLR");
      pos += 54 + len;
      if (v.user_id == laz::kLaszipUserId) {
        sp.laszip = true;
        sp.laszip_vlr = v.data;
        continue;
      }
      if (v.user_id == "LASF_Spec" && v.record_id == 4) {
        sp.extra_vlr = v.data;
        sp.have_extra = true;
        continue;
      }
      hdr_.prototype.las.vlrs.push_back(std::move(v));
    }
    return sp;
  }

  // The point format (compression bits removed), refused unless supported and
  // the record length holds it; sets the record layout.
  int check_point_format(uint8_t raw_fmt, bool laszip) {
    if ((raw_fmt & 0xC0) && !laszip)
      throw Error(path_, "LAZ: compressed point format " + std::to_string(raw_fmt & 0x3F) + " without a laszip VLR");
    const int fmt = raw_fmt & 0x3F;
    if (fmt == 4 || fmt == 5 || fmt == 9 || fmt == 10)
      throw Error(path_, "unsupported point format " + std::to_string(fmt) +
                             " (waveform formats are not supported; supported: 0-3, 6-8)");
    if (!format_supported(fmt))
      throw Error(path_, "unsupported point format " + std::to_string(fmt) + " (supported: 0-3, 6-8)");
    const int std_len = standard_record_length(fmt);
    if (rec_len_ < static_cast<size_t>(std_len))
      throw Error(path_, "point record length " + std::to_string(rec_len_) + " is shorter than point format " +
                             std::to_string(fmt) + " needs (" + std::to_string(std_len) + ")");
    hdr_.prototype.las.point_format = static_cast<uint8_t>(fmt);
    lay_ = layout_of(fmt);
    return fmt;
  }

  // The EVLRs of LAS 1.4 (kept in L.vlrs, marked extended, except extra bytes
  // and laszip); returns where the point data ends.
  uint64_t read_evlrs(const RawHeader& raw, SpecialRecords& sp) {
    uint64_t data_end = fsize_;
    if (hdr_.prototype.las.version_minor < 4 || raw.nevlr == 0) return data_end;
    if (raw.evlr_start < data_offset_ || raw.evlr_start > fsize_)
      throw Error(path_, "EVLR start " + std::to_string(raw.evlr_start) + " lies outside the file");
    data_end = raw.evlr_start;
    uint64_t ep = raw.evlr_start;
    for (uint32_t k = 0; k < raw.nevlr; ++k) {
      uint8_t eh[60];
      if (ep + 60 > fsize_) throw Error(path_, "file is truncated (EVLR " + std::to_string(k) + " header missing)");
      read_at(ep, eh, 60, "EVLR header");
      LasVlr v;
      v.extended = true;
      v.user_id = fixed_str(eh + 2, 16);
      v.record_id = ld<uint16_t>(eh + 18);
      uint64_t len = ld<uint64_t>(eh + 20);
      v.description = fixed_str(eh + 28, 32);
      if (len > fsize_ - ep - 60) throw Error(path_, "file is truncated (EVLR " + std::to_string(k) + " runs past the end)");
      v.data.resize(static_cast<size_t>(len));
      if (len) read_at(ep + 60, v.data.data(), static_cast<size_t>(len), "EVLR");
      ep += 60 + len;
      if (v.user_id == "LASF_Spec" && v.record_id == 4) {
        sp.extra_vlr = v.data;
        sp.have_extra = true;
        continue;
      }
      if (v.user_id == "laszip encoded") continue;
      hdr_.prototype.las.vlrs.push_back(std::move(v));
    }
    return data_end;
  }

  // LAZ: the chunk decoder; LAS: the point count checked against the bytes.
  void open_records(uint64_t count, uint64_t data_end, const SpecialRecords& sp, int fmt) {
    if (sp.laszip) {
      const laz::LaszipVlr v = laz::parse_laszip_vlr(sp.laszip_vlr, fmt, static_cast<int>(rec_len_), path_);
      laz_ = std::make_unique<laz::LazRecordReader>(f_, path_, fsize_, data_offset_, count, v);
      first_record_ = laz_->first_record_offset();
    } else if (count > (data_end - data_offset_) / rec_len_)
      throw Error(path_, "header says " + std::to_string(count) + " points of " + std::to_string(rec_len_) +
                             " bytes, but the file holds only " + std::to_string(data_end - data_offset_) +
                             " bytes of point data (truncated file or wrong point count)");
    count_ = count;
  }

  // Origin: an integer on the file grid near the data centre (header bounds
  // when they contain the first point, else the first point).
  void choose_origin(const Eigen::Vector3d& hmin, const Eigen::Vector3d& hmax) {
    const LasHeaderInfo& L = hdr_.prototype.las;
    int64_t first[3] = {0, 0, 0};
    if (count_ > 0) {
      uint8_t p[12];
      read_at(first_record_, p, 12, "first point");
      for (int a = 0; a < 3; ++a) first[a] = ld<int32_t>(p + 4 * a);
    }
    for (int a = 0; a < 3; ++a) {
      double fw = first[a] * L.scale[a] + L.offset[a];
      double slack = L.scale[a];
      bool ok = std::isfinite(hmin[a]) && std::isfinite(hmax[a]) && hmin[a] <= hmax[a] && fw >= hmin[a] - slack &&
                fw <= hmax[a] + slack;
      if (ok) {
        double c = (0.5 * (hmin[a] + hmax[a]) - L.offset[a]) / L.scale[a];
        c = std::max(-2147483648.0, std::min(2147483647.0, c));
        o_[a] = static_cast<int64_t>(std::llround(c));
      } else {
        o_[a] = first[a];
      }
      hdr_.prototype.origin[a] = L.offset[a] + L.scale[a] * static_cast<double>(o_[a]);
    }
  }

  // The file summary (CloudHeader) from what was read.
  void summarise(int fmt, const Eigen::Vector3d& hmin, const Eigen::Vector3d& hmax) {
    const LasHeaderInfo& L = hdr_.prototype.las;
    hdr_.format = laz_ ? FileFormat::laz : FileFormat::las;
    hdr_.point_count = count_;
    hdr_.version = std::to_string(L.version_major) + "." + std::to_string(L.version_minor);
    hdr_.point_format = fmt;
    hdr_.min = hmin;
    hdr_.max = hmax;
    hdr_.bounds_valid = hmin.allFinite() && hmax.allFinite() && (hmin.array() <= hmax.array()).all();
    hdr_.crs = hdr_.prototype.crs;
    hdr_.has_rgb = lay_.rgb >= 0;
    hdr_.has_nir = lay_.nir >= 0;
    hdr_.has_classification = true;
    hdr_.has_intensity = true;
    hdr_.has_gps_time = lay_.gps >= 0;
    for (const auto& e : hdr_.prototype.extra) hdr_.extra_names.push_back(e.name);
  }

  std::string path_;
  std::FILE* f_ = nullptr;
  std::unique_ptr<laz::LazRecordReader> laz_;  // LAZ: records decoded chunk by chunk
  uint64_t first_record_ = 0;
  uint64_t fsize_ = 0, data_offset_ = 0, count_ = 0, next_ = 0;
  size_t rec_len_ = 0;
  Layout lay_;
  std::vector<ExtraIn> extra_;
  int64_t o_[3] = {0, 0, 0};
  CloudHeader hdr_;
  std::vector<uint8_t> buf_;
};

// ---------------------------------------------------------------- writer
struct ExtraOut {
  std::string name;
  int type;
  double scale, offset;
};

}  // namespace

// A one-point layout: the columns of `first`, the metadata of `proto` (its
// origin unless that is the default zero), extra dims of both.
PointCloud layout_of_first(const PointCloud& proto, const PointCloud& first) {
  PointCloud l = first.subset({0});
  if (!proto.origin.isZero()) l.origin = proto.origin;
  if (!proto.crs.empty()) l.crs = proto.crs;
  l.las = proto.las;
  for (const auto& e : proto.extra)
    if (!l.find_extra(e.name)) {
      ExtraDim& d = l.add_extra(e.name, e.las_type, e.description);
      d.scale = e.scale;
      d.offset = e.offset;
    }
  return l;
}

namespace {

class LasWriter final : public PointWriter {
 public:
  LasWriter(const std::string& path, const PointCloud& proto, const WriteOptions& opt)
      : path_(path), out_(path), opt_(opt) {
    // A zero-point prototype that fixes nothing (no LAS header, no format
    // asked for): the columns of the first chunk choose the point format.
    if (proto.empty() && !proto.las.valid && opt.las_point_format < 0) {
      pending_ = proto.empty_like();
      return;
    }
    init(proto);
  }

 private:
  // Point format, version, grid, records, layout; then the file is opened
  // and the header and VLRs written.
  void init(const PointCloud& proto) {
    inited_ = true;
    const int fmt = choose_format(proto);
    choose_grid(proto, fmt);
    std::vector<LasVlr> recs = records_of(proto);
    std_len_ = standard_record_length(fmt);
    rec_len_ = std_len_;
    if (!proto.extra.empty()) recs.push_back(extra_bytes_record(proto.extra));
    if (rec_len_ > 65535) throw Error(path_, "too many extra dimensions for a LAS record");
    place_records(std::move(recs));
    const std::string lp = lower(path_);
    if (lp.size() >= 4 && lp.compare(lp.size() - 4, 4, ".laz") == 0) {  // LAZ: records go to the chunk encoder
      laz_ = std::make_unique<laz::LazRecordWriter>(fmt, rec_len_, opt_.laz_chunk_size);
      LasVlr z;
      z.user_id = laz::kLaszipUserId;
      z.record_id = laz::kLaszipRecordId;
      z.description = "terraseg LAZ";
      z.data = laz::serialize_laszip_vlr(laz_->vlr());
      vlrs_.push_back(std::move(z));
    }
    header_size_ = minor_ >= 4 ? 375 : minor_ == 3 ? 235 : 227;
    uint64_t off = header_size_;
    for (const auto& v : vlrs_) off += 54 + v.data.size();
    if (off > 0xFFFFFFFFull) throw Error(path_, "VLRs too large");
    data_offset_ = static_cast<uint32_t>(off);
    open_and_write_head();
  }

  // The point format (asked for, else the source's, else 6/7/8 by the
  // columns) and the version that holds it; sets the record layout.
  int choose_format(const PointCloud& proto) {
    const LasHeaderInfo& L = proto.las;
    int fmt = opt_.las_point_format;
    if (fmt < 0) {
      if (L.valid)
        fmt = L.point_format;
      else
        fmt = !proto.nir.empty() ? 8 : !proto.rgb.empty() ? 7 : 6;
    }
    if (!format_supported(fmt))
      throw Error(path_, "cannot write point format " + std::to_string(fmt) + " (supported: 0-3, 6-8)");
    lay_ = layout_of(fmt);
    minor_ = L.valid ? L.version_minor : opt_.las_version_minor;
    // LAS 1.0/1.1 headers are kept for formats 0-1 read from such files (same 227-byte layout);
    // formats 2-3 need 1.2.
    if (minor_ < 2 && !(L.valid && fmt <= 1)) minor_ = 2;
    if (minor_ > 4) minor_ = 4;
    if (fmt >= 6) minor_ = 4;
    return fmt;
  }

  // Scale and offset (the source's grid, else the asked scale around the
  // rounded origin) and the global encoding bits.
  void choose_grid(const PointCloud& proto, int fmt) {
    const LasHeaderInfo& L = proto.las;
    if (L.valid) {
      scale_ = L.scale;
      offset_ = L.offset;
    } else {
      if (!(opt_.las_scale > 0) || !std::isfinite(opt_.las_scale))
        throw Error(path_, "LAS scale must be positive");
      scale_ = Eigen::Vector3d::Constant(opt_.las_scale);
      for (int a = 0; a < 3; ++a) offset_[a] = std::isfinite(proto.origin[a]) ? std::round(proto.origin[a]) : 0.0;
    }
    src_degrees_ = L.valid && L.point_format < 6;
    global_encoding_ = L.valid ? L.global_encoding : 0;
    global_encoding_ &= ~uint16_t(0x6);  // no waveform data here
    if (minor_ >= 4 && fmt >= 6) global_encoding_ |= 16;  // WKT required for formats 6-10
    if (minor_ < 4) global_encoding_ &= ~uint16_t(16);
    head_src_ = L;
  }

  // The source's records (not its extra bytes or laszip records), and the CRS
  // as a WKT record, or as GeoTIFF keys when it has no WKT.
  std::vector<LasVlr> records_of(const PointCloud& proto) {
    const LasHeaderInfo& L = proto.las;
    std::vector<LasVlr> recs;
    bool have_wkt = false;
    if (L.valid)
      for (const auto& v : L.vlrs) {
        if ((v.user_id == "LASF_Spec" && v.record_id == 4) || v.user_id == "laszip encoded") continue;
        if (v.user_id == "LASF_Projection" && v.record_id == 2112) have_wkt = true;
        recs.push_back(v);
      }
    if (!have_wkt && !proto.crs.wkt.empty() && (!L.valid || minor_ >= 4)) {
      LasVlr w;
      w.user_id = "LASF_Projection";
      w.record_id = 2112;
      w.description = "OGC WKT";
      w.data.assign(proto.crs.wkt.begin(), proto.crs.wkt.end());
      w.data.push_back(0);
      if (minor_ >= 4) global_encoding_ |= 16;
      recs.push_back(std::move(w));
    }
    if (!L.valid && proto.crs.wkt.empty())  // a CRS kept as GeoTIFF keys only (e.g. user-defined)
      for (auto& g : geotiff_vlrs(proto.crs)) recs.push_back(std::move(g));
    return recs;
  }

  // The extra-bytes record of the extra dimensions; adds their bytes to the
  // record length and fills extras_.
  LasVlr extra_bytes_record(const std::vector<ExtraDim>& extra) {
    LasVlr eb;
    eb.user_id = "LASF_Spec";
    eb.record_id = 4;
    eb.description = "Extra bytes";
    eb.data.assign(192 * extra.size(), 0);
    for (size_t k = 0; k < extra.size(); ++k) {
      const ExtraDim& e = extra[k];
      int type = (e.las_type >= 1 && e.las_type <= 10) ? e.las_type : 10;
      uint8_t* d = eb.data.data() + 192 * k;
      d[2] = static_cast<uint8_t>(type);
      bool sc = e.scale != 1.0 && std::isfinite(e.scale) && e.scale != 0.0;
      bool of = e.offset != 0.0 && std::isfinite(e.offset);
      d[3] = static_cast<uint8_t>((sc ? 8 : 0) | (of ? 16 : 0));
      put_str(d + 4, 32, e.name);
      if (sc) st(d + 112, e.scale);
      if (of) st(d + 136, e.offset);
      put_str(d + 160, 32, e.description);
      extras_.push_back({e.name, type, sc ? e.scale : 1.0, of ? e.offset : 0.0});
      rec_len_ += kExtraTypeSize[type];
    }
    return eb;
  }

  // VLRs or EVLRs (1.4: extended or larger than a VLR holds; before 1.4 a
  // record too large for a VLR is dropped with a warning).
  void place_records(std::vector<LasVlr> recs) {
    for (auto& v : recs) {
      bool as_evlr = v.extended || v.data.size() > 65535;
      if (as_evlr && minor_ < 4) {
        if (v.data.size() > 65535) {
          log::warn(path_ + ": dropping record " + v.user_id + "/" + std::to_string(v.record_id) +
                    " (too large for a LAS 1." + std::to_string(minor_) + " VLR)");
          continue;
        }
        as_evlr = false;
      }
      v.extended = as_evlr;
      (as_evlr ? evlrs_ : vlrs_).push_back(std::move(v));
    }
  }

  void open_and_write_head() {
    f_ = std::fopen(out_.temp_path().c_str(), "wb");
    if (!f_) throw Error(path_, "cannot create output: " + std::string(std::strerror(errno)));
    std::setvbuf(f_, nullptr, _IOFBF, 1 << 20);
    try {
      write_head();
    } catch (...) {
      std::fclose(f_);
      f_ = nullptr;
      throw;
    }
  }
  void write_head() {
    std::vector<uint8_t> h = build_header();
    put(h.data(), h.size());
    for (const auto& v : vlrs_) {
      uint8_t vh[54] = {0};
      put_str(vh + 2, 16, v.user_id);
      st(vh + 18, v.record_id);
      st(vh + 20, static_cast<uint16_t>(v.data.size()));
      put_str(vh + 22, 32, v.description);
      put(vh, 54);
      if (!v.data.empty()) put(v.data.data(), v.data.size());
    }
  }

 public:
  ~LasWriter() override {
    if (f_) std::fclose(f_);
  }

  void write(const PointCloud& c) override {
    if (closed_) throw Error(path_, "write after close");
    const size_t n = c.size();
    if (n == 0) return;
    c.validate(path_);
    if (!inited_) init(layout_of_first(pending_, c));
    std::vector<const ExtraDim*> ex(extras_.size());
    for (size_t k = 0; k < extras_.size(); ++k) ex[k] = c.find_extra(extras_[k].name);
    double base[3];
    for (int a = 0; a < 3; ++a) base[a] = (c.origin[a] - offset_[a]) / scale_[a];
    // The stored integers of points read from LAS on this same grid are written back as they were.
    const bool same_grid = c.las.valid && !c.las_grid.empty() && c.las.scale == scale_ && c.las.offset == offset_;
    std::array<int32_t, 3> g;
    const size_t block = 1 << 16;  // encode in blocks: memory stays small for any chunk size
    for (size_t b0 = 0; b0 < n; b0 += block) {
      const size_t b1 = std::min(n, b0 + block);
      buf_.assign((b1 - b0) * rec_len_, 0);
      uint8_t* p = buf_.data();
      for (size_t i = b0; i < b1; ++i, p += rec_len_) {
        const bool stored = same_grid && c.las_grid_of(i, g);
        for (int a = 0; a < 3; ++a) {
          double v = stored ? g[a] : std::round(base[a] + static_cast<double>(c.xyz[i][a]) / scale_[a]);
          if (!(v >= -2147483648.0 && v <= 2147483647.0))
            throw Error(path_, "point " + std::to_string(count_ + i) +
                                   " does not fit the LAS scale/offset (coordinate out of the 32-bit range)");
          int32_t iv = static_cast<int32_t>(v);
          st(p + 4 * a, iv);
          if (iv < imin_[a]) imin_[a] = iv;
          if (iv > imax_[a]) imax_[a] = iv;
        }
        if (!c.intensity.empty()) st(p + 12, c.intensity[i]);
        uint8_t ret = c.return_number.empty() ? 0 : c.return_number[i];
        uint8_t nret = c.number_of_returns.empty() ? 0 : c.number_of_returns[i];
        uint8_t fl = c.flags.empty() ? 0 : c.flags[i];
        uint8_t cls = c.classification.empty() ? 0 : c.classification[i];
        int sa = c.scan_angle.empty() ? 0 : c.scan_angle[i];
        if (lay_.legacy) {
          if (cls > 31)
            throw Error(path_, "classification " + std::to_string(cls) + " does not fit point format " +
                                   std::to_string(lay_.fmt) + " (0-31); write point format 6-8");
          p[14] = static_cast<uint8_t>(std::min<int>(ret, 7) | (std::min<int>(nret, 7) << 3) | (fl & 0xC0));
          p[15] = static_cast<uint8_t>(cls | ((fl & 7) << 5));
          int deg = src_degrees_ ? sa : static_cast<int>(std::lround(sa * 0.006));
          p[16] = static_cast<uint8_t>(static_cast<int8_t>(std::max(-128, std::min(127, deg))));
          if (!c.user_data.empty()) p[17] = c.user_data[i];
          if (!c.point_source_id.empty()) st(p + 18, c.point_source_id[i]);
        } else {
          p[14] = static_cast<uint8_t>(std::min<int>(ret, 15) | (std::min<int>(nret, 15) << 4));
          p[15] = fl;
          p[16] = cls;
          if (!c.user_data.empty()) p[17] = c.user_data[i];
          long s = src_degrees_ ? std::lround(sa / 0.006) : sa;
          st(p + 18, static_cast<int16_t>(std::max(-32768L, std::min(32767L, s))));
          if (!c.point_source_id.empty()) st(p + 20, c.point_source_id[i]);
        }
        if (ret >= 1 && ret <= 15) ++by_return_[ret - 1];
        if (lay_.gps >= 0 && !c.gps_time.empty()) st(p + lay_.gps, c.gps_time[i]);
        if (lay_.rgb >= 0 && !c.rgb.empty()) {
          st(p + lay_.rgb, c.rgb[i][0]);
          st(p + lay_.rgb + 2, c.rgb[i][1]);
          st(p + lay_.rgb + 4, c.rgb[i][2]);
        }
        if (lay_.nir >= 0 && !c.nir.empty()) st(p + lay_.nir, c.nir[i]);
        int eo = std_len_;
        for (size_t k = 0; k < extras_.size(); ++k) {
          const ExtraOut& e = extras_[k];
          if (ex[k]) write_typed(p + eo, e.type, (ex[k]->values[i] - e.offset) / e.scale);
          eo += kExtraTypeSize[e.type];
        }
      }
      if (laz_) laz_->write(buf_.data(), b1 - b0, sink());
      else put(buf_.data(), buf_.size());
    }
    count_ += n;
  }

  void close() override {
    if (closed_) return;
    if (!inited_) init(pending_);
    if (!f_) throw Error(path_, "writer already failed");
    uint64_t pos = data_offset_ + count_ * rec_len_;
    if (laz_) {
      uint8_t table[8];
      st(table, data_offset_ + laz_->finish(sink()));
      pos = data_offset_ + laz_->bytes();
      if (fseeko(f_, data_offset_, SEEK_SET) != 0) fail("cannot seek");
      put(table, 8);
      if (fseeko(f_, 0, SEEK_END) != 0) fail("cannot seek");
    }
    evlr_start_ = evlrs_.empty() ? 0 : pos;
    for (const auto& v : evlrs_) {
      uint8_t eh[60] = {0};
      put_str(eh + 2, 16, v.user_id);
      st(eh + 18, v.record_id);
      st(eh + 20, static_cast<uint64_t>(v.data.size()));
      put_str(eh + 28, 32, v.description);
      put(eh, 60);
      if (!v.data.empty()) put(v.data.data(), v.data.size());
    }
    std::vector<uint8_t> h = build_header();
    if (fseeko(f_, 0, SEEK_SET) != 0) fail("cannot seek");
    put(h.data(), h.size());
    if (std::fflush(f_) != 0 || std::ferror(f_)) fail("write failed");
    int rc = std::fclose(f_);
    f_ = nullptr;
    if (rc != 0) throw Error(path_, "write failed: " + std::string(std::strerror(errno)));
    out_.commit();
    closed_ = true;
  }

 private:
  [[noreturn]] void fail(const std::string& what) {
    std::string why = errno ? std::strerror(errno) : "I/O error";
    throw Error(path_, what + ": " + why);
  }
  void put(const void* d, size_t n) {
    if (std::fwrite(d, 1, n, f_) != n) fail("write failed");
  }
  laz::LazRecordWriter::Sink sink() {
    return [this](const uint8_t* d, size_t n) { put(d, n); };
  }
  std::vector<uint8_t> build_header() const {
    std::vector<uint8_t> h(header_size_, 0);
    uint8_t* p = h.data();
    std::memcpy(p, "LASF", 4);
    st(p + 4, head_src_.valid ? head_src_.file_source_id : uint16_t(0));
    st(p + 6, global_encoding_);
    if (head_src_.valid) std::memcpy(p + 8, head_src_.project_guid.data(), 16);
    p[24] = 1;
    p[25] = minor_;
    put_str(p + 26, 32, head_src_.valid ? head_src_.system_identifier : std::string("terraseg"));
    put_str(p + 58, 32, "terraseg");
    st(p + 90, head_src_.valid ? head_src_.creation_day : uint16_t(0));
    st(p + 92, head_src_.valid ? head_src_.creation_year : uint16_t(0));
    st(p + 94, header_size_);
    st(p + 96, data_offset_);
    st(p + 100, static_cast<uint32_t>(vlrs_.size()));
    p[104] = static_cast<uint8_t>(lay_.fmt | (laz_ ? 0x80 : 0));
    st(p + 105, static_cast<uint16_t>(rec_len_));
    bool legacy_ok = count_ <= 0xFFFFFFFFull && lay_.fmt < 6;
    st(p + 107, legacy_ok ? static_cast<uint32_t>(count_) : uint32_t(0));
    for (int r = 0; r < 5; ++r)
      st(p + 111 + 4 * r, legacy_ok && by_return_[r] <= 0xFFFFFFFFull ? static_cast<uint32_t>(by_return_[r]) : 0u);
    for (int a = 0; a < 3; ++a) {
      st(p + 131 + 8 * a, scale_[a]);
      st(p + 155 + 8 * a, offset_[a]);
    }
    for (int a = 0; a < 3; ++a) {
      double mn = count_ ? imin_[a] * scale_[a] + offset_[a] : 0.0;
      double mx = count_ ? imax_[a] * scale_[a] + offset_[a] : 0.0;
      st(p + 179 + 16 * a, mx);
      st(p + 187 + 16 * a, mn);
    }
    if (minor_ >= 3) st(p + 227, uint64_t(0));
    if (minor_ >= 4) {
      st(p + 235, evlr_start_);
      st(p + 243, static_cast<uint32_t>(evlrs_.size()));
      st(p + 247, count_);
      for (int r = 0; r < 15; ++r) st(p + 255 + 8 * r, by_return_[r]);
    }
    return h;
  }

  std::string path_;
  AtomicFile out_;
  WriteOptions opt_;
  PointCloud pending_;
  bool inited_ = false;
  std::FILE* f_ = nullptr;
  Layout lay_;
  uint8_t minor_ = 4;
  Eigen::Vector3d scale_, offset_;
  bool src_degrees_ = false;
  uint16_t global_encoding_ = 0;
  LasHeaderInfo head_src_;
  std::vector<LasVlr> vlrs_, evlrs_;
  std::vector<ExtraOut> extras_;
  int std_len_ = 0;
  size_t rec_len_ = 0;
  uint16_t header_size_ = 375;
  uint32_t data_offset_ = 0;
  uint64_t count_ = 0, evlr_start_ = 0;
  uint64_t by_return_[15] = {0};
  int32_t imin_[3] = {std::numeric_limits<int32_t>::max(), std::numeric_limits<int32_t>::max(),
                      std::numeric_limits<int32_t>::max()};
  int32_t imax_[3] = {std::numeric_limits<int32_t>::min(), std::numeric_limits<int32_t>::min(),
                      std::numeric_limits<int32_t>::min()};
  std::vector<uint8_t> buf_;
  std::unique_ptr<laz::LazRecordWriter> laz_;  // .laz output
  bool closed_ = false;
};

}  // namespace

int standard_record_length(int f) {
  static const int len[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
  return (f >= 0 && f <= 10) ? len[f] : 0;
}
bool format_supported(int f) { return (f >= 0 && f <= 3) || (f >= 6 && f <= 8); }

std::unique_ptr<PointReader> open_las_reader(const std::string& path) { return std::make_unique<LasReader>(path); }

PointCloud read_las(const std::string& path) {
  LasReader r(path);
  const uint64_t n = r.count();
  if (n == 0) throw Error(path, "file has no points");
  if (n > std::numeric_limits<size_t>::max() / 64) throw Error(path, "too many points");
  PointCloud c;
  r.prepare(c, static_cast<size_t>(n));
  const size_t chunk = 1 << 16;  // a 2 MB read buffer: memory is the cloud itself
  for (size_t at = 0; at < n; at += chunk) r.decode_into(c, at, std::min<size_t>(chunk, n - at));
  return c;
}

std::unique_ptr<PointWriter> open_las_writer(const std::string& path, const PointCloud& prototype,
                                             const WriteOptions& opt) {
  return std::make_unique<LasWriter>(path, prototype, opt);
}

}  // namespace terraseg::las
