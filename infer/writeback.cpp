#include "infer/writeback.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "data/io/las_transcode.hpp"
#include "data/core/log.hpp"

namespace terraseg {

namespace {
std::atomic<int> g_store_counter{0};

std::string lower_ext(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

uint8_t quant(float p) { return static_cast<uint8_t>(std::lround(std::clamp(p, 0.f, 1.f) * 255.f)); }
}  // namespace

LabelStore::LabelStore(const std::string& dir, uint64_t n, bool with_probs) : n_(n) {
  path_ = dir + "/labels-" + std::to_string(::getpid()) + "-" + std::to_string(g_store_counter++) + ".bin";
  bytes_ = static_cast<size_t>(n) * (with_probs ? 4 : 1);
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0600);
  if (fd_ < 0) throw Error(path_, std::string("cannot create temporary label file: ") + std::strerror(errno));
  if (bytes_ == 0) return;
  if (::ftruncate(fd_, static_cast<off_t>(bytes_)) != 0) {
    ::close(fd_);
    ::unlink(path_.c_str());
    throw Error(path_, "cannot size temporary label file (disk full?)");
  }
  void* m = ::mmap(nullptr, bytes_, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, 0);
  if (m == MAP_FAILED) {
    ::close(fd_);
    ::unlink(path_.c_str());
    throw Error(path_, "cannot map temporary label file");
  }
  base_ = static_cast<uint8_t*>(m);
  labels_ = base_;
  std::memset(labels_, kIgnore, n);
  if (with_probs) probs_ = base_ + n;  // zero-filled by ftruncate
}

LabelStore::~LabelStore() {
  if (base_) ::munmap(base_, bytes_);
  if (fd_ >= 0) ::close(fd_);
  ::unlink(path_.c_str());
}

void LabelStore::set_probs(uint64_t i, float pg, float pb, float pt) {
  if (!probs_) return;
  probs_[3 * i] = quant(pg);
  probs_[3 * i + 1] = quant(pb);
  probs_[3 * i + 2] = quant(pt);
}

uint64_t LabelStore::count_unlabelled() const {
  uint64_t c = 0;
  for (uint64_t i = 0; i < n_; ++i) c += labels_[i] == kIgnore;
  return c;
}

namespace {

uint8_t code_of(uint8_t cls, const ClassMap& m) {
  switch (cls) {
    case kGround: return static_cast<uint8_t>(m.out_ground);
    case kBuilding: return static_cast<uint8_t>(m.out_building);
    case kTree: return static_cast<uint8_t>(m.out_tree);
    default: return static_cast<uint8_t>(m.out_unlabelled);
  }
}

// Sets the classification of n records (the first is point `first`):
// formats 0-5 the low 5 bits of byte 15 (flags kept), formats 6-10 byte 16.
void patch_classes(uint8_t* recs, size_t n, uint64_t first, int fmt, size_t rec_len, const LabelStore& store,
                   const ClassMap& map) {
  const size_t cls_off = fmt >= 6 ? 16 : 15;
  for (size_t j = 0; j < n; ++j) {
    uint8_t& c = recs[j * rec_len + cls_off];
    const uint8_t code = code_of(store.label(first + j), map);
    c = fmt >= 6 ? code : static_cast<uint8_t>((c & 0xE0) | (code & 0x1F));
  }
}

template <class T>
T get(const std::vector<uint8_t>& h, size_t off) {
  T v;
  std::memcpy(&v, h.data() + off, sizeof(T));
  return v;
}

// Byte copy + classification patch. Returns false when the file is not a
// plain LAS this path understands (then the writer path is used).
bool patch_las(const std::string& input, const std::string& output, const LabelStore& store, const ClassMap& map) {
  FILE* in = std::fopen(input.c_str(), "rb");
  if (!in) throw Error(input, std::string("cannot open: ") + std::strerror(errno));
  struct Closer {
    FILE* f;
    ~Closer() {
      if (f) std::fclose(f);
    }
  } cin{in};
  std::vector<uint8_t> h(375, 0);
  const size_t got = std::fread(h.data(), 1, h.size(), in);
  if (got < 227 || std::memcmp(h.data(), "LASF", 4) != 0) return false;
  const uint8_t minor = h[25];
  const uint16_t header_size = get<uint16_t>(h, 94);
  const uint32_t offset = get<uint32_t>(h, 96);
  const uint8_t fmt_byte = h[104];
  if (fmt_byte & 0xC0) return false;  // compressed
  const int fmt = fmt_byte & 0x3F;
  const uint16_t rec_len = get<uint16_t>(h, 105);
  uint64_t count = get<uint32_t>(h, 107);
  if (minor >= 4 && header_size >= 255 && got >= 255) {
    const uint64_t c64 = get<uint64_t>(h, 247);
    if (c64) count = c64;
  }
  if (fmt > 10 || count != store.size()) return false;
  const size_t cls_off = fmt >= 6 ? 16 : 15;
  if (rec_len < cls_off + 1) return false;
  // Sanity: file holds the records.
  std::error_code ec;
  const uint64_t fsize = std::filesystem::file_size(input, ec);
  if (ec || fsize < offset + count * rec_len) return false;

  AtomicFile af(output);
  FILE* out = std::fopen(af.temp_path().c_str(), "wb");
  if (!out) throw Error(output, std::string("cannot create output: ") + std::strerror(errno));
  Closer cout{out};
  auto copy = [&](uint64_t bytes) {
    std::vector<uint8_t> buf(1 << 20);
    while (bytes > 0) {
      const size_t k = static_cast<size_t>(std::min<uint64_t>(bytes, buf.size()));
      if (std::fread(buf.data(), 1, k, in) != k) throw Error(input, "file ended early");
      if (std::fwrite(buf.data(), 1, k, out) != k) throw Error(output, "write failed (disk full?)");
      bytes -= k;
    }
  };
  std::fseek(in, 0, SEEK_SET);
  copy(offset);
  const size_t per = std::max<size_t>(1, (4u << 20) / rec_len);
  std::vector<uint8_t> buf(per * rec_len);
  uint64_t i = 0;
  while (i < count) {
    const size_t k = static_cast<size_t>(std::min<uint64_t>(per, count - i));
    if (std::fread(buf.data(), rec_len, k, in) != k) throw Error(input, "file ended early");
    patch_classes(buf.data(), k, i, fmt, rec_len, store, map);
    if (std::fwrite(buf.data(), rec_len, k, out) != k) throw Error(output, "write failed (disk full?)");
    i += k;
  }
  copy(fsize - offset - count * rec_len);  // EVLRs and anything after the points
  if (std::fclose(out) != 0) {
    cout.f = nullptr;
    throw Error(output, "write failed (disk full?)");
  }
  cout.f = nullptr;
  af.commit();
  return true;
}

void rewrite(const std::string& input, const std::string& output, const LabelStore& store, const ClassMap& map) {
  auto reader = open_reader(input);
  const bool probs = store.with_probs();
  std::unique_ptr<PointWriter> writer;
  PointCloud chunk;
  uint64_t i0 = 0;
  WriteOptions wo;
  // A LAS written from a PLY (or a LAS with new extra dims) needs a format
  // that has room for the classification: the writer picks it from the columns.
  while (true) {
    const size_t n = reader->read(chunk, 1 << 20);
    if (n == 0) break;
    if (i0 + n > store.size()) throw Error(input, "has more points than on the first pass");
    chunk.classification.resize(n);
    for (size_t j = 0; j < n; ++j) chunk.classification[j] = code_of(store.label(i0 + j), map);
    if (probs) {
      const char* names[3] = {"prob_ground", "prob_building", "prob_tree"};
      for (int c = 0; c < 3; ++c) {
        ExtraDim& e = chunk.add_extra(names[c], 1, std::string("P(") + class_name(c) + ") from terraseg-infer");
        e.scale = 1.0 / 255.0;
        e.values.resize(n);
        for (size_t j = 0; j < n; ++j) e.values[j] = store.probs(i0 + j)[c] / 255.0;
      }
    }
    if (!writer) writer = open_writer(output, chunk, wo);
    writer->write(chunk);
    i0 += n;
  }
  if (i0 != store.size()) throw Error(input, "has fewer points than on the first pass");
  if (!writer) throw Error(input, "no points");
  writer->close();
}

// LAZ in or out: the records are decoded, patched and re-encoded (or
// written plain); header, VLRs, EVLRs and every other field stay as they were.
bool transcode_las(const std::string& input, const std::string& output, const LabelStore& store, const ClassMap& map) {
  int fmt = -1;
  size_t rec_len = 0;
  {
    las::RecordReader r(input);
    if (r.count() != store.size() || r.record_length() < 17) return false;
    fmt = r.point_format();
    rec_len = r.record_length();
  }
  las::transcode(input, output, [&](uint8_t* recs, size_t n, uint64_t first) {
    patch_classes(recs, n, first, fmt, rec_len, store, map);
  });
  return true;
}

}  // namespace

bool write_labelled(const std::string& input, const std::string& output, const LabelStore& store,
                    const ClassMap& map) {
  const FileFormat in = detect_format(input);
  const std::string oe = lower_ext(output);
  const bool las_out = oe == ".las" || oe == ".laz";
  if (in == FileFormat::las && oe == ".las" && !store.with_probs()) {
    if (patch_las(input, output, store, map)) return true;
    log::info(input + ": LAS layout not handled by the byte-patch path; rewriting through the writer");
  } else if ((in == FileFormat::las || in == FileFormat::laz) && las_out && !store.with_probs()) {
    if (transcode_las(input, output, store, map)) return true;
    log::info(input + ": LAS layout not handled by the record path; rewriting through the writer");
  }
  if (!las_out && oe != ".ply") throw Error(output, "output must end in .las, .laz or .ply");
  rewrite(input, output, store, map);
  return false;
}

}  // namespace terraseg
