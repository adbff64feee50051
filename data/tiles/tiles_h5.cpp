#include "data/tiles/tiles_h5.hpp"

#include <H5Cpp.h>

#include <mutex>
#include <sstream>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"

namespace terraseg {

namespace {
std::recursive_mutex& h5_mutex() {
  static std::recursive_mutex m;
  return m;
}

H5::StrType vlen_str() {
  H5::StrType t(H5::PredType::C_S1, H5T_VARIABLE);
  t.setCset(H5T_CSET_UTF8);
  return t;
}

void attr_str(H5::H5Object& o, const char* name, const std::string& v) {
  H5::StrType t = vlen_str();
  H5::Attribute a = o.createAttribute(name, t, H5::DataSpace(H5S_SCALAR));
  a.write(t, v);
}
template <class T>
void attr_num(H5::H5Object& o, const char* name, T v, const H5::PredType& type) {
  H5::Attribute a = o.createAttribute(name, type, H5::DataSpace(H5S_SCALAR));
  a.write(type, &v);
}
std::string read_attr_str(const H5::H5Object& o, const char* name) {
  H5::Attribute a = o.openAttribute(name);
  std::string s;
  a.read(a.getStrType(), s);
  return s;
}
template <class T>
T read_attr_num(const H5::H5Object& o, const char* name, const H5::PredType& type) {
  T v{};
  o.openAttribute(name).read(type, &v);
  return v;
}

std::string join(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}
std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream is(s);
  std::string line;
  while (std::getline(is, line))
    if (!line.empty()) out.push_back(line);
  return out;
}

// An extendible 1D/2D dataset appended row by row.
struct Appendable {
  std::unique_ptr<H5::DataSet> dsp;
  H5::PredType mem;
  hsize_t cols = 1;  // 0 means 1D
  bool twod = false;
  hsize_t rows = 0;
  Appendable(H5::Group& g, const char* name, const H5::PredType& file_type, const H5::PredType& mem_type,
             hsize_t ncols, bool two_d, hsize_t chunk_rows, int deflate)
      : mem(mem_type), cols(ncols), twod(two_d) {
    hsize_t dims[2] = {0, ncols}, maxd[2] = {H5S_UNLIMITED, ncols}, chunk[2] = {chunk_rows, ncols};
    H5::DataSpace space(twod ? 2 : 1, dims, maxd);
    H5::DSetCreatPropList p;
    p.setChunk(twod ? 2 : 1, chunk);
    if (deflate > 0) {
      p.setShuffle();
      p.setDeflate(deflate);
    }
    dsp = std::make_unique<H5::DataSet>(g.createDataSet(name, file_type, space, p));
  }
  void append(const void* data, hsize_t nrows) {
    if (nrows == 0) return;
    hsize_t newdims[2] = {rows + nrows, cols};
    H5::DataSet& ds = *dsp;
    ds.extend(newdims);
    H5::DataSpace fs = ds.getSpace();
    hsize_t start[2] = {rows, 0}, count[2] = {nrows, cols};
    fs.selectHyperslab(H5S_SELECT_SET, count, start);
    H5::DataSpace ms(twod ? 2 : 1, count);
    ds.write(data, mem, ms, fs);
    rows += nrows;
  }
};

template <class T>
void read_rows(const H5::DataSet& ds, const H5::PredType& mem, hsize_t begin, hsize_t nrows, hsize_t cols,
               bool twod, std::vector<T>& out) {
  out.resize(size_t(nrows * cols));
  if (nrows == 0) return;
  H5::DataSpace fs = ds.getSpace();
  hsize_t start[2] = {begin, 0}, count[2] = {nrows, cols};
  fs.selectHyperslab(H5S_SELECT_SET, count, start);
  H5::DataSpace ms(twod ? 2 : 1, count);
  ds.read(out.data(), mem, ms, fs);
}
template <class T>
std::vector<T> read_all(const H5::DataSet& ds, const H5::PredType& mem) {
  H5::DataSpace fs = ds.getSpace();
  hssize_t n = fs.getSimpleExtentNpoints();
  std::vector<T> out(size_t(std::max<hssize_t>(n, 0)));
  if (n > 0) ds.read(out.data(), mem);
  return out;
}
}  // namespace

// ---------------------------------------------------------------- writer
struct TileStoreWriter::Impl {
  TileStoreMeta meta;
  AtomicFile file;
  std::unique_ptr<H5::H5File> h5;
  std::unique_ptr<H5::Group> tiles, voxels;
  std::unique_ptr<Appendable> tix, tiy, trot, trotdeg, tcentre, torigin, toffset, tanchor;
  std::unique_ptr<Appendable> coords, features, labels, counts;
  int64_t ntiles = 0, nvox = 0;
  bool closed = false;
  int nxy = 0;
  explicit Impl(const std::string& path, const TileStoreMeta& m) : meta(m), file(path) {}
};

TileStoreWriter::TileStoreWriter(const std::string& path, const TileStoreMeta& meta) {
  std::lock_guard<std::recursive_mutex> lock(h5_mutex());
  impl_ = std::make_unique<Impl>(path, meta);
  Impl& I = *impl_;
  try {
    H5::Exception::dontPrint();
    I.h5 = std::make_unique<H5::H5File>(I.file.temp_path(), H5F_ACC_TRUNC);
    H5::Group root = I.h5->openGroup("/");
    const VoxelConfig& v = meta.voxel;
    attr_num<int32_t>(root, "format_version", kTileStoreFormatVersion, H5::PredType::NATIVE_INT32);
    attr_str(root, "producer", "terraseg");
    attr_num<double>(root, "voxel_size", v.voxel_size, H5::PredType::NATIVE_DOUBLE);
    attr_num<int32_t>(root, "tile_xy", v.tile_xy, H5::PredType::NATIVE_INT32);
    attr_num<int32_t>(root, "halo", v.halo, H5::PredType::NATIVE_INT32);
    attr_num<int32_t>(root, "tile_z", v.tile_z, H5::PredType::NATIVE_INT32);
    attr_str(root, "z_anchor", v.z_anchor);
    attr_str(root, "crs_wkt", meta.crs_wkt);
    attr_num<int32_t>(root, "crs_epsg", meta.crs_epsg, H5::PredType::NATIVE_INT32);
    attr_str(root, "class_names", "ground,building,tree");
    attr_str(root, "class_map", config::to_yaml(meta.class_map));
    attr_str(root, "config", meta.config_yaml);
    attr_str(root, "sources", join(meta.sources, "\n"));
    {
      hsize_t n = meta.feature_names.size();
      H5::DataSpace sp(1, &n);
      H5::StrType st = vlen_str();
      H5::DataSet ds = I.h5->createDataSet("/feature_names", st, sp);
      std::vector<const char*> ptrs;
      for (const auto& s : meta.feature_names) ptrs.push_back(s.c_str());
      if (n) ds.write(ptrs.data(), st);
    }
    I.nxy = v.tile_nxy();
    I.tiles = std::make_unique<H5::Group>(I.h5->createGroup("/tiles"));
    I.voxels = std::make_unique<H5::Group>(I.h5->createGroup("/voxels"));
    using P = H5::PredType;
    I.tix = std::make_unique<Appendable>(*I.tiles, "tile_ix", P::STD_I32LE, P::NATIVE_INT32, 1, false, 1024, 0);
    I.tiy = std::make_unique<Appendable>(*I.tiles, "tile_iy", P::STD_I32LE, P::NATIVE_INT32, 1, false, 1024, 0);
    I.trot = std::make_unique<Appendable>(*I.tiles, "rotation", P::STD_I32LE, P::NATIVE_INT32, 1, false, 1024, 0);
    I.trotdeg =
        std::make_unique<Appendable>(*I.tiles, "rotation_deg", P::IEEE_F64LE, P::NATIVE_DOUBLE, 1, false, 1024, 0);
    I.tcentre =
        std::make_unique<Appendable>(*I.tiles, "scene_centre", P::IEEE_F64LE, P::NATIVE_DOUBLE, 2, true, 1024, 0);
    I.torigin = std::make_unique<Appendable>(*I.tiles, "origin", P::IEEE_F64LE, P::NATIVE_DOUBLE, 3, true, 1024, 0);
    I.toffset =
        std::make_unique<Appendable>(*I.tiles, "voxel_offset", P::STD_I64LE, P::NATIVE_INT64, 1, false, 1024, 0);
    I.tanchor = std::make_unique<Appendable>(*I.tiles, "column_anchor", P::IEEE_F32LE, P::NATIVE_FLOAT,
                                             hsize_t(I.nxy) * I.nxy, true, 8, 4);
    const hsize_t F = meta.feature_names.size();
    I.coords = std::make_unique<Appendable>(*I.voxels, "coords", P::STD_I16LE, P::NATIVE_INT16, 3, true, 32768, 4);
    I.features =
        std::make_unique<Appendable>(*I.voxels, "features", P::IEEE_F32LE, P::NATIVE_FLOAT, F, true, 16384, 1);
    I.labels = std::make_unique<Appendable>(*I.voxels, "labels", P::STD_U8LE, P::NATIVE_UINT8, 1, false, 65536, 4);
    I.counts =
        std::make_unique<Appendable>(*I.voxels, "point_count", P::STD_U32LE, P::NATIVE_UINT32, 1, false, 65536, 4);
    int64_t zero = 0;
    I.toffset->append(&zero, 1);
  } catch (const H5::Exception& e) {
    throw Error(path, "cannot create HDF5 tile store: " + e.getDetailMsg());
  }
}

TileStoreWriter::~TileStoreWriter() {
  if (!impl_) return;
  std::lock_guard<std::recursive_mutex> lock(h5_mutex());
  try {
    if (!impl_->closed && impl_->h5) impl_->h5->close();
  } catch (...) {
  }
  impl_.reset();  // AtomicFile removes the temporary if not committed
}

void TileStoreWriter::write(const VoxelTile& t) {
  std::lock_guard<std::recursive_mutex> lock(h5_mutex());
  Impl& I = *impl_;
  const std::string& where = I.file.final_path();
  if (I.closed) throw Error(where, "tile store already closed");
  const VoxelConfig& v = I.meta.voxel;
  if (t.nx != I.nxy || t.ny != I.nxy || t.nz != v.tile_z)
    throw Error(where, "tile grid " + std::to_string(t.nx) + "x" + std::to_string(t.ny) + "x" +
                           std::to_string(t.nz) + " does not match the store's " + std::to_string(I.nxy) + "x" +
                           std::to_string(I.nxy) + "x" + std::to_string(v.tile_z));
  if (t.feature_names != I.meta.feature_names) throw Error(where, "tile feature names differ from the store's");
  const size_t V = t.num_voxels(), F = t.num_features();
  if (t.features.size() != V * F) throw Error(where, "tile features size mismatch");
  try {
    I.tix->append(&t.tile_ix, 1);
    I.tiy->append(&t.tile_iy, 1);
    I.trot->append(&t.rotation, 1);
    I.trotdeg->append(&t.rotation_deg, 1);
    double c[2] = {t.scene_centre.x(), t.scene_centre.y()};
    I.tcentre->append(c, 1);
    double o[3] = {t.origin.x(), t.origin.y(), t.origin.z()};
    I.torigin->append(o, 1);
    std::vector<float> anchor = t.column_anchor;
    anchor.resize(size_t(I.nxy) * I.nxy, 0.f);
    I.tanchor->append(anchor.data(), 1);
    I.coords->append(t.coords.data(), V);
    I.features->append(t.features.data(), V);
    std::vector<uint8_t> lab = t.labels;
    lab.resize(V, kIgnore);
    I.labels->append(lab.data(), V);
    std::vector<uint32_t> cnt = t.point_count;
    cnt.resize(V, 0);
    I.counts->append(cnt.data(), V);
    I.nvox += int64_t(V);
    I.toffset->append(&I.nvox, 1);
    I.ntiles++;
  } catch (const H5::Exception& e) {
    throw Error(where, "HDF5 write failed: " + e.getDetailMsg());
  }
}

int64_t TileStoreWriter::num_tiles() const { return impl_->ntiles; }
int64_t TileStoreWriter::num_voxels() const { return impl_->nvox; }

void TileStoreWriter::close() {
  std::lock_guard<std::recursive_mutex> lock(h5_mutex());
  Impl& I = *impl_;
  if (I.closed) return;
  try {
    H5::Group root = I.h5->openGroup("/");
    attr_num<int64_t>(root, "num_tiles", I.ntiles, H5::PredType::NATIVE_INT64);
    attr_num<int64_t>(root, "num_voxels", I.nvox, H5::PredType::NATIVE_INT64);
    I.tix.reset(), I.tiy.reset(), I.trot.reset(), I.trotdeg.reset(), I.tcentre.reset(), I.torigin.reset();
    I.toffset.reset(), I.tanchor.reset(), I.coords.reset(), I.features.reset(), I.labels.reset(), I.counts.reset();
    I.tiles.reset();
    I.voxels.reset();
    root.close();
    I.h5->close();
  } catch (const H5::Exception& e) {
    throw Error(I.file.final_path(), "HDF5 close failed: " + e.getDetailMsg());
  }
  I.closed = true;
  I.file.commit();
}

// ---------------------------------------------------------------- reader
struct TileStoreReader::Impl {
  std::string path;
  std::unique_ptr<H5::H5File> h5;
  TileStoreMeta meta;
  std::vector<TileInfo> infos;
  std::vector<double> centre, origin;
  std::unique_ptr<H5::DataSet> anchor, coords, features, labels, counts;
  int nxy = 0;
};

TileStoreReader::TileStoreReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
  std::lock_guard<std::recursive_mutex> lock(h5_mutex());
  Impl& I = *impl_;
  I.path = path;
  try {
    H5::Exception::dontPrint();
    if (!H5::H5File::isHdf5(path)) throw Error(path, "not an HDF5 file");
    I.h5 = std::make_unique<H5::H5File>(path, H5F_ACC_RDONLY);
    H5::Group root = I.h5->openGroup("/");
    if (!root.attrExists("format_version")) throw Error(path, "not a terraseg tile store (no format_version)");
    int ver = read_attr_num<int32_t>(root, "format_version", H5::PredType::NATIVE_INT32);
    if (ver != kTileStoreFormatVersion)
      throw Error(path, "tile store format_version " + std::to_string(ver) + " is not supported (expected " +
                            std::to_string(kTileStoreFormatVersion) + ")");
    TileStoreMeta& m = I.meta;
    m.format_version = ver;
    m.voxel.voxel_size = read_attr_num<double>(root, "voxel_size", H5::PredType::NATIVE_DOUBLE);
    m.voxel.tile_xy = read_attr_num<int32_t>(root, "tile_xy", H5::PredType::NATIVE_INT32);
    m.voxel.halo = read_attr_num<int32_t>(root, "halo", H5::PredType::NATIVE_INT32);
    m.voxel.tile_z = read_attr_num<int32_t>(root, "tile_z", H5::PredType::NATIVE_INT32);
    m.voxel.z_anchor = read_attr_str(root, "z_anchor");
    m.crs_wkt = read_attr_str(root, "crs_wkt");
    m.crs_epsg = read_attr_num<int32_t>(root, "crs_epsg", H5::PredType::NATIVE_INT32);
    m.config_yaml = read_attr_str(root, "config");
    m.sources = split_lines(read_attr_str(root, "sources"));
    {
      YAML::Node n = YAML::Load(read_attr_str(root, "class_map"));
      config::apply(m.class_map, n, path + " class_map");
    }
    if (!root.attrExists("num_tiles")) throw Error(path, "tile store was not closed properly (no num_tiles)");
    m.num_tiles = read_attr_num<int64_t>(root, "num_tiles", H5::PredType::NATIVE_INT64);
    m.num_voxels = read_attr_num<int64_t>(root, "num_voxels", H5::PredType::NATIVE_INT64);
    {
      H5::DataSet ds = I.h5->openDataSet("/feature_names");
      hssize_t n = ds.getSpace().getSimpleExtentNpoints();
      std::vector<char*> ptrs(size_t(n), nullptr);
      H5::StrType st = vlen_str();
      if (n) ds.read(ptrs.data(), st);
      m.feature_names.clear();
      for (char* p : ptrs) m.feature_names.push_back(p ? p : "");
      if (n) H5Dvlen_reclaim(st.getId(), ds.getSpace().getId(), H5P_DEFAULT, ptrs.data());
    }
    using P = H5::PredType;
    auto ix = read_all<int32_t>(I.h5->openDataSet("/tiles/tile_ix"), P::NATIVE_INT32);
    auto iy = read_all<int32_t>(I.h5->openDataSet("/tiles/tile_iy"), P::NATIVE_INT32);
    auto rot = read_all<int32_t>(I.h5->openDataSet("/tiles/rotation"), P::NATIVE_INT32);
    auto rotdeg = read_all<double>(I.h5->openDataSet("/tiles/rotation_deg"), P::NATIVE_DOUBLE);
    auto off = read_all<int64_t>(I.h5->openDataSet("/tiles/voxel_offset"), P::NATIVE_INT64);
    I.centre = read_all<double>(I.h5->openDataSet("/tiles/scene_centre"), P::NATIVE_DOUBLE);
    I.origin = read_all<double>(I.h5->openDataSet("/tiles/origin"), P::NATIVE_DOUBLE);
    size_t T = size_t(m.num_tiles);
    if (ix.size() != T || iy.size() != T || rot.size() != T || rotdeg.size() != T || off.size() != T + 1 ||
        I.centre.size() != 2 * T || I.origin.size() != 3 * T)
      throw Error(path, "tile tables disagree with num_tiles");
    I.infos.resize(T);
    for (size_t i = 0; i < T; ++i) {
      TileInfo& t = I.infos[i];
      t.tile_ix = ix[i], t.tile_iy = iy[i], t.rotation = rot[i], t.rotation_deg = rotdeg[i];
      t.voxel_begin = off[i], t.voxel_end = off[i + 1];
      if (t.voxel_end < t.voxel_begin || t.voxel_end > m.num_voxels) throw Error(path, "bad voxel_offset table");
    }
    I.nxy = m.voxel.tile_nxy();
    I.anchor = std::make_unique<H5::DataSet>(I.h5->openDataSet("/tiles/column_anchor"));
    I.coords = std::make_unique<H5::DataSet>(I.h5->openDataSet("/voxels/coords"));
    I.features = std::make_unique<H5::DataSet>(I.h5->openDataSet("/voxels/features"));
    I.labels = std::make_unique<H5::DataSet>(I.h5->openDataSet("/voxels/labels"));
    I.counts = std::make_unique<H5::DataSet>(I.h5->openDataSet("/voxels/point_count"));
  } catch (const H5::Exception& e) {
    throw Error(path, "cannot read HDF5 tile store: " + e.getDetailMsg());
  }
}

TileStoreReader::~TileStoreReader() {
  std::lock_guard<std::recursive_mutex> lock(h5_mutex());
  impl_.reset();
}

size_t TileStoreReader::size() const { return impl_->infos.size(); }
const TileStoreMeta& TileStoreReader::meta() const { return impl_->meta; }
const std::string& TileStoreReader::path() const { return impl_->path; }
const TileInfo& TileStoreReader::info(size_t i) const {
  if (i >= impl_->infos.size())
    throw Error(impl_->path, "tile index " + std::to_string(i) + " out of range (" +
                                 std::to_string(impl_->infos.size()) + " tiles)");
  return impl_->infos[i];
}

VoxelTile TileStoreReader::read(size_t i) const {
  const TileInfo& info = this->info(i);
  std::lock_guard<std::recursive_mutex> lock(h5_mutex());
  const Impl& I = *impl_;
  const TileStoreMeta& m = I.meta;
  VoxelTile t;
  t.tile_ix = info.tile_ix, t.tile_iy = info.tile_iy, t.rotation = info.rotation, t.rotation_deg = info.rotation_deg;
  t.nx = t.ny = I.nxy;
  t.nz = m.voxel.tile_z;
  t.halo = m.voxel.halo;
  t.voxel_size = m.voxel.voxel_size;
  t.origin = Eigen::Vector3d(I.origin[3 * i], I.origin[3 * i + 1], I.origin[3 * i + 2]);
  t.scene_centre = Eigen::Vector2d(I.centre[2 * i], I.centre[2 * i + 1]);
  t.feature_names = m.feature_names;
  const hsize_t b = hsize_t(info.voxel_begin), n = hsize_t(info.num_voxels()), F = m.feature_names.size();
  using P = H5::PredType;
  try {
    read_rows(*I.anchor, P::NATIVE_FLOAT, i, 1, hsize_t(I.nxy) * I.nxy, true, t.column_anchor);
    std::vector<int16_t> c;
    read_rows(*I.coords, P::NATIVE_INT16, b, n, 3, true, c);
    t.coords.resize(n);
    for (size_t k = 0; k < n; ++k) t.coords[k] = {c[3 * k], c[3 * k + 1], c[3 * k + 2]};
    read_rows(*I.features, P::NATIVE_FLOAT, b, n, F, true, t.features);
    read_rows(*I.labels, P::NATIVE_UINT8, b, n, 1, false, t.labels);
    read_rows(*I.counts, P::NATIVE_UINT32, b, n, 1, false, t.point_count);
  } catch (const H5::Exception& e) {
    throw Error(I.path, "cannot read tile " + std::to_string(i) + ": " + e.getDetailMsg());
  }
  return t;
}

std::vector<uint8_t> TileStoreReader::read_labels(size_t i) const {
  const TileInfo& info = this->info(i);
  std::lock_guard<std::recursive_mutex> lock(h5_mutex());
  std::vector<uint8_t> out;
  try {
    read_rows(*impl_->labels, H5::PredType::NATIVE_UINT8, hsize_t(info.voxel_begin), hsize_t(info.num_voxels()), 1,
              false, out);
  } catch (const H5::Exception& e) {
    throw Error(impl_->path, "cannot read labels of tile " + std::to_string(i) + ": " + e.getDetailMsg());
  }
  return out;
}

}  // namespace terraseg
