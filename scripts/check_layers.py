#!/usr/bin/env python3
"""Fails (exit 1) on an #include that crosses the layers of docs/ARCHITECTURE.md.

Every library source file (data/ model/ train/ infer/ fusion/, not the
binaries' mains in */cli/) belongs to a layer; it may include its own layer's
headers, the terraseg headers listed for it in ALLOWED, the C++/POSIX
standard headers and the third-party headers listed in THIRD_PARTY. The mains
may include the headers of their own layer, everything their layer may, and
data/cli (the CLI helpers) and data/mesh/mesh_sample.hpp (enable_mesh_inputs);
the data binaries' mains (data/cli/*_main.cpp) may include any data/ header.
Usage: scripts/check_layers.py [ROOT]   (prints each violation as file:line)
"""
import os
import re
import sys

# layer -> terraseg header prefixes it may include (besides its own folder)
CORE = ["data/core/"]
IO = CORE + ["data/io/"]
RASTER = ["data/geom/raster.hpp"]
GEOM = IO + ["data/geom/"]
VOXEL = CORE + RASTER + ["data/tiles/voxel.hpp"]
ALLOWED = {
    "data/raster": [],
    "data/core": [],
    "data/io": CORE,
    "data/geom": IO + RASTER,
    "data/label": GEOM,
    "data/tiles": IO + RASTER,
    "data/mesh": GEOM,
    "data/synth": GEOM + ["data/mesh/"],  # synthetic scenes also as labelled meshes
    "data/cli": IO,
    "model": VOXEL,
    "train": GEOM + ["data/label/", "data/tiles/", "model/"],
    # ground hybrid; building refinement (features, neighbours)
    "infer": IO + VOXEL + ["model/", "data/label/ground_filter.hpp", "data/geom/features.hpp", "data/geom/neighbors.hpp"],
    "fusion": GEOM + ["data/label/", "data/mesh/"],
}
# layer -> third-party header prefixes it may include
TORCH = ["torch/", "ATen/", "c10/"]
THIRD_PARTY = {
    "data/raster": [],
    "data/core": ["Eigen/", "yaml-cpp/", "nlohmann/", "malloc.h"],  # malloc.h: glibc mallopt (data/core/allocator)
    "data/io": ["Eigen/", "omp.h"],
    "data/geom": ["Eigen/", "nanoflann.hpp", "omp.h"],
    "data/label": ["Eigen/", "omp.h"],
    "data/tiles": ["Eigen/", "H5Cpp.h", "hdf5.h", "omp.h"],
    "data/mesh": ["Eigen/", "assimp/", "tiny_gltf.h", "draco/", "png.h", "yaml-cpp/", "omp.h", "nlohmann/"],
    "data/synth": ["Eigen/", "png.h", "zlib.h"],
    "data/cli": ["Eigen/", "CLI/"],
    "model": ["Eigen/", "yaml-cpp/", "terraseg_git_revision.hpp"] + TORCH,
    "train": ["Eigen/", "yaml-cpp/", "png.h", "omp.h"] + TORCH,
    "infer": ["Eigen/", "omp.h", "nlohmann/"] + TORCH,
    "fusion": ["Eigen/", "pcl/", "proj.h", "proj_experimental.h", "png.h", "yaml-cpp/", "nanoflann.hpp", "omp.h", "nlohmann/"],
}
MAIN_EXTRA = ["data/cli/", "data/mesh/mesh_sample.hpp"]
MAIN_THIRD_PARTY = ["CLI/"]
LIB_DIRS = ["data", "model", "train", "infer", "fusion"]
INCLUDE = re.compile(r'^\s*#\s*include\s*([<"])([^>"]+)[>"]')


def layer_of(rel):
    if rel.startswith("data/geom/raster."):
        return "data/raster"
    parts = rel.split("/")
    if parts[0] == "data":
        return "data/" + parts[1]
    return parts[0]


def standard(h):
    """C++ / C / POSIX standard headers: no '/', or sys/..., no extension or .h of libc."""
    return "/" not in h and "." not in h or h.startswith("sys/") or h in {
        "unistd.h", "glob.h", "fcntl.h", "spawn.h", "errno.h", "dirent.h", "signal.h", "time.h", "stdio.h", "stdlib.h", "string.h"}


def check(root):
    bad = []
    for d in LIB_DIRS:
        for dp, _, files in os.walk(os.path.join(root, d)):
            for f in sorted(files):
                if not f.endswith((".cpp", ".hpp", ".h")):
                    continue
                path = os.path.join(dp, f)
                rel = os.path.relpath(path, root).replace(os.sep, "/")
                layer = layer_of(rel)
                if layer not in ALLOWED:
                    bad.append(f"{rel}: folder has no layer in scripts/check_layers.py")
                    continue
                is_main = "/cli/" in rel or f.endswith("_main.cpp")
                own = "data/geom/" if layer == "data/raster" else layer + "/"
                ok = [own] + ALLOWED[layer] + (MAIN_EXTRA if is_main else [])
                ok_tp = THIRD_PARTY[layer] + (MAIN_THIRD_PARTY if is_main else [])
                if layer == "data/raster":
                    ok = ["data/geom/raster.hpp"]
                if layer == "data/cli" and is_main:  # the data binaries: one per data concern
                    ok, ok_tp = ["data/"], ok_tp + ["nlohmann/"]
                for n, line in enumerate(open(path, encoding="utf-8", errors="replace"), 1):
                    m = INCLUDE.match(line)
                    if not m:
                        continue
                    h = m.group(2)
                    if h.startswith(tuple(p.rstrip("/") + "/" for p in [l for l in LIB_DIRS])) or h.startswith("data/"):
                        if not any(h == p or (p.endswith("/") and h.startswith(p)) for p in ok):
                            bad.append(f"{rel}:{n}: layer {layer} may not include \"{h}\"")
                    elif m.group(1) == '"' and "/" not in h and os.path.exists(os.path.join(dp, h)):
                        continue  # a header beside the file
                    elif not standard(h) and not any(h == p or h.startswith(p) for p in ok_tp):
                        bad.append(f"{rel}:{n}: layer {layer} may not include <{h}>")
    return bad


if __name__ == "__main__":
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..")
    problems = check(root)
    for p in problems:
        print(p)
    print(f"check_layers: {len(problems)} forbidden include(s)")
    sys.exit(1 if problems else 0)
