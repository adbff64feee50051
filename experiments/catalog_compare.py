#!/usr/bin/env python3
"""Compares the classification of the points of catalog outputs with the same
points in a whole-file output (points matched by their raw LAS record minus
the classification bytes, so duplicates must agree as a multiset).
usage: catalog_compare.py WHOLE.las PART.las... ; prints agreement and the
disagreeing points' distance to the nearest file border (x/y of the parts)."""
import struct, sys
from collections import Counter, defaultdict

def read(path):
    b = open(path, 'rb').read()
    hs, off = struct.unpack('<HI', b[94:100])
    fmt, rl = b[104] & 0x3f, struct.unpack('<H', b[105:107])[0]
    n = struct.unpack('<I', b[107:111])[0]
    if n == 0 and len(b) >= 255:
        n = struct.unpack('<Q', b[247:255])[0]
    sc = struct.unpack('<3d', b[131:155]); of = struct.unpack('<3d', b[155:179])
    cb = 16 if fmt >= 6 else 15
    pts = []
    for i in range(n):
        r = b[off + i * rl: off + (i + 1) * rl]
        key = r[:cb] + r[cb + 1:]
        cls = r[cb] if fmt >= 6 else r[cb] & 31
        x, y = struct.unpack('<ii', r[:8])
        pts.append((key, cls, x * sc[0] + of[0], y * sc[1] + of[1]))
    return pts

whole = defaultdict(list)
for key, cls, x, y in read(sys.argv[1]):
    whole[key].append(cls)
parts = [read(p) for p in sys.argv[2:]]
bounds = [(min(p[2] for p in q), max(p[2] for p in q), min(p[3] for p in q), max(p[3] for p in q)) for q in parts]
total = same = unmatched = 0
dists = []
for q, (x0, x1, y0, y1) in zip(parts, bounds):
    for key, cls, x, y in q:
        total += 1
        w = whole.get(key)
        if not w:
            unmatched += 1
            continue
        if cls in w:
            same += 1
        else:
            dists.append(min(x - x0, x1 - x, y - y0, y1 - y))
print(f"points {total}, same label {same} ({100.0 * same / total:.4f}%), different {total - same - unmatched}, "
      f"unmatched {unmatched}")
if dists:
    dists.sort()
    print(f"distance of the differing points to their file's border (m): min {dists[0]:.2f} "
          f"median {dists[len(dists) // 2]:.2f} max {dists[-1]:.2f}")
