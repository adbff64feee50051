# worker threads (tiles in parallel, one thread each); 0 = all cores
threads: 0
# also write per-point class probabilities as extra bytes prob_ground, prob_building, prob_tree (u8, scale 1/255); forces the rewrite path for LAS
probabilities: false
# points per streamed read
chunk_points: 1000000
# MB of write buffer for the temporary tile files
bucket_buffer_mb: 64
# scratch folder (per-run subfolder; those of dead runs are removed); "" = $TMPDIR, else /tmp
temp_dir: ""
# tiles per forward pass of G and S in each worker (batching cuts model time ~30%; memory grows with it)
batch_tiles: 4
# test-time augmentation: average the probabilities over this many symmetries of the tile grid (1 = off, 2 = + mirror, 4 = + both mirrors, 8 = + x/y swapped); costs that many forward passes
tta: 1
# tile core in voxels per side at inference (0 = the checkpoint's); larger tiles mean less halo overhead, the networks are fully convolutional (must stay a multiple of 2^depth)
tile_xy: 0
# halo in voxels at inference (-1 = the checkpoint's)
halo: -1
# tiles owning fewer points than this are skipped (their points stay unlabelled = out_unlabelled)
min_tile_points: 1
# checkpoint choice when --checkpoint is not given (colour-aware or default)
model:
  # without --checkpoint: auto = the colour-aware checkpoint (colour/ next to default/) when the input has non-zero RGB and no multi-return pulses (photogrammetry, meshes; coloured LiDAR keeps the default), else the colour-blind default; on = always the colour-aware one; off = always the default
  colour: "auto"
  # auto: points read from the start of the input to look for non-zero RGB and multi-return pulses
  colour_scan_points: 1000000
# voxel size that follows the measured point density (sparse files; not for catalogs)
density:
  # voxelize sparse files at a coarser voxel size (cost follows points, not area)
  enabled: true
  # pts/m^2 (of occupied cells) at or above which the checkpoint's voxel size is used; below it the voxel size grows by sqrt(reference_density / density)
  reference_density: 2
  # largest voxel size multiplier
  max_scale: 2.5
  # the multiplier is floored to multiples of this
  step: 0.5
  # metres: occupancy cells of the density measurement
  cell: 10
  # fixed voxel size multiplier (0 = from the measured density; 1 = never adapt)
  scale: 0
# isolated points (stray returns) left out of the model's input
noise:
  # leave isolated points (stray returns in the air or under the terrain) out of the model's input; they take their nearest point's label
  enabled: true
  # isolation radius in point spacings (spacing = 1/sqrt(points per m^2 of the tile's occupied 5 m cells))
  radius_spacing: 4
  # metres: smallest isolation radius
  min_radius: 2
  # points of a cluster (cells of the isolation radius, 26-connected) that is still noise: 1 = single points only
  max_cluster: 32
# post-processing steps
post:
  # step 0: classical ground filter combined with model G on sparse tiles
  ground_hybrid:
    # on sparse tiles, combine model G's ground with the classical PMF ground filter
    enabled: true
    # pts/m^2 (all points per m^2 of occupied 5 m cells of the tile): only tiles below this use the filter
    max_density: 3
    # pts/m^2 (same measure, over the whole file when the filter runs on the whole cloud, else the tile's): sparser inputs are left to model G too (too few points per filter cell to see the terrain)
    min_density: 0.7
    # points G calls ground with P(ground) >= this stay ground whatever the filter says
    p_keep: 0.95
    # points the filter calls ground stay non-ground when P(ground) < this
    p_reject: 0.2
    # agreement gate: p_reject applies only on tiles where model G calls non-ground at most this fraction of the points the filter calls ground (1 = on every tile)
    veto_max_rejected: 0.3
    # largest PMF raster (cells of pmf.cell_size) built over the whole cloud (8 bytes per cell); larger sparse files run the filter per tile
    whole_cloud_max_cells: 25000000
    # the progressive morphological filter (metres)
    pmf:
      # raster cell in metres
      cell_size: 0.5
      # largest opening window in metres
      max_window_size: 20
      # terrain slope (height per metre) used to grow the height threshold
      slope: 0.3
      # height threshold of the first window (metres)
      initial_distance: 0.5
      # largest height threshold (metres)
      max_distance: 3
      # window growth base
      base: 2
      # windows grow exponentially (else linearly)
      exponential: true
  # step 1: ground connected components
  ground_components:
    # relabel small or floating ground components as non-ground
    enabled: true
    # pts/m²: below this measured point density, connect_m grows and min_points shrinks with the point spacing so that sparse ground is not broken into small components (0 = off)
    reference_density: 10
    # metres: ground points in 26-adjacent cells of this size are connected
    connect_m: 1
    # ground components with fewer points than this become non-ground
    min_points: 100
    # also relabel ground points floating above the local ground surface
    floating: true
    # metres: cell of the local ground surface
    dtm_cell: 2
    # quantile of the ground z in a surface cell taken as its height (0 = lowest point, 0.5 = median)
    cell_quantile: 0.5
    # metres: width of the morphological opening of that surface (objects narrower than this are removed)
    dtm_open: 16
    # metres: a ground point higher than this above the surface floats
    max_height: 0.5
    # height per metre the opened surface may climb (cone-shaped element): terrain up to this steep is kept, also at tile borders; 0 = flat square opening
    floating_slope: 0
    # also run the floating test on points sampled from a mesh (a mesh input, or points with face_index)
    floating_on_meshes: false
    # only ground points that model G calls ground with P(ground) below this can float (1 = every ground point; lower keeps confident ground on rough terrain)
    floating_p_max: 0.7
    # building/tree for relabelled points: 'model' = model S's output for the point's voxel (S runs on every voxel), 'nearest' = label of the nearest non-ground point
    s_decision: "model"
  # step 1b: building/tree refinement from planar roof segments and multi-return scatter
  building_refine:
    # refine model S's building/tree labels from geometry: large planar roof segments -> building, non-planar multi-return points away from roofs -> tree
    enabled: false
    # neighbourhood radius in point spacings (spacing = 1/sqrt(points per m^2 of occupied 5 m cells of the tile))
    radius_spacing: 4
    # metres: smallest neighbourhood radius
    min_radius: 1
    # metres: tiles that need a larger radius (too sparse) are left to the model
    max_radius: 6
    # fewer neighbours within the radius (self included): no shape, no decision
    min_neighbors: 6
    # smallest l2/l1 of a roof point's neighbourhood (lower: a line, not a surface)
    min_l2: 0.1
    # largest l3/l2 of a roof point's neighbourhood (0 = a perfect plane)
    max_l3: 0.05
    # roughness of a roof point (distance to its neighbours' plane / radius); rougher points are not roof
    max_roughness: 0.1
    # degrees: steepest roof plane (walls and steeper planes are not grown)
    max_slope_deg: 60
    # degrees: a neighbour joins a segment when its normal is within this of the current point's and the seed's
    max_angle_deg: 15
    # metres: a neighbour joins a segment when this close to the current point's plane
    plane_tol: 0.2
    # m^2: smallest roof segment (occupied xy cells of max(0.5 m, spacing))
    min_area: 25
    # metres: smallest median height of a roof segment above the tile's ground
    min_height: 2
    # largest fraction of a roof segment's points that are one of several returns
    max_multi_return: 0.3
    # roof points that model S calls tree become building only if P(building) >= this
    p_floor: 0.02
    # scattered building points away from roofs become tree when at least this fraction of their neighbours are one of several returns
    tree_multi_return: 0.5
    # smallest l3/l2 of a building point's neighbourhood for it to become tree (scattered, not a surface)
    tree_min_l3: 0.15
    # building points become tree only if model S's P(building) < this
    p_ceiling: 0.98
  # step 2: fully connected CRF smoothing of building/tree
  crf:
    # run the fully connected CRF smoothing of building/tree labels
    enabled: true
    # mean-field iterations
    iterations: 5
    # weight of the appearance kernel (position + colour; dropped without RGB)
    w_appearance: 2
    # metres: position std-dev of the appearance kernel
    sigma_pos: 1.5
    # colour std-dev of the appearance kernel (8-bit units)
    sigma_colour: 20
    # weight of the smoothness kernel (position only)
    w_smooth: 1
    # metres: position std-dev of the smoothness kernel
    sigma_smooth: 0.7
  # step 3: building cleaning by colour (needs RGB)
  building_clean:
    # local colour CRF near segmented buildings (skipped without RGB)
    enabled: true
    # metres: non-ground points this close to both classes form the local CRF
    radius: 2
    # mean-field iterations
    iterations: 5
    # weight of the position + colour kernel
    w_colour: 3
    # metres: position std-dev of the kernel
    sigma_pos: 2
    # colour std-dev of the kernel (8-bit units)
    sigma_colour: 12
  # step 4: building -> tree among multi-return pulses on sparse tiles (needs return numbers)
  sparse_vegetation:
    # on sparse tiles, building points whose nearest non-ground points are mostly one of several returns become tree
    enabled: true
    # pts/m^2 (points per m^2 of the occupied cells of side `cell` of the whole file; of the tile in catalogs): only sparser inputs are changed
    max_density: 5
    # metres: occupancy cells of the density measurement
    cell: 10
    # nearest non-ground points (the point itself included) whose returns are counted
    neighbors: 16
    # fraction of those neighbours that must be one of several returns for a building point to become tree
    min_multi_return: 0.5
# ASPRS codes written per class (out_*); input codes are not used
classes:
  # ASPRS codes that are ground
  ground: [2]
  # ASPRS codes that are building
  building: [6]
  # ASPRS codes that are tree (vegetation)
  tree: [3, 4, 5]
  # ASPRS code written for ground
  out_ground: 2
  # ASPRS code written for building
  out_building: 6
  # ASPRS code written for tree
  out_tree: 5
  # ASPRS code written for a point no step could label
  out_unlabelled: 1
