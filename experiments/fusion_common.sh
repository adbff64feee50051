# Sourced by the fusion benchmark scripts (fusion_bench.sh, fusion_speed.sh), from the repository root:
# the shared data folder, the OpenMP settings (OMP_WAIT_POLICY=passive: on a shared, oversubscribed
# machine libgomp's spinning threads otherwise cost more than they gain) and the 6 Montpellier tiles.
R=../shared/data/real
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
M=$R/montpellier
MTP=($M/77050_627755.las $M/77050_627760.las $M/77055_627755.las $M/77055_627760.las $M/77060_627755.las $M/77060_627760.las)
