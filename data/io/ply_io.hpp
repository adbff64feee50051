// PLY point reader/writer (ASCII, binary little and big endian), used
// through data/io.hpp.
//
// Reader: the `vertex` element; x/y/z float or double; red/green/blue uchar
// (scaled to 16 bit by *257) or ushort; a label property named class, label,
// classification or scalar_Classification (any case) -> classification;
// intensity, nir and the LAS column names this writer uses -> those columns;
// every other scalar vertex property -> an ExtraDim. Faces (and any other
// element) are skipped: a PLY with faces still reads as its vertices here;
// mesh routing is the job of data/mesh.hpp (see ply_face_count()).
// Origin: "comment terraseg_origin X Y Z" when present (written by the float
// writer), else the first vertex rounded to whole units for double x/y/z,
// else 0 (float x/y/z are taken as they are).
//
// Writer: binary little endian by default, double x/y/z in world
// coordinates; ply_double=false writes float local coordinates plus the
// origin comment. RGB as uchar when every value is a multiple of 257 (the
// data was 8-bit), else ushort. Written under a temporary name and renamed on
// close.
#pragma once
#include <cstdint>
#include <memory>
#include <string>

#include "data/io/io.hpp"

namespace terraseg::ply {

std::unique_ptr<PointReader> open_ply_reader(const std::string& path, bool scan_bounds = true);
PointCloud read_ply(const std::string& path);
// Number of faces the header declares (0 when none); throws on a bad header.
uint64_t ply_face_count(const std::string& path);
// True when the header declares a non-empty face element (a mesh); false on a bad header too.
bool has_faces(const std::string& path);

// `known_count` >= 0 writes the exact count in the header (checked at close);
// -1 writes a fixed-width count patched at close (streaming).
std::unique_ptr<PointWriter> open_ply_writer(const std::string& path, const PointCloud& prototype,
                                             const WriteOptions& opt, int64_t known_count = -1);

}  // namespace terraseg::ply
