#!/usr/bin/env python3
"""Code lines (non-blank, not comment-only) of each library target, and its
share of all library code. A target's sources are its folder's .cpp/.hpp
files (a flat data/ is one terraseg_data), without the binaries' mains (*/cli/*_main.cpp); data/cli's helpers are
terraseg_cli, data/geom/raster.* terraseg_raster, data/tiles/voxel.* terraseg_voxel,
infer/manifest.* terraseg_manifest.
Usage: scripts/library_sizes.py [--max-share PCT] [ROOT]  (exit 1 above PCT)
"""
import os
import re
import sys

LIB_DIRS = ["data", "model", "train", "infer", "fusion"]


def target_of(rel):
    parts = rel.split("/")
    name = parts[-1]
    if name.endswith("_main.cpp"):
        return None
    if parts[0] == "data":
        if len(parts) == 2:  # the flat data/ of before the split: one terraseg_data
            return "terraseg_data"
        if rel.startswith("data/geom/raster."):
            return "terraseg_raster"
        if rel.startswith("data/tiles/voxel."):
            return "terraseg_voxel"
        return "terraseg_" + parts[1]
    if rel.startswith("infer/manifest."):
        return "terraseg_manifest"
    return "terraseg_" + parts[0]


def code_lines(path):
    text = open(path, encoding="utf-8", errors="replace").read()
    text = re.sub(r"/\*.*?\*/", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
    n = 0
    for line in text.splitlines():
        s = line.strip()
        if s and not s.startswith("//"):
            n += 1
    return n


def main():
    args = sys.argv[1:]
    max_share = None
    if args[:1] == ["--max-share"]:
        max_share = float(args[1])
        args = args[2:]
    root = args[0] if args else os.path.join(os.path.dirname(__file__), "..")
    sizes = {}
    for d in LIB_DIRS:
        for dp, _, files in os.walk(os.path.join(root, d)):
            for f in files:
                if f.endswith((".cpp", ".hpp")):
                    rel = os.path.relpath(os.path.join(dp, f), root).replace(os.sep, "/")
                    t = target_of(rel)
                    if t:
                        sizes[t] = sizes.get(t, 0) + code_lines(os.path.join(dp, f))
    total = sum(sizes.values())
    print(f"| library target | code lines | share |\n|---|---|---|")
    for t, n in sorted(sizes.items(), key=lambda kv: -kv[1]):
        print(f"| {t} | {n} | {100.0 * n / total:.1f} % |")
    print(f"| all libraries | {total} | 100 % |")
    if max_share is not None:
        worst = max(sizes.values()) * 100.0 / total
        return 1 if worst > max_share else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
