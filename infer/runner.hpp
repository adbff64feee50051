// The whole inference job behind terraseg-infer, in bounded memory:
//
//   pass 1  stream the input (chunks), convert x/y/z to metres (feet files),
//           bucket every point into temporary per-tile files (core owner +
//           halo copies; infer/tile_planner.hpp). The tiling is the
//           checkpoint's (VoxelConfig tile size and halo, make_tiling).
//   tiles   for each tile (in parallel over tiles, one thread each): load its
//           points, set stray returns aside (infer/noise_points.hpp; they take
//           their nearest point's label at the end), voxelize the others
//           (data/voxel.hpp, the checkpoint's VoxelConfig),
//           run model G then model S (model/hierarchy.hpp), back-project the
//           voxel probabilities to the points, post-process (ground
//           components, CRF, building cleaning; infer/postprocess.hpp) with
//           the halo as context, and store the labels of the points the tile
//           OWNS (its core) in a memory-mapped label file.
//   pass 2  stream the input again and write every record with only its
//           classification changed (infer/writeback.hpp).
//
// Memory: the bucket write buffer (bucket_buffer_mb), one read chunk, and
// one tile per worker thread; the label file is 1 byte per point (4 with
// probabilities) of page cache. The temporary files need about 32 bytes per
// point times (1 + halo overlap) of disk, in a per-run scratch folder under
// temp_dir ($TMPDIR by default; infer/scratch.hpp removes those of dead runs).
//
// Catalog members (CatalogScope, infer/catalog.hpp): the tiling and z_ref come
// from the whole catalog's extent, only the tiles owning this file's points
// are bucketed, and the points of the neighbouring files inside those tiles'
// halos are streamed in as context (labelled, never written), so that a tile
// at a file border sees what it would see in one merged file.
#pragma once
#include <cstdint>
#include <Eigen/Core>
#include <string>
#include <vector>

#include "data/core/classes.hpp"
#include "data/core/config.hpp"
#include "data/tiles/voxel.hpp"
#include "infer/catalog.hpp"
#include "infer/density_adapt.hpp"
#include "infer/model_choice.hpp"
#include "infer/noise_points.hpp"
#include "infer/postprocess.hpp"

namespace terraseg {

class Hierarchy;

struct InferConfig {
  int threads = 0;                  // 0: all cores
  bool probabilities = false;       // write prob_ground/prob_building/prob_tree extra bytes
  int chunk_points = 1000000;       // points per streamed read
  int bucket_buffer_mb = 64;        // write buffer of the tile buckets
  std::string temp_dir;             // "" = $TMPDIR, else /tmp (a per-run folder inside)
  int batch_tiles = 4;              // tiles per forward pass of G and S (per worker)
  int tta = 1;                      // test-time augmentation: grid symmetries averaged (Hierarchy::predict)
  int tile_xy = 0;                  // 0: the checkpoint's tile core (voxels per side)
  int halo = -1;                    // -1: the checkpoint's halo (voxels)
  int min_tile_points = 1;          // tiles owning fewer points are still processed (context from halo)
  ModelChoiceConfig model;          // which checkpoint without --checkpoint (infer/model_choice.hpp)
  DensityAdaptConfig density;       // voxel size that follows the measured density (infer/density_adapt.hpp)
  NoiseConfig noise;                // isolated points left out of the model's input (infer/noise_points.hpp)
  PostprocessConfig post;
  ClassMap classes;                 // out_* codes written (the input map part is unused here)
  template <class V>
  void visit(V& v) {
    v("threads", threads, "worker threads (tiles in parallel, one thread each); 0 = all cores",
      config::in_range<int>(0, 1024));
    v("probabilities", probabilities,
      "also write per-point class probabilities as extra bytes prob_ground, prob_building, prob_tree "
      "(u8, scale 1/255); forces the rewrite path for LAS");
    v("chunk_points", chunk_points, "points per streamed read", config::in_range<int>(1000, 100000000));
    v("bucket_buffer_mb", bucket_buffer_mb, "MB of write buffer for the temporary tile files",
      config::in_range<int>(1, 65536));
    v("temp_dir", temp_dir,
      "scratch folder (per-run subfolder; those of dead runs are removed); \"\" = $TMPDIR, else /tmp");
    v("batch_tiles", batch_tiles,
      "tiles per forward pass of G and S in each worker (batching cuts model time ~30%; memory grows with it)",
      config::in_range<int>(1, 64));
    v("tta", tta,
      "test-time augmentation: average the probabilities over this many symmetries of the tile grid (1 = off, "
      "2 = + mirror, 4 = + both mirrors, 8 = + x/y swapped); costs that many forward passes",
      config::in_range<int>(1, 8));
    v("tile_xy", tile_xy,
      "tile core in voxels per side at inference (0 = the checkpoint's); larger tiles mean less halo overhead, "
      "the networks are fully convolutional (must stay a multiple of 2^depth)",
      config::in_range<int>(0, 4096));
    v("halo", halo, "halo in voxels at inference (-1 = the checkpoint's)", config::in_range<int>(-1, 1024));
    v("min_tile_points", min_tile_points, "tiles owning fewer points than this are skipped (their points stay "
      "unlabelled = out_unlabelled)", config::in_range<int>(1, 1000000000));
    v.section("model", model, "checkpoint choice when --checkpoint is not given (colour-aware or default)");
    v.section("density", density, "voxel size that follows the measured point density (sparse files; not for catalogs)");
    v.section("noise", noise, "isolated points (stray returns) left out of the model's input");
    v.section("post", post, "post-processing steps");
    v.section("classes", classes, "ASPRS codes written per class (out_*); input codes are not used");
  }
};

struct InferReport {
  uint64_t points = 0, tiles = 0, tiles_processed = 0, unlabelled = 0;
  uint64_t voxels = 0;
  uint64_t isolated = 0;  // points left out of the model's input as isolated (noise), labelled from their nearest
  double seconds_total = 0, seconds_bucket = 0, seconds_voxelize = 0, seconds_model = 0, seconds_post = 0,
         seconds_write = 0;
  // seconds_voxelize/model/post: CPU time of the worker threads summed
  // (CLOCK_THREAD_CPUTIME_ID, so other processes on the cores do not count;
  // with one torch thread per worker the model's work is on that thread);
  // the others are wall-clock.
  PostprocessReport post;
  uint64_t context_records = 0;  // tile records of neighbouring catalog files' points (context)
  uint64_t context_read = 0;    // points streamed from neighbouring files to find them
  double seconds_context = 0;   // wall-clock of those reads (inside seconds_bucket)
  bool las_patched = false;
  bool used_rgb = false;
  double xy_metres_per_unit = 1, z_metres_per_unit = 1;
  DensityAdapt density;             // measured density and the voxel size multiplier used
  double hybrid_density = -1;       // post step 0: the file's pts/m^2 of occupied 5 m cells (-1 = not measured)
  double sparse_density = -1;       // post step 4: the file's pts/m^2 of occupied cells (-1 = per tile / off)
  std::string summary() const;  // multi-line, human readable
};

// A file of a catalog: the catalog's extent (metres) fixes the tiling and
// z_ref; `context` files are read for their points near this file. The files
// are streamed in catalog order (context_before, the input, the others), so
// a tile's points come in the same order whichever of its files is labelled.
struct CatalogScope {
  Eigen::Vector3d min_m{0, 0, 0}, max_m{0, 0, 0};
  CoordinateGrid grid;  // the shared LAS grid: chunks re-based onto it (when valid)
  std::vector<std::string> context;
  size_t context_before = 0;  // context[0..context_before) precede the input in the catalog
};

InferReport run_inference(const std::string& input, const std::string& output, const Hierarchy& model,
                          const InferConfig& cfg, const CatalogScope* scope = nullptr);

// The voxel grid of a run (the checkpoint's, with tile_xy/halo overrides).
VoxelConfig inference_voxel_config(const Hierarchy& model, const InferConfig& cfg);

// Default checkpoint folder: $TERRASEG_MODELS/default when set, else
// <binary dir>/../../models/default, else ./models/default. Returns the
// first that exists (with model.yaml), or the first candidate otherwise.
std::string default_checkpoint(const std::string& argv0);

}  // namespace terraseg
