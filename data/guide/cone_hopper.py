#!/usr/bin/env python3
"""Writes data/guide/cone-hopper.stl, the hopper of docs/GUIDE.md, in millimetres
as a CAD program would export it (the scene scales it with `scale: 0.001`).

A cone of half angle 30 degrees from the outlet (radius 20 mm at z = 0) up to
radius 50 mm, then a straight bin of radius 50 mm up to z = 120 mm; open at the
outlet and at the top. 24 segments around, each quad two triangles: 96 triangles,
binary STL.

Usage: python3 data/guide/cone_hopper.py   (from the repository root)
"""
import math
import struct

N = 24
R_OUT, R_BIN = 20.0, 50.0
H_CONE = (R_BIN - R_OUT) / math.tan(math.radians(30.0))  # 52.0 mm
H_TOP = 120.0
STL = "data/guide/cone-hopper.stl"


def ring(radius, z):
    return [(radius * math.cos(2 * math.pi * k / N), radius * math.sin(2 * math.pi * k / N), z)
            for k in range(N)]


rings = [ring(R_OUT, 0.0), ring(R_BIN, H_CONE), ring(R_BIN, H_TOP)]
triangles = []
for lo, hi in zip(rings, rings[1:]):
    for k in range(N):
        a, b = lo[k], lo[(k + 1) % N]
        c, d = hi[(k + 1) % N], hi[k]
        triangles += [(a, b, c), (a, c, d)]


def normal(p, q, r):
    u = [q[i] - p[i] for i in range(3)]
    v = [r[i] - p[i] for i in range(3)]
    n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    s = math.sqrt(sum(c * c for c in n))
    return [c / s for c in n]


with open(STL, "wb") as f:
    f.write(b"cone hopper, mm, data/guide/cone_hopper.py".ljust(80, b" "))
    f.write(struct.pack("<I", len(triangles)))
    for t in triangles:
        f.write(struct.pack("<3f", *normal(*t)))
        for p in t:
            f.write(struct.pack("<3f", *p))
        f.write(struct.pack("<H", 0))
print(f"{STL}: {len(triangles)} triangles, cone {H_CONE:.1f} mm tall")
