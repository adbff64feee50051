# registration (the terraseg-fuse pipeline, run on points sampled from the meshes)
fuse:
  # coarse alignment by georeference (PROJ)
  georef:
    # CRS both inputs are transformed into ("" = the city's CRS)
    target_crs: ""
    # [dx, dy, dz] metres added to UAV coordinates (the way to place a UAV cloud without CRS)
    uav_offset: [0, 0, 0]
    # [dx, dy, dz] metres added to city coordinates
    city_offset: [0, 0, 0]
  # global search before step 1 (surface-height grid correlation over yaw and x/y shift)
  global:
    # run the global search (surface-height grid correlation over yaw and x/y shift) before ICP
    enabled: true
    # metres searched each way in x and y
    max_offset_xy: 30
    # metres: the largest vertical offset a pose may need
    max_offset_z: 10
    # degrees of yaw searched each way
    max_yaw_deg: 15
    # yaw step of the coarse search in degrees (the refinement uses a third of it)
    yaw_step_deg: 1.5
    # coarse grid cell in metres (0 = auto: max(3, 2.5 x city point spacing)); the refinement uses half
    cell: 0
    # metres: height residuals are truncated at this in the score
    tau: 1.5
    # fraction of UAV grid cells that must land on city cells for a pose to count
    min_coverage: 0.5
  # voxel size in metres for downsampling both clouds before the first ICP (step 1)
  voxel_full: 1
  # voxel size in metres for downsampling both clouds before the second ICP (step 2)
  voxel: 0.5
  # voxel size in metres for the UAV ground used by the ground ICP, the seam field and the seam gap
  ground_voxel: 0.5
  # metres of city kept around the UAV footprint for the second ICP
  crop_buffer: 20
  # step 1: ICP on the full downsampled clouds
  icp_full:
    # ICP variant: point_to_point, point_to_plane, gicp (own) or pcl_point_to_point, pcl_point_to_plane, pcl_gicp (PCL)
    variant: "point_to_plane"
    # robust kernel on residuals (own variants): none, huber, cauchy, tukey, geman_mcclure
    kernel: "huber"
    # robust kernel scale in metres (0 = a third of the stage's correspondence distance)
    kernel_scale: 0
    # schedule of maximum correspondence distances in metres, one ICP stage each (coarse to fine)
    distances: [10, 5, 2.5, 1]
    # iterations per stage
    max_iterations: 30
    # radians; a stage ends when the rotation update is below this and the translation update below translation_epsilon
    rotation_epsilon: 0.0001
    # metres; see rotation_epsilon
    translation_epsilon: 0.0005
    # neighbours for target normals (point_to_plane) and covariances (gicp)
    neighbours: 10
    # degrees of freedom estimated (point_to_plane, gicp): all, z_tilt (z translation, roll, pitch) or z
    dof: "all"
    # source points used at most (seeded random subsample)
    max_source_points: 60000
    # source points used by every stage but the last (seeded random subsample; the last stage uses them all)
    coarse_source_points: 8000
  # step 2: ICP against the city cropped to the footprint + buffer
  icp_crop:
    # ICP variant: point_to_point, point_to_plane, gicp (own) or pcl_point_to_point, pcl_point_to_plane, pcl_gicp (PCL)
    variant: "point_to_plane"
    # robust kernel on residuals (own variants): none, huber, cauchy, tukey, geman_mcclure
    kernel: "huber"
    # robust kernel scale in metres (0 = a third of the stage's correspondence distance)
    kernel_scale: 0
    # schedule of maximum correspondence distances in metres, one ICP stage each (coarse to fine)
    distances: [3, 1.5, 0.75, 0.4]
    # iterations per stage
    max_iterations: 30
    # radians; a stage ends when the rotation update is below this and the translation update below translation_epsilon
    rotation_epsilon: 0.0001
    # metres; see rotation_epsilon
    translation_epsilon: 0.0005
    # neighbours for target normals (point_to_plane) and covariances (gicp)
    neighbours: 10
    # degrees of freedom estimated (point_to_plane, gicp): all, z_tilt (z translation, roll, pitch) or z
    dof: "all"
    # source points used at most (seeded random subsample)
    max_source_points: 60000
    # source points used by every stage but the last (seeded random subsample; the last stage uses them all)
    coarse_source_points: 8000
  # step 3: ground of both inputs
  ground:
    # ground source: classification (the inputs' ASPRS classes), filter (the classical ground filter, data/label/ground_filter.hpp), model (G of the segmentation checkpoint, terraseg-fuse --checkpoint) or auto (classification where an input has at least min_points ground points by class, else the model; the filter where no model is available)
    source: "auto"
    # classical ground filter (PMF or CSF) for source filter
    filter:
      # ground filter: csf (cloth simulation) or pmf (progressive morphological)
      method: "pmf"
      # cloth-simulation filter
      csf:
        # distance between cloth particles in metres
        cloth_resolution: 1.5
        # spring passes per step: 1 steep slopes, 2 terraced relief, 3 flat
        rigidness: 2
        # simulation time step
        time_step: 0.65
        # gravity acceleration (metres per step^2 units)
        gravity: 0.2
        # velocity damping per step
        damping: 0.01
        # points closer than this to the cloth (metres) are ground
        class_threshold: 0.7
        # maximum simulation steps
        max_iterations: 500
        # stop when no particle moves more than this in a step (metres)
        stop_displacement: 0.005
        # snap movable particles near fixed ones onto steep terrain
        slope_smoothing: true
        # height gap (metres) under which a particle is snapped
        smoothing_height: 1
      # progressive morphological filter
      pmf:
        # raster cell in metres
        cell_size: 1
        # largest opening window in metres
        max_window_size: 20
        # terrain slope (height per metre) used to grow the height threshold
        slope: 0.5
        # height threshold of the first window (metres)
        initial_distance: 0.5
        # largest height threshold (metres)
        max_distance: 3
        # window growth base
        base: 2
        # windows grow exponentially (else linearly)
        exponential: true
    # ASPRS codes taken as ground
    classes: [2]
    # an input with fewer ground points than this fails with 'no ground found'
    min_points: 30
  # step 4 border band (UAV ground vs city ground) and the seam-gap measure
  border:
    # width in metres of the border band inside the UAV footprint (ground ICP and seam gap)
    band_width: 10
    # cell size in metres of the ground-difference grid (0 = auto: max(1, 2 x city ground spacing))
    cell: 0
    # city ground points per local plane of the city ground surface
    neighbours: 12
    # farthest city ground point (xy metres) a surface height may use (0 = auto: 3 cells)
    max_radius: 0
    # city ground points per grid cell used against the UAV ground surface (seam field, the verdict's seam); a denser cell uses an even stride of that many (0 = all)
    max_points_per_cell: 32
  # step 4: ICP of UAV border-band ground against city ground (x/y translation then zeroed)
  icp_ground:
    # ICP variant: point_to_point, point_to_plane, gicp (own) or pcl_point_to_point, pcl_point_to_plane, pcl_gicp (PCL)
    variant: "point_to_plane"
    # robust kernel on residuals (own variants): none, huber, cauchy, tukey, geman_mcclure
    kernel: "tukey"
    # robust kernel scale in metres (0 = a third of the stage's correspondence distance)
    kernel_scale: 0
    # schedule of maximum correspondence distances in metres, one ICP stage each (coarse to fine)
    distances: [2, 1, 0.5]
    # iterations per stage
    max_iterations: 30
    # radians; a stage ends when the rotation update is below this and the translation update below translation_epsilon
    rotation_epsilon: 0.0001
    # metres; see rotation_epsilon
    translation_epsilon: 0.0005
    # neighbours for target normals (point_to_plane) and covariances (gicp)
    neighbours: 10
    # degrees of freedom estimated (point_to_plane, gicp): all, z_tilt (z translation, roll, pitch) or z
    dof: "z_tilt"
    # source points used at most (seeded random subsample)
    max_source_points: 60000
    # source points used by every stage but the last (seeded random subsample; the last stage uses them all)
    coarse_source_points: 8000
  # beyond the paper: non-rigid vertical seam field
  field:
    # fit and apply the non-rigid vertical field
    enabled: true
    # B-spline control-point spacing in metres (0 = auto: footprint size / 10, clamped to [4, 50])
    spacing: 0
    # weight of the thin-plate bending energy (larger = smoother field); with smoothness_select cv the smallest weight tried
    smoothness: 0.1
    # how the bending weight is chosen: cv (spatially blocked cross-validation of the ground differences over smoothness x 10^(k/2), k < cv_steps: sparse or noisy ground, which the field would only fit the noise of, gives the smoother field; ground that holds a real warp the sharper one) or fixed (smoothness as given)
    smoothness_select: "cv"
    # smoothness_select cv: number of folds (blocks of 2 x 2 control cells are dealt to the folds)
    cv_folds: 5
    # smoothness_select cv: number of bending weights tried, half a decade apart from smoothness up (3: up to 10 x smoothness; stiffer fields no longer follow the border band, where the seam is judged)
    cv_steps: 3
    # weight of ground differences in the border band relative to interior ones
    border_weight: 4
    # iteratively reweighted rounds that down-weight outliers (changes, misclassified ground)
    robust_iterations: 5
    # metres; residuals below this are never treated as outliers
    min_outlier_threshold: 0.1
    # low-order trend fitted (robustly) before the B-spline, which then carries only what is left and is held at 0 where no observation reaches: quadratic (a dome or a bend, as lens or boresight errors give; where there is no ground, e.g. water under a bridge, the field follows its curvature instead of extrapolating linearly) or none (the B-spline alone)
    trend: "quadratic"
  # non-rigid step: rounds of rigid re-registration of the field-corrected UAV against the city crop, each followed by a field refit (0 = none)
  refine_rounds: 1
  # direction of the refinement ICP: city_to_uav (the city crop's points registered onto the dense, field-corrected UAV surface, then inverted: the sparse city's coarse normals cannot bias x/y) or uav_to_city
  refine_direction: "city_to_uav"
  # non-rigid step: the tilt of the field's best-fit plane over the footprint is moved into the rigid transform (roll/pitch about the footprint centre) and the field refitted: a tilt is rigid (it also moves raised points sideways), so the field keeps only what no rigid motion explains
  tilt_to_rigid: true
  # what the non-rigid field is fitted to: city_points (per cell, the median of city ground point z minus the UAV ground surface under it: unbiased where the city is sparse) or uav_cells (per cell, the median of UAV ground z minus a plane through the nearest city ground points, the seam-gap measure)
  field_observations: "city_points"
  # when the global search is ambiguous (global_ambiguity above quality.ambiguity_ok), the ICP stages are also run from the georeferenced pose and that result is kept if it fits the city better (overlap ratio and median residual); the verdict keeps the ambiguity either way (never ok)
  ambiguous_retry: true
  # field_observations city_points: ASPRS codes of surfaces as stable as the ground (17 bridge deck) that also give field observations, city points of these classes against the UAV surface of the same classes (where both inputs are classified): the field is then measured over water under a bridge instead of extrapolated; [] = ground only
  field_stable_classes: [17]
  # the refinement ICP of the non-rigid step
  icp_refine:
    # ICP variant: point_to_point, point_to_plane, gicp (own) or pcl_point_to_point, pcl_point_to_plane, pcl_gicp (PCL)
    variant: "point_to_plane"
    # robust kernel on residuals (own variants): none, huber, cauchy, tukey, geman_mcclure
    kernel: "huber"
    # robust kernel scale in metres (0 = a third of the stage's correspondence distance)
    kernel_scale: 0
    # schedule of maximum correspondence distances in metres, one ICP stage each (coarse to fine)
    distances: [1, 0.5, 0.3]
    # iterations per stage
    max_iterations: 30
    # radians; a stage ends when the rotation update is below this and the translation update below translation_epsilon
    rotation_epsilon: 0.0001
    # metres; see rotation_epsilon
    translation_epsilon: 0.0005
    # neighbours for target normals (point_to_plane) and covariances (gicp)
    neighbours: 10
    # degrees of freedom estimated (point_to_plane, gicp): all, z_tilt (z translation, roll, pitch) or z
    dof: "all"
    # source points used at most (seeded random subsample)
    max_source_points: 60000
    # source points used by every stage but the last (seeded random subsample; the last stage uses them all)
    coarse_source_points: 8000
  # merge: city points inside the UAV footprint removed
  merge:
    # width in metres of the blend band inside the footprint edge (0 = remove every city point inside)
    blend_width: 0
    # in the blend band, a city point stays when no UAV point lies within this xy distance
    blend_radius: 1
  # quality figures and the verdict ok / suspect / failed (--strict fails on anything but ok)
  quality:
    # metres: a corrected UAV point overlaps the city when a city point lies this close (0 = auto: max(1, 2.5 x city ground spacing))
    overlap_distance: 0
    # overlap ratio (fraction of UAV points overlapping the city) at or above which the overlap is ok
    overlap_ok: 0.95
    # overlap ratio below which the fusion failed
    overlap_failed: 0.8
    # metres: median point-to-plane residual (overlapping UAV points vs the city) at or below which it is ok, plus residual_ok_per_spacing x the city point spacing
    residual_ok: 0.08
    # added to residual_ok per metre of city point spacing (the normals of a sparse city are coarser)
    residual_ok_per_spacing: 0.1
    # metres: median point-to-plane residual above which the fusion failed
    residual_failed: 0.5
    # metres: final seam p95 (per border-band cell, the median of city ground z minus the corrected UAV ground surface) at or below which the seam is ok
    seam_p95_ok: 0.3
    # metres: final seam p95 (as seam_p95_ok) above which the fusion failed
    seam_p95_failed: 0.75
    # metres: largest |dz| of the non-rigid field that is ok; above twice this the fusion failed
    field_bound: 2.5
    # ground-difference observations per control point of the non-rigid field below which the field is suspect (under-determined: the smoothness term, not the data, shapes it)
    field_support_ok: 1
    # x/y constraint (sqrt of the smallest eigenvalue of the mean horizontal normal outer product) below which x/y is poorly observed (suspect: flat ground cannot fix a horizontal offset)
    xy_constraint_ok: 0.05
    # global search ambiguity (best score / best score of a pose at least 2 cells or 3 degrees away) above which the coarse pose is suspect (repetitive or featureless terrain)
    ambiguity_ok: 0.98
# sampling of both meshes for the registration
sample:
  # target sampling density in points per square metre of mesh surface
  density: 4
  # uniform (area-weighted random) or poisson (Poisson-disk by sample elimination)
  method: "uniform"
  # poisson: candidates drawn per kept point
  poisson_oversample: 5
  # random seed (same seed, same points)
  seed: 1
  # point colour: auto (texture > vertex colour > face colour > material colour), texture, vertex, face, material, none
  color: "none"
  # store the face normal as extra dims normal_x, normal_y, normal_z
  normals: false
  # store the index of each point's face as extra dim face_index (labels back to the mesh)
  face_index: true
  # refuse to sample more points than this (guards against a wrong density or units)
  max_points: 100000000
  # glTF/GLB: rotate glTF's y-up frame to z-up (3D Tiles convention)
  gltf_y_up_to_z_up: true
  # tileset.json: refine tiles until their geometricError is <= this (metres); 0 = finest level
  tileset_max_geometric_error: 0
  # b3dm/tileset.json in ECEF: ecef keeps ECEF, enu re-expresses in the local east-north-up frame (z up)
  tileset_frame: "enu"
  # a material's texture file must exist (false: warn and use the vertex, face or material colour)
  require_textures: true
  # labelled meshes: per-face labels -> point classification (ASPRS codes)
  labels:
    # where face labels come from: none, auto, property (PLY face property), group (OBJ group, glTF mesh name), material (material name)
    source: "none"
    # property source: the face property holding the label (empty: label, then class)
    property: ""
    # raw label -> ASPRS code, entries "VALUE=CODE" (e.g. "3=6" or "building=6"); empty: property values are the codes
    map: []
    # ASPRS code of faces whose raw label the map does not name (1 = unclassified)
    unmapped: 1
# ground of the sampled meshes: csf (cloth-simulation filter on the samples) or points (--uav-points/--city-points labelled clouds)
ground_from: "csf"
# ground filter used when ground_from is csf
ground_filter:
  # ground filter: csf (cloth simulation) or pmf (progressive morphological)
  method: "pmf"
  # cloth-simulation filter
  csf:
    # distance between cloth particles in metres
    cloth_resolution: 1.5
    # spring passes per step: 1 steep slopes, 2 terraced relief, 3 flat
    rigidness: 2
    # simulation time step
    time_step: 0.65
    # gravity acceleration (metres per step^2 units)
    gravity: 0.2
    # velocity damping per step
    damping: 0.01
    # points closer than this to the cloth (metres) are ground
    class_threshold: 0.7
    # maximum simulation steps
    max_iterations: 500
    # stop when no particle moves more than this in a step (metres)
    stop_displacement: 0.005
    # snap movable particles near fixed ones onto steep terrain
    slope_smoothing: true
    # height gap (metres) under which a particle is snapped
    smoothing_height: 1
  # progressive morphological filter
  pmf:
    # raster cell in metres
    cell_size: 1
    # largest opening window in metres
    max_window_size: 20
    # terrain slope (height per metre) used to grow the height threshold
    slope: 0.5
    # height threshold of the first window (metres)
    initial_distance: 0.5
    # largest height threshold (metres)
    max_distance: 3
    # window growth base
    base: 2
    # windows grow exponentially (else linearly)
    exponential: true
