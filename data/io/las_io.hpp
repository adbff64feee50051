// LAS/LAZ 1.0-1.4 reader and 1.2-1.4 writer (point formats 0-3 and 6-8), used
// through data/io.hpp. Exposed here for tests, fuzzers and the info tool.
// LAZ (laszip VLR present) is decoded chunk by chunk by laz::LazRecordReader
// (data/io/laz_reader.hpp); an output name ending in .laz is encoded by
// laz::LazRecordWriter (WriteOptions::laz_chunk_size points per chunk).
//
// Reader: header, VLRs/EVLRs (kept in cloud.las.vlrs except the extra-bytes
// and LASzip records), CRS from the WKT record (LASF_Projection 2112) or the
// GeoTIFF keys (34735/34736/34737) with linear units, extra bytes as
// ExtraDims. Points are decoded in chunks; local = (X - Xo) * scale as float,
// where the origin Xo is an integer on the file's grid near the data centre,
// so writing back reproduces the integers exactly.
//
// Writer: header is patched on close (counts, counts by return, bounds, EVLR
// start); extra-bytes VLR rebuilt from cloud.extra; written under a temporary
// name and renamed on close (AtomicFile).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "data/io/crs.hpp"
#include "data/io/io.hpp"

namespace terraseg::las {

// Standard record size of a point format (0-10), 0 for unknown formats.
int standard_record_length(int point_format);
bool format_supported(int point_format);  // 0-3, 6-8

std::unique_ptr<PointReader> open_las_reader(const std::string& path);
// Whole file into one cloud, every column allocated once at its exact size.
PointCloud read_las(const std::string& path);

std::unique_ptr<PointWriter> open_las_writer(const std::string& path, const PointCloud& prototype,
                                             const WriteOptions& opt);

// Layout for writers whose prototype has no points: the columns of the first
// chunk (one point of it), the metadata of the prototype. Used by the LAS and
// PLY writers.
PointCloud layout_of_first(const PointCloud& prototype, const PointCloud& first_chunk);

// CRS helpers (crs_from_wkt, crs_from_vlrs, unit_of_epsg, ...): data/io/crs.hpp.

}  // namespace terraseg::las
