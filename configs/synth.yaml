# uav (dense, facades, detail under canopy) or aircraft (sparse, smoothed, blob crowns)
style: "uav"
# random seed; the same seed gives the same scene and points
seed: 1
# scene side in metres (square)
size_m: 200
# target number of points (0 = from the style's density)
points: 0
# uav style: top-surface points per m2
density_uav: 60
# aircraft style: top-surface points per m2
density_aircraft: 10
# smallest street spacing (metres)
block_min: 45
# largest street spacing (metres)
block_max: 85
# narrowest road (metres)
road_min: 7
# widest road (metres)
road_max: 13
# fraction of blocks that are parks/forests
park_fraction: 0.2
# fraction of blocks that are paved plazas
plaza_fraction: 0.08
# fraction of buildings that are towers
tower_fraction: 0.08
# height of the tallest towers (metres)
max_height: 45
# fraction of street sides with a row of trees
street_tree_fraction: 0.6
# amplitude of the rolling terrain (metres)
terrain_amplitude: 3
# amplitude of ridged short-wavelength (12-40 m) terrain waves: rocky, steep mountain ground (metres; 0 = none)
terrain_roughness: 0
# uav photogrammetric noise sigma (metres)
noise_uav: 0.03
# aircraft photogrammetric noise sigma (metres)
noise_aircraft: 0.1
# aircraft: radius of the top-surface smoothing (metres)
blur_aircraft: 1.2
# --mesh: grid spacing of the mesh surface (metres)
mesh_cell: 1
# --mesh: codes of the face property 'label': asprs (2 ground, 6 building, 5 tree, 64 vehicle) or sum (1 ground, 2 vegetation, 3 building, 5 vehicle)
mesh_labels: "asprs"
# --mesh: fraction of road slots (6 m x 3 m) holding a car
mesh_car_fraction: 0.3
# --mesh: darken vertex colours in the sun's shadow (roofs, ground, crowns)
mesh_shadows: true
# --mesh: fraction of steep faces (facades, under eaves and crowns) left out as holes
mesh_hole_fraction: 0.25
# world x of the scene's corner
origin_x: 770000
# world y of the scene's corner
origin_y: 6.279e+06
# world z offset
origin_z: 0
# tag the output with the EPSG:2154 (Lambert-93) CRS
lambert93: true
# streaming cell side (metres): points are generated and written per cell
gen_cell: 25
