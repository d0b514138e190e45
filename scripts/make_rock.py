#!/usr/bin/env python3
"""Writes recipes/models/rock.obj: a CC0 procedural boulder (subdivided icosahedron with
seeded value-noise displacement, flattened base) used as the default external ground-cover
model, since the reference's Rock1.obj cannot be redistributed. Deterministic: rerunning
gives the same file."""
import math
import random
import sys

def icosphere(levels):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
         (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    v = [tuple(c / math.sqrt(sum(x * x for x in p)) for c in p) for p in v]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(levels):
        mid = {}
        def m(a, b):
            k = (min(a, b), max(a, b))
            if k not in mid:
                p = [(v[a][i] + v[b][i]) / 2 for i in range(3)]
                n = math.sqrt(sum(x * x for x in p))
                v.append(tuple(x / n for x in p))
                mid[k] = len(v) - 1
            return mid[k]
        nf = []
        for a, b, c in f:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    return v, f

def main(out):
    rng = random.Random(1234)
    bumps = [(tuple(rng.uniform(-1, 1) for _ in range(3)), rng.uniform(0.05, 0.18)) for _ in range(24)]
    v, f = icosphere(3)
    pos = []
    for p in v:
        r = 1.0
        for d, a in bumps:
            n = math.sqrt(sum(x * x for x in d))
            dot = sum(p[i] * d[i] / n for i in range(3))
            r += a * max(dot, 0) ** 6 - a * 0.15
        x, y, z = (p[0] * r * 1.2, p[1] * r * 0.75, p[2] * r)
        y = max(y, -0.2)  # flat base sitting on the ground
        pos.append((x, y + 0.2, z))
    # smooth vertex normals
    nrm = [[0.0, 0.0, 0.0] for _ in pos]
    for a, b, c in f:
        e1 = [pos[b][i] - pos[a][i] for i in range(3)]
        e2 = [pos[c][i] - pos[a][i] for i in range(3)]
        n = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
        for k in (a, b, c):
            for i in range(3):
                nrm[k][i] += n[i]
    with open(out, "w") as o:
        o.write("# Sylva procedural boulder (scripts/make_rock.py), CC0. Units: metres, y up.\n")
        o.write("mtllib rock.mtl\no rock\n")
        for p in pos:
            o.write("v %.5f %.5f %.5f\n" % p)
        for p in v:  # spherical UVs from the undeformed direction
            u = 0.5 + math.atan2(p[2], p[0]) / (2 * math.pi)
            w = 0.5 + math.asin(max(-1, min(1, p[1]))) / math.pi
            o.write("vt %.5f %.5f\n" % (u, w))
        for n in nrm:
            l = math.sqrt(sum(x * x for x in n)) or 1
            o.write("vn %.5f %.5f %.5f\n" % tuple(x / l for x in n))
        o.write("usemtl rock\n")
        for a, b, c in f:
            o.write("f %d/%d/%d %d/%d/%d %d/%d/%d\n" % (a + 1, a + 1, a + 1, b + 1, b + 1, b + 1, c + 1, c + 1, c + 1))
    with open(out.replace(".obj", ".mtl"), "w") as m:
        m.write("# Sylva procedural boulder material, CC0\nnewmtl rock\nKd 0.45 0.43 0.40\nNs 10\n")

main(sys.argv[1] if len(sys.argv) > 1 else "recipes/models/rock.obj")
