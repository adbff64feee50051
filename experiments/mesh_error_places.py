#!/usr/bin/env python3
"""Where the wrong points of a segmented mesh sample are (issue 17).

Usage: experiments/mesh_error_places.py TRUTH.las PRED.las [OTHER_TRUTH.las]

TRUTH is a terraseg-mesh-sample output (classification = the face labels, extra bytes normal_x/y/z
and face_index, LAS point format 6 or 7), PRED the terraseg-infer output of it (same points, same
order). Prints the wrong points by face steepness (|normal_z| < 0.3 "steep", < 0.9 "sloped", else
"flat") and by height above the truth's ground (median of the lowest ground z per 2 m cell near the
point), as truth>predicted counts over ground (g), building (b) and tree (t). With OTHER_TRUTH (the
same sample under other face labels: same mesh geometry, same seed) also counts the points whose
truth differs between the two. Standard library only (no numpy / laspy on the build machine).
"""
import collections
import struct
import sys

CLASSES = {2: "g", 6: "b", 3: "t", 4: "t", 5: "t"}


def read_las(path):
    """(x, y, z, classification, normal_z or None) per point of a LAS 1.2-1.4 file."""
    b = open(path, "rb").read()
    if b[:4] != b"LASF":
        sys.exit(f"{path}: not a LAS file")
    off = struct.unpack_from("<I", b, 96)[0]
    fmt, rl = b[104] & 0x3F, struct.unpack_from("<H", b, 105)[0]
    n = struct.unpack_from("<I", b, 107)[0] or struct.unpack_from("<Q", b, 247)[0]
    sx, sy, sz = struct.unpack_from("<3d", b, 131)
    ox, oy, oz = struct.unpack_from("<3d", b, 155)
    base = {6: 30, 7: 36}.get(fmt)
    if base is None:
        sys.exit(f"{path}: point format {fmt}, expected 6 or 7 (terraseg-mesh-sample output)")
    has_normal = rl >= base + 12  # extra bytes: normal_x, normal_y, normal_z (float), face_index
    pts = []
    for i in range(n):
        o = off + i * rl
        X, Y, Z = struct.unpack_from("<3i", b, o)
        nz = struct.unpack_from("<f", b, o + base + 8)[0] if has_normal else None
        pts.append((X * sx + ox, Y * sy + oy, Z * sz + oz, b[o + 16], nz))
    return pts


def ground_height(truth, cell=2.0):
    """Function (x, y) -> the truth ground's height near (x, y): median of the nearest ring of cells."""
    x0, y0 = min(p[0] for p in truth), min(p[1] for p in truth)
    low = {}
    for x, y, z, c, _ in truth:
        if c == 2:
            k = (int((x - x0) // cell), int((y - y0) // cell))
            low[k] = min(low.get(k, 1e9), z)
    cache = {}

    def at(x, y):
        i, j = int((x - x0) // cell), int((y - y0) // cell)
        if (i, j) not in cache:
            cache[(i, j)] = 0.0
            for r in range(30):
                ring = [low[(a, b)] for a in range(i - r, i + r + 1) for b in range(j - r, j + r + 1)
                        if (a, b) in low and max(abs(a - i), abs(b - j)) == r]
                if ring:
                    cache[(i, j)] = sorted(ring)[len(ring) // 2]
                    break
        return cache[(i, j)]
    return at


def bin_of(h, nz):
    steep = "?" if nz is None else ("steep" if abs(nz) < 0.3 else "sloped" if abs(nz) < 0.9 else "flat")
    edges = [(-0.5, "<-0.5"), (0.5, "-0.5..0.5"), (1.5, "0.5..1.5"), (3, "1.5..3"), (6, "3..6"), (10, "6..10")]
    height = next((name for top, name in edges if h < top), ">10")
    return steep, height


def main():
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__.strip().splitlines()[2])
    truth, pred = read_las(sys.argv[1]), read_las(sys.argv[2])
    if len(truth) != len(pred):
        sys.exit(f"{sys.argv[2]}: {len(pred)} points, {sys.argv[1]} has {len(truth)}")
    hag = ground_height(truth)
    tabs = {"steepness": collections.Counter(), "height above ground (m)": collections.Counter()}
    for (x, y, z, c, nz), q in zip(truth, pred):
        if c not in CLASSES:
            continue
        steep, height = bin_of(z - hag(x, y), nz)
        for key, val in (("steepness", steep), ("height above ground (m)", height)):
            tabs[key][(val, CLASSES[c], CLASSES.get(q[3], "u"))] += 1
    total = sum(tabs["steepness"].values())
    wrong = sum(n for (_, t, p), n in tabs["steepness"].items() if t != p)
    print(f"{sys.argv[1]} vs {sys.argv[2]}: {total} scored points, {wrong} wrong")
    for key, tab in tabs.items():
        print(f"by {key}:")
        for v in sorted({v for v, _, _ in tab}):
            n = sum(k for (vv, _, _), k in tab.items() if vv == v)
            w = sum(k for (vv, t, p), k in tab.items() if vv == v and t != p)
            per = " ".join(f"{t}:{sum(k for (vv, tt, _), k in tab.items() if vv == v and tt == t)}" for t in "gbt")
            det = " ".join(f"{t}>{p} {k}" for (vv, t, p), k in sorted(tab.items()) if vv == v and t != p and k >= 200)
            print(f"  {v:10s} points {n:7d} [{per}]  wrong {w:6d} ({w / n:.3f})  {det}")
    if len(sys.argv) == 4:
        other = read_las(sys.argv[3])
        if len(other) != len(truth):
            sys.exit(f"{sys.argv[3]}: {len(other)} points, {sys.argv[1]} has {len(truth)}")
        moved = collections.Counter((a[3], b[3]) for a, b in zip(other, truth) if a[3] != b[3])
        print(f"truth differs from {sys.argv[3]} on {sum(moved.values())} of {len(truth)} points "
              f"(codes other>this: {', '.join(f'{a}>{b} {n}' for (a, b), n in moved.most_common())})")


if __name__ == "__main__":
    main()
