# Scoring units of the shared real data and their files (relative to ../shared/data/real), one table for
# every experiment that scores by region (cross_region.sh, building_refine.sh). Sourced, not run.
declare -A UNIT=(
  [montpellier]="montpellier/77050_627755.las montpellier/77050_627760.las montpellier/77055_627755.las montpellier/77055_627760.las montpellier/77060_627755.las montpellier/77060_627760.las"
  [montpellier5]="montpellier/77050_627755.las montpellier/77050_627760.las montpellier/77055_627755.las montpellier/77060_627755.las montpellier/77060_627760.las"
  [isprs]="isprs/samp11.las isprs/samp12.las"
  [fr_bat]="montpellier_dense/mnx_bat.las"
  [fr_centre]="montpellier_dense/mnx_crop_1.las montpellier_dense/mnx_crop_2.las"
  [fr_bridge]="montpellier_dense/mnx_bridge.las"
  [toronto]="toronto/ttp_2015.las"
  [stbarth]="stbarth/stbarth_100m.las"
  [delft]="delft/ahn3_delft_2.las"
  [rgb_sample_c]="rgb/sample_c.las"
  [rgb_autzen]="rgb/autzen_trim.las"
  [rgb_lidarprod]="rgb/lidarprod_870000_6618000.las"
  [sparse]="sparse/semis_2021_0382_6565.las"
  [savoie]="regions/savoie_semis_2022_0906_6665.las"
  [corsica]="regions/corsica_1216477_6051706.las"
  [pyrenees]="regions/pyrenees_698000_6259242.las"
  [mississippi]="regions/mississippi_mvk_thin_usft.las"
  [warsaw]="regions/warsaw_small.las"
)
