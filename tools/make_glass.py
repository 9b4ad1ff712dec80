#!/usr/bin/env python3
"""Writes the meshes of scenes/milk-glass.toml: a tumbler and the milk it holds, as binary PLY
files with vertex normals, each a closed surface of revolution about +Y wound outward.

    python3 tools/make_glass.py [OUT_DIR]        (default: scenes/meshes)

Plain Python (no packages). Units are centimetres, the tumbler standing on y = 0:

- tumbler.ply: the glass itself, a solid shell. Outer radius 3.6, height 10; walls 0.25 thick,
  a rounded lip (a half circle joining the outer and inner walls), a bottom 0.8 thick with
  rounded corners outside (radius 0.3) and inside (radius 0.5).
- milk.ply: the milk filling the tumbler to y = 7, 0.01 smaller than the cavity everywhere (a
  thin layer of air between milk and glass, so that no two surfaces coincide), with a flat top
  whose edge is sharp.

Each profile is a chain of smooth runs in the (r, y) half plane, from the axis round to the
axis; a run's vertices get normals averaged over its segments and runs meet at sharp corners
(duplicate positions, split normals). Revolving a profile of P vertices into SEGMENTS steps
gives quads, and triangle fans where it meets the axis. Deterministic: the same bytes on every
run.
"""

import math
import os
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

SEGMENTS = 160  # steps around the axis
ARC_STEPS = 8  # segments per quarter circle of a rounded corner

R_OUT = 3.6  # outer radius
HEIGHT = 10.0
WALL = 0.25
BOTTOM = 0.8  # thickness of the base
R_FOOT = 0.3  # rounding of the outer bottom edge
R_INNER_CORNER = 0.5  # rounding of the inside bottom edge
GAP = 0.01  # air between milk and glass
MILK_LEVEL = 7.0


def arc(cx, cy, radius, a0, a1, steps):
    """Points of a circular arc about (cx, cy), angles a0 → a1 in degrees (both ends)."""
    return [
        (cx + radius * math.cos(math.radians(a0 + (a1 - a0) * i / steps)),
         cy + radius * math.sin(math.radians(a0 + (a1 - a0) * i / steps)))
        for i in range(steps + 1)
    ]


def dedup(points):
    out = []
    for p in points:
        if not out or math.dist(out[-1], p) > 1e-9:
            out.append(p)
    return out


def tumbler_profile():
    """The glass: one smooth run from the outer bottom centre, round the foot, up the outside,
    over the lip, down the inside, round the inner corner, to the inner bottom centre."""
    r_in = R_OUT - WALL
    run = [(0.0, 0.0)]
    run += arc(R_OUT - R_FOOT, R_FOOT, R_FOOT, -90.0, 0.0, ARC_STEPS)
    # The outer wall, in a few pieces so that its normals stay horizontal up to the lip.
    run += [(R_OUT, y) for y in (HEIGHT * 0.5, HEIGHT - WALL / 2)]
    run += arc(R_OUT - WALL / 2, HEIGHT - WALL / 2, WALL / 2, 0.0, 180.0, 2 * ARC_STEPS)
    run += [(r_in, HEIGHT * 0.5)]
    run += [(r_in, BOTTOM + R_INNER_CORNER)]
    run += arc(r_in - R_INNER_CORNER, BOTTOM + R_INNER_CORNER, R_INNER_CORNER, 0.0, -90.0, ARC_STEPS)
    run += [(0.0, BOTTOM)]
    return [dedup(run)]


def milk_profile():
    """The milk: a smooth run from the bottom centre round the corner and up the side, then a
    sharp edge and the flat top back to the axis."""
    r_in = R_OUT - WALL - GAP
    corner = R_INNER_CORNER - GAP
    bottom = BOTTOM + GAP
    side = [(0.0, bottom)]
    side += arc(r_in - corner, bottom + corner, corner, -90.0, 0.0, ARC_STEPS)
    side += [(r_in, MILK_LEVEL)]
    top = [(r_in, MILK_LEVEL), (r_in / 2, MILK_LEVEL), (0.0, MILK_LEVEL)]
    return [dedup(side), top]


def run_normals(run):
    """Per-vertex outward normals of a run in the profile plane, averaged over its segments.

    The profiles go counter-clockwise round the solid in the (r, y) plane, so the outward
    normal of a segment (dr, dy) is (dy, -dr).
    """
    seg = []
    for (r0, y0), (r1, y1) in zip(run, run[1:]):
        dr, dy = r1 - r0, y1 - y0
        n = math.hypot(dr, dy)
        seg.append((dy / n, -dr / n))
    normals = []
    for i in range(len(run)):
        a = seg[i - 1] if i > 0 else seg[0]
        b = seg[i] if i < len(seg) else seg[-1]
        nr, ny = a[0] + b[0], a[1] + b[1]
        n = math.hypot(nr, ny)
        normals.append((nr / n, ny / n))
    return normals


def revolve(profile):
    """Vertices (position, normal) and triangles of the profile's runs revolved about +Y."""
    vertices, triangles = [], []
    for run in profile:
        normals = run_normals(run)
        rings = []
        for (r, y), (nr, ny) in zip(run, normals):
            if r == 0.0:
                rings.append([len(vertices)])
                vertices.append(((0.0, y, 0.0), (0.0, math.copysign(1.0, ny), 0.0)))
                continue
            ring = []
            for k in range(SEGMENTS):
                phi = 2.0 * math.pi * k / SEGMENTS
                c, s = math.cos(phi), math.sin(phi)
                ring.append(len(vertices))
                vertices.append(((r * c, y, -r * s), (nr * c, ny, -nr * s)))
            rings.append(ring)
        for a, b in zip(rings, rings[1:]):
            for k in range(SEGMENTS):
                k1 = (k + 1) % SEGMENTS
                if len(a) == 1:
                    triangles.append((a[0], b[k1], b[k]))
                elif len(b) == 1:
                    triangles.append((a[k], a[k1], b[0]))
                else:
                    triangles.append((a[k], b[k1], b[k]))
                    triangles.append((a[k], a[k1], b[k1]))
    return vertices, triangles


def signed_volume(vertices, triangles):
    total = 0.0
    for i, j, k in triangles:
        (ax, ay, az), (bx, by, bz), (cx, cy, cz) = (vertices[i][0], vertices[j][0], vertices[k][0])
        total += ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
    return total / 6.0


def write_ply(path, vertices, triangles):
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        "comment written by tools/make_glass.py\n"
        f"element vertex {len(vertices)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property float nx\nproperty float ny\nproperty float nz\n"
        f"element face {len(triangles)}\n"
        "property list uchar uint vertex_indices\nend_header\n"
    )
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        for p, n in vertices:
            f.write(struct.pack("<6f", *p, *n))
        for t in triangles:
            f.write(struct.pack("<B3I", 3, *t))


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "scenes", "meshes")
    os.makedirs(out, exist_ok=True)
    for name, profile in (("tumbler", tumbler_profile()), ("milk", milk_profile())):
        vertices, triangles = revolve(profile)
        volume = signed_volume(vertices, triangles)
        if volume <= 0.0:
            sys.exit(f"{name}: wound inward (signed volume {volume})")
        path = os.path.join(out, f"{name}.ply")
        write_ply(path, vertices, triangles)
        print(f"{path}: {len(vertices)} vertices, {len(triangles)} triangles, volume {volume:.3f} cm³")


if __name__ == "__main__":
    main()
