#!/usr/bin/env bash
# Which heavy libraries each binary and the fusion library link:
#   experiments/link_check.sh [BUILD_DIR]
# One line per build/bin/terraseg-* binary: LibTorch, assimp, draco, HDF5, PCL
# present (yes) or not (-) in its ldd; then the fusion library target's link
# libraries from CMake's link file of terraseg-fuse-mesh, a binary of the fusion library that runs no
# model (torch must not appear; terraseg-fuse links the infer library too, for ground.source model).
set -euo pipefail
B=${1:-build}
printf '%-34s %-6s %-6s %-6s %-6s %-6s\n' binary torch assimp draco hdf5 pcl
for f in "$B"/bin/terraseg-*; do
  l=$(ldd "$f")
  has() { grep -q "$1" <<< "$l" && echo yes || echo -; }
  printf '%-34s %-6s %-6s %-6s %-6s %-6s\n' "$(basename "$f")" "$(has libtorch)" "$(has libassimp)" \
    "$(has libdraco)" "$(has libhdf5)" "$(has libpcl_)"
done
echo "fusion library target (terraseg_fusion) link interface, from terraseg-fuse-mesh's generated link file:"
grep -o 'lib[a-z_0-9]*\.\(so\|a\)' "$B/fusion/CMakeFiles/terraseg-fuse-mesh.dir/link.txt" | sort -u | grep -E 'torch|c10|terraseg' | tr '\n' ' '; echo
