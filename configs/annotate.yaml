# step 1: ground
ground:
  # where ground comes from: classification (input codes in classes.ground) or filter
  source: "filter"
  # classical ground filter (used when source = filter)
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
  # input codes left out of every step and kept as they are (noise)
  exclude_codes: [7, 18]
# step 2: remove dark-blue points (water, shadow, vegetation)
blue:
  # run the blue step (it is skipped anyway when RGB is absent or all zero)
  enabled: true
  # blue: remove blue < min_blue (published); excess_green: remove (2G-R-B)/(R+G+B) > min_excess_green (vegetation index, not fooled by red roofs or shadow; configs/annotate-mesh.yaml)
  rule: "blue"
  # non-ground points with blue below this (8-bit scale) are removed (rule blue)
  min_blue: 60
  # non-ground points with excess green above this are removed (rule excess_green)
  min_excess_green: 0.1
# step 3: remove vertical and rough points
shape:
  # neighbourhood of the verticality and roughness features
  features:
    # neighbourhood radius in metres (ignored when knn > 0)
    radius: 1
    # use the k nearest neighbours instead of a radius when > 0
    knn: 0
    # neighbourhood is a vertical cylinder (distances in xy) instead of a sphere
    xy_neighbourhood: false
    # fewer neighbours (self included) -> features invalid
    min_neighbors: 3
    # neighbour search backend: auto, kdtree or voxel_hash
    search: "auto"
    # OpenMP threads (0 = all)
    threads: 0
  # points with verticality above this are removed
  max_verticality: 0.5
  # points with roughness (distance to plane / radius) above this are removed
  max_roughness: 0.3
# step 4: remove points with few neighbours
density:
  # neighbour-count radius in metres (3D)
  radius: 3
  # points with fewer other points within the radius are removed
  min_neighbors: 60
  # scale min_neighbors by measured density / reference_density (the published Boston data needed 20)
  scale_with_density: false
  # density (points per m^2) for which min_neighbors holds; an assumption, not a published figure
  reference_density: 10
  # cell size (metres) of the density measurement: points / area of occupied cells
  cell: 5
# step 5: remove small Euclidean components; the rest are roofs
components:
  # two points are connected when their 3D distance is at most this (metres)
  distance: 1
  # components with fewer points are removed
  min_points: 100
  # scale min_points like the density step's threshold (not in the published workflow)
  scale_with_density: false
# step 6: points under a roof point become building
grow:
  # xy radius (metres) around each roof point
  radius: 3
  # a point is below a roof point when z < roof z - z_tolerance (metres)
  z_tolerance: 0
# ASPRS codes read (ground source) and written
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
# neighbour search backend: auto, kdtree or voxel_hash
search: "auto"
# OpenMP threads (0 = all)
threads: 0
