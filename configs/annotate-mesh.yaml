# terraseg-annotate on coloured photogrammetric meshes (sampled to points; issue 17): a partial
# config over the defaults of configs/annotate.yaml (terraseg-annotate --config configs/annotate-mesh.yaml).
# Only the colour rule of step 2 changes. Blue < 60 removes red-tile and shadowed roofs (blue 30-75)
# and keeps crowns whose texture is blurred with shadow and ground (blue 50-85); the excess green
# vegetation index (2G-R-B)/(R+G+B) separates them, also in shadow, which scales all channels.
# The verticality, roughness, neighbour-count and component thresholds stay the published ones.
blue:
  rule: "excess_green"
  min_excess_green: 0.1
