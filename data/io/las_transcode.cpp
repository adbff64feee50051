#include "data/io/las_transcode.hpp"
#include "data/io/bytes.hpp"

#include <sys/stat.h>
#include <sys/types.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"
#include "data/io/laz_reader.hpp"
#include "data/io/laz_writer.hpp"

namespace terraseg::las {
namespace {

using bytes::ld;
using bytes::st;

bool ends_with_laz(const std::string& p) {
  if (p.size() < 4) return false;
  std::string e = p.substr(p.size() - 4);
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e == ".laz";
}

struct File {
  std::FILE* f = nullptr;
  ~File() {
    if (f) std::fclose(f);
  }
};

}  // namespace

struct RecordReader::Impl {
  std::string path;
  File file;
  uint64_t size = 0;
  std::vector<uint8_t> header;               // header_size bytes
  std::vector<std::vector<uint8_t>> vlrs;    // 54-byte header + payload, laszip VLR excluded
  std::vector<uint8_t> gap;                  // bytes between the VLRs and the point data
  uint64_t data_offset = 0, count = 0, evlr_start = 0;
  uint32_t evlr_count = 0;
  int fmt = 0;
  size_t rec_len = 0;
  std::unique_ptr<laz::LazRecordReader> laz;

  void read_at(uint64_t off, void* dst, size_t n, const char* what) {
    if (off + n > size || fseeko(file.f, static_cast<off_t>(off), SEEK_SET) != 0 || std::fread(dst, 1, n, file.f) != n)
      throw Error(path, std::string("file is truncated (") + what + " runs past the end)");
  }
  void open();
  std::vector<uint8_t> read_vlrs();
};

std::vector<uint8_t> RecordReader::Impl::read_vlrs() {
  std::vector<uint8_t> laszip;
  uint64_t pos = header.size();
  const uint32_t n = ld<uint32_t>(header.data() + 100);
  for (uint32_t k = 0; k < n; ++k) {
    uint8_t vh[54];
    if (pos + 54 > data_offset) throw Error(path, "VLR " + std::to_string(k) + " runs into the point data");
    read_at(pos, vh, 54, "VLR");
    const uint16_t len = ld<uint16_t>(vh + 20);
    if (pos + 54 + len > data_offset) throw Error(path, "VLR " + std::to_string(k) + " runs into the point data");
    std::vector<uint8_t> v(54 + len);
    read_at(pos, v.data(), v.size(), "VLR");
    pos += v.size();
    if (std::strncmp(reinterpret_cast<const char*>(vh + 2), laz::kLaszipUserId, 16) == 0) {
      laszip.assign(v.begin() + 54, v.end());
      continue;
    }
    vlrs.push_back(std::move(v));
  }
  gap.resize(static_cast<size_t>(data_offset - pos));
  if (!gap.empty()) read_at(pos, gap.data(), gap.size(), "VLRs");
  return laszip;
}

void RecordReader::Impl::open() {
  file.f = std::fopen(path.c_str(), "rb");
  if (!file.f) throw Error(path, "cannot open: " + std::string(std::strerror(errno)));
  struct stat sb;
  if (fstat(fileno(file.f), &sb) != 0 || S_ISDIR(sb.st_mode)) throw Error(path, "not a regular file");
  size = static_cast<uint64_t>(sb.st_size);
  uint8_t h[375] = {0};
  if (size < 227) throw Error(path, "file is truncated (no LAS header)");
  read_at(0, h, static_cast<size_t>(std::min<uint64_t>(size, sizeof h)), "header");
  if (std::memcmp(h, "LASF", 4) != 0) throw Error(path, "not a LAS file (wrong signature)");
  const uint8_t minor = h[25];
  const uint16_t header_size = ld<uint16_t>(h + 94);
  if (header_size < (minor >= 4 ? 375 : minor == 3 ? 235 : 227) || header_size > size)
    throw Error(path, "invalid header size " + std::to_string(header_size));
  header.resize(header_size);
  read_at(0, header.data(), header_size, "header");
  data_offset = ld<uint32_t>(h + 96);
  if (data_offset < header_size || data_offset > size) throw Error(path, "invalid offset to point data");
  fmt = h[104] & 0x3F;
  rec_len = ld<uint16_t>(h + 105);
  count = ld<uint32_t>(h + 107);
  if (minor >= 4) {
    evlr_start = ld<uint64_t>(h + 235);
    evlr_count = ld<uint32_t>(h + 243);
    if (ld<uint64_t>(h + 247) != 0 || count == 0) count = ld<uint64_t>(h + 247);
  }
  if (evlr_count && (evlr_start < data_offset || evlr_start > size)) throw Error(path, "EVLR start lies outside the file");
  if (rec_len == 0) throw Error(path, "point record length 0");
  const std::vector<uint8_t> laszip = read_vlrs();
  if (!laszip.empty()) {
    const laz::LaszipVlr v = laz::parse_laszip_vlr(laszip, fmt, static_cast<int>(rec_len), path);
    laz = std::make_unique<laz::LazRecordReader>(file.f, path, size, data_offset, count, v);
  } else if (h[104] & 0xC0) {
    throw Error(path, "LAZ: compressed point format without a laszip VLR");
  } else if (count > ((evlr_count ? evlr_start : size) - data_offset) / rec_len) {
    throw Error(path, "file is truncated: the header says " + std::to_string(count) + " points");
  }
  if (fseeko(file.f, static_cast<off_t>(data_offset), SEEK_SET) != 0) throw Error(path, "cannot seek");
}

RecordReader::RecordReader(const std::string& path) : impl_(new Impl) {
  impl_->path = path;
  try {
    impl_->open();
  } catch (...) {
    delete impl_;
    throw;
  }
}
RecordReader::~RecordReader() { delete impl_; }
int RecordReader::point_format() const { return impl_->fmt; }
size_t RecordReader::record_length() const { return impl_->rec_len; }
uint64_t RecordReader::count() const { return impl_->count; }
bool RecordReader::compressed() const { return impl_->laz != nullptr; }

void RecordReader::read(uint8_t* dst, size_t n) {
  if (impl_->laz) {
    impl_->laz->read(dst, n);
  } else if (std::fread(dst, impl_->rec_len, n, impl_->file.f) != n) {
    throw Error(impl_->path, "file is truncated (point records missing)");
  }
}

namespace {

class Output {
 public:
  explicit Output(const std::string& path) : path_(path), af_(path) {
    f_.f = std::fopen(af_.temp_path().c_str(), "wb");
    if (!f_.f) throw Error(path, "cannot create output: " + std::string(std::strerror(errno)));
  }
  void put(const uint8_t* p, size_t n) {
    if (n && std::fwrite(p, 1, n, f_.f) != n) throw Error(path_, "write failed (disk full?)");
  }
  void put_at(uint64_t off, const uint8_t* p, size_t n) {
    if (fseeko(f_.f, static_cast<off_t>(off), SEEK_SET) != 0) throw Error(path_, "cannot seek");
    put(p, n);
    if (fseeko(f_.f, 0, SEEK_END) != 0) throw Error(path_, "cannot seek");
  }
  void commit() {
    const int rc = std::fclose(f_.f);
    f_.f = nullptr;
    if (rc != 0) throw Error(path_, "write failed (disk full?)");
    af_.commit();
  }

 private:
  std::string path_;
  AtomicFile af_;
  File f_;
};

std::vector<uint8_t> laszip_vlr_record(const laz::LaszipVlr& v) {
  const std::vector<uint8_t> body = laz::serialize_laszip_vlr(v);
  std::vector<uint8_t> r(54, 0);
  std::memcpy(r.data() + 2, laz::kLaszipUserId, std::strlen(laz::kLaszipUserId));
  st(r.data() + 18, laz::kLaszipRecordId);
  st(r.data() + 20, static_cast<uint16_t>(body.size()));
  const char* desc = "terraseg LAZ";
  std::memcpy(r.data() + 22, desc, std::strlen(desc));
  r.insert(r.end(), body.begin(), body.end());
  return r;
}

}  // namespace

void transcode(const std::string& input, const std::string& output,
               const std::function<void(uint8_t*, size_t, uint64_t)>& patch) {
  RecordReader in(input);
  RecordReader::Impl& r = *in.impl_;
  const bool laz_out = ends_with_laz(output);
  std::unique_ptr<laz::LazRecordWriter> lw;
  std::vector<std::vector<uint8_t>> vlrs = r.vlrs;
  if (laz_out) {
    lw = std::make_unique<laz::LazRecordWriter>(r.fmt, r.rec_len);
    vlrs.push_back(laszip_vlr_record(lw->vlr()));
  }
  std::vector<uint8_t> head = r.header;
  uint64_t data_offset = head.size() + r.gap.size();
  for (const auto& v : vlrs) data_offset += v.size();
  if (data_offset > 0xFFFFFFFFull) throw Error(output, "VLRs too large");
  st(head.data() + 96, static_cast<uint32_t>(data_offset));
  st(head.data() + 100, static_cast<uint32_t>(vlrs.size()));
  head[104] = static_cast<uint8_t>(r.fmt | (laz_out ? 0x80 : 0));
  Output out(output);
  out.put(head.data(), head.size());
  for (const auto& v : vlrs) out.put(v.data(), v.size());
  out.put(r.gap.data(), r.gap.size());
  const laz::LazRecordWriter::Sink sink = [&](const uint8_t* p, size_t n) { out.put(p, n); };
  const size_t block = std::max<size_t>(1, (4u << 20) / r.rec_len);
  std::vector<uint8_t> buf(block * r.rec_len);
  for (uint64_t i = 0; i < r.count; i += block) {
    const size_t k = static_cast<size_t>(std::min<uint64_t>(block, r.count - i));
    in.read(buf.data(), k);
    if (patch) patch(buf.data(), k, i);
    if (lw) lw->write(buf.data(), k, sink);
    else out.put(buf.data(), k * r.rec_len);
  }
  uint64_t end = data_offset + r.count * r.rec_len;
  if (lw) {
    const uint64_t table = data_offset + lw->finish(sink);
    uint8_t b8[8];
    st(b8, table);
    out.put_at(data_offset, b8, 8);
    end = data_offset + lw->bytes();
  }
  if (r.header[25] >= 4 && !r.evlr_count) {
    const uint8_t zero[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    out.put_at(235, zero, 8);
  }
  if (r.evlr_count) {  // EVLRs copied as they are
    std::vector<uint8_t> ev(static_cast<size_t>(r.size - r.evlr_start));
    r.read_at(r.evlr_start, ev.data(), ev.size(), "EVLRs");
    out.put(ev.data(), ev.size());
    uint8_t b8[8];
    st(b8, end);
    out.put_at(235, b8, 8);
  }
  out.commit();
}

}  // namespace terraseg::las
