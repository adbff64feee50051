#!/usr/bin/env bash
# Installs every Debian 12 package terraseg needs. Idempotent: does nothing
# when all are present. Needs root (or sudo).
set -euo pipefail
PKGS=(
  build-essential cmake pkg-config ccache git python3 time bc
  libtorch-dev libeigen3-dev libpcl-dev libhdf5-dev hdf5-tools libyaml-cpp-dev
  # OpenBLAS (OpenMP build) as the system libblas.so.3 that Debian's LibTorch calls:
  # the reference BLAS's sgemm was 23% of inference time (experiments/RESULTS.md, "Speed")
  libopenblas0-openmp
  libgtest-dev libgmock-dev libproj-dev proj-data libassimp-dev libtinygltf-dev libdraco-dev
  libnanoflann-dev libcli11-dev libpng-dev zlib1g-dev nlohmann-json3-dev libgloo-dev
  slurm-wlm munge
  clang-14 libclang-rt-14-dev
  python3-numpy python3-scipy python3-sklearn
)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PKGS[@]} packages present" >&2
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "setup: installing ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "setup: done" >&2
