#!/usr/bin/python3
"""Writes the small .vdb files Kiri's OpenVDB reader is tested on, and what OpenVDB says is in them.

    /usr/bin/python3 tools/make_vdb_fixtures.py OUT_DIR
    /usr/bin/python3 tools/make_vdb_fixtures.py --bench OUT_DIR

The second form writes, instead of the test fixtures, a few-million-voxel grid for measuring
Kiri's load rate (`kiri info FILE --bench`) with each codec: bench_{none,zip,blosc}.vdb.

Needs Debian's python3-openvdb (module ``pyopenvdb``), and for the codecs Python cannot choose,
libopenvdb-dev, libboost-dev and g++: tools/vdb_rewrite.cpp is compiled and rewrites a file
with OpenVDB's own writer and the requested compression flags.

For every FILE.vdb it writes FILE.expected.txt, read back through OpenVDB's Python accessor
(never computed from the values this script put in), one record a line:

    grid NAME TYPE HALF                 a grid of the file (sorted by name, as OpenVDB lists them)
    background V
    active_voxels N
    leaves N
    bbox X0 Y0 Z0 X1 Y1 Z1              active-voxel index bounds (inclusive), when any
    range MIN MAX                       extrema of the active values, when any
    map NAME                            the transform's map type
    world I J K X Y Z                   index point (I, J, K) lands at world (X, Y, Z)
    voxel I J K VALUE ACTIVE            the value and state OpenVDB reads at a voxel

Floats are printed with repr(), exact for the float32 (or half) values they came from.
"""

import os
import random
import struct
import subprocess
import sys
import tempfile

import pyopenvdb as vdb

HERE = os.path.dirname(os.path.abspath(__file__))

# OpenVDB's io::COMPRESS_* flags.
NONE, ZIP, MASK, BLOSC = 0, 1, 2, 4

BACKGROUND = 0.125
# The small grid: a 12^3 box of voxels crossing leaf boundaries. It stays inside one root child
# (one 32^3 internal node) because each costs 8 kB of masks, and 128 kB of values without
# compression; negative coordinates are exercised by the sparse file.
BOX_MIN, BOX_MAX = (2, 2, 2), (13, 13, 13)
# Leaves whose inactive voxels exercise each of OpenVDB's per-node value-compression cases.
SPECIAL_LEAF_Y = 64


def density(i, j, k):
    """A smooth analytic function, distinct at every voxel of the box."""
    return 0.5 + 0.25 * ((i * 0.37 + 1.1) % 1.0) - 0.125 * ((j * 0.61 + k * 0.13) % 1.0) + 0.001 * k


def special_leaves(acc):
    """Seven leaves, one per per-node compression case, their origins along x at y = z = 64.

    Each leaf has a diagonal of active voxels; its inactive voxels hold the values that make
    OpenVDB choose (by index): 0 all background, 1 all -background, 2 one other value,
    3 background and -background, 4 background and one other, 5 two others, 6 three or more.
    """
    bg, minus = BACKGROUND, -BACKGROUND
    cases = [
        lambda n: bg,
        lambda n: minus,
        lambda n: 0.3,
        lambda n: bg if n % 2 else minus,
        lambda n: bg if n % 3 else 0.3,
        lambda n: 0.2 if n % 2 else 0.3,
        lambda n: (0.2, 0.3, 0.4)[n % 3],
    ]
    for case, inactive in enumerate(cases):
        x0 = 64 + 8 * case
        n = 0
        for i in range(8):
            for j in range(8):
                for k in range(8):
                    ijk = (x0 + i, SPECIAL_LEAF_Y + j, SPECIAL_LEAF_Y + k)
                    if i == j == k:
                        acc.setValueOn(ijk, 1.0 + 0.01 * i + 0.1 * case)
                    else:
                        acc.setValueOff(ijk, inactive(n))
                        n += 1


def small_grid(name="density"):
    grid = vdb.FloatGrid(BACKGROUND)
    grid.name = name
    acc = grid.getAccessor()
    for i in range(BOX_MIN[0], BOX_MAX[0] + 1):
        for j in range(BOX_MIN[1], BOX_MAX[1] + 1):
            for k in range(BOX_MIN[2], BOX_MAX[2] + 1):
                acc.setValueOn((i, j, k), density(i, j, k))
    # A few inactive voxels with non-background values inside the box's leaves.
    for ijk, v in [((0, 0, 0), 0.75), ((15, 15, 15), 0.0625), ((1, 9, 14), 2.5)]:
        acc.setValueOff(ijk, v)
    special_leaves(acc)
    # Active tiles at the 128 level (child slots of a 16^3 internal node) and an inactive one
    # with a non-background value.
    grid.fill((128, 0, 0), (255, 127, 127), 0.875, active=True)
    grid.fill((128, 128, 0), (255, 255, 127), 0.25, active=True)
    grid.fill((0, 128, 0), (127, 255, 127), 0.7, active=False)
    return grid


def sparse_grid():
    """Tiles at every level: root (4096), upper internal (128), lower internal (8), and leaves."""
    grid = vdb.FloatGrid(0.0)
    grid.name = "density"
    grid.fill((4096, 0, 0), (8191, 4095, 4095), 0.5, active=True)
    grid.fill((-4096, 0, 0), (-1, 4095, 4095), 2.0, active=False)
    grid.fill((0, 0, 0), (127, 127, 127), 0.25, active=True)
    grid.fill((0, 128, 0), (127, 255, 127), 3.0, active=False)
    grid.fill((256, 0, 0), (263, 7, 7), 0.75, active=True)
    grid.fill((264, 0, 0), (271, 7, 7), 1.5, active=False)
    acc = grid.getAccessor()
    for n in range(20):
        acc.setValueOn((300 + n, 3 * n, 7 * n), 0.01 * n)
    acc.setValueOn((-20, -30, -40), 0.125)
    acc.setValueOff((-21, -30, -40), 0.0625)
    return grid


def sample_points(kind):
    """Voxels to compare: a fixed pseudo-random set around the data, plus tile and leaf probes."""
    rng = random.Random(20261217)
    points = set()
    for _ in range(25 if kind == "tiny" else 100):
        points.add(tuple(rng.randint(-2, 17) for _ in range(3)))
    for _ in range(25):
        points.add(tuple(rng.randint(-5000, 9000) for _ in range(3)))
    points.update([(0, 0, 0), (3, 4, 5), (1, 2, 3)])
    if kind == "tiny":
        return sorted(points)
    for _ in range(50):
        points.add((rng.randint(60, 125), rng.randint(60, 75), rng.randint(60, 75)))
    for p in [(0, 0, 0), (15, 15, 15), (1, 9, 14), (130, 5, 5), (200, 200, 100), (50, 200, 50),
              (4096, 0, 0), (8191, 4095, 4095), (-4096, 0, 0), (-1, 4095, 4095), (127, 127, 127),
              (0, 128, 0), (256, 0, 0), (263, 7, 7), (264, 0, 0), (271, 7, 7), (-20, -30, -40),
              (-21, -30, -40), (-22, -30, -40), (3, 4, 5)]:
        points.add(p)
    for case in range(7):
        for n in range(0, 512, 41):
            points.add((64 + 8 * case + n // 64, SPECIAL_LEAF_Y + (n // 8) % 8, SPECIAL_LEAF_Y + n % 8))
    for n in range(20):
        points.add((300 + n, 3 * n, 7 * n))
    return sorted(points)


def describe(path, out, kind):
    """Reads `path` back through OpenVDB and writes what it holds to `out`."""
    lines = []
    for grid in vdb.readAll(path)[0]:
        half = 1 if grid.saveFloatAsHalf else 0
        tree_type = {"float": "Tree_float_5_4_3", "bool": "Tree_bool_5_4_3",
                     "vec3s": "Tree_vec3s_5_4_3"}[grid.valueTypeName]
        lines.append(f"grid {grid.name} {tree_type} {half}")
        lines.append(f"map {grid.transform.typeName}")
        for ijk in [(0, 0, 0), (1, 2, 3), (-7, 5, 11), (100, -20, 3)]:
            w = grid.transform.indexToWorld(ijk)
            lines.append("world {} {} {} {!r} {!r} {!r}".format(*ijk, *w))
        if grid.valueTypeName != "float":
            continue
        lines.append(f"background {grid.background!r}")
        lines.append(f"active_voxels {grid.activeVoxelCount()}")
        lines.append(f"leaves {grid.leafCount()}")
        if grid.activeVoxelCount() > 0:
            lo, hi = grid.evalActiveVoxelBoundingBox()
            lines.append("bbox {} {} {} {} {} {}".format(*lo, *hi))
            mn, mx = grid.evalMinMax()
            lines.append(f"range {mn!r} {mx!r}")
        acc = grid.getConstAccessor()
        for ijk in sample_points(kind):
            value, active = acc.probeValue(ijk)
            lines.append("voxel {} {} {} {!r} {}".format(*ijk, value, 1 if active else 0))
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")


def to_translation_map(src, dst):
    """Rewrites a one-grid file's map record as a TranslationMap.

    OpenVDB simplifies a pure translation to a UniformScaleTranslateMap of scale 1 whenever it
    builds a transform, so no API writes a TranslationMap; this replaces the record with the
    one `TranslationMap::read` expects (the type name, then one Vec3d) and shifts the
    descriptor's buffer and end offsets. OpenVDB reading the result back checks it.
    """
    data = bytearray(open(src, "rb").read())
    u32 = lambda p: struct.unpack_from("<I", data, p)[0]
    skip_string = lambda p: p + 4 + u32(p)

    def skip_metadata(p):
        n = u32(p)
        p += 4
        for _ in range(n):
            p = skip_string(skip_string(p))
            p += 4 + u32(p)
        return p

    pos = skip_metadata(8 + 4 + 4 + 4 + 1 + 36)
    assert struct.unpack_from("<i", data, pos)[0] == 1, "one grid expected"
    pos += 4
    for _ in range(3):
        pos = skip_string(pos)
    offsets_at = pos
    grid_pos, block_pos, end_pos = struct.unpack_from("<qqq", data, offsets_at)
    map_at = skip_metadata(grid_pos + 4)
    name_len = u32(map_at)
    assert bytes(data[map_at + 4:map_at + 4 + name_len]) == b"UniformScaleTranslateMap"
    translation = bytes(data[map_at + 4 + name_len:map_at + 4 + name_len + 24])
    old_len = 4 + name_len + 6 * 24
    record = struct.pack("<I", 14) + b"TranslationMap" + translation
    delta = len(record) - old_len
    data[map_at:map_at + old_len] = record
    struct.pack_into("<qqq", data, offsets_at, grid_pos, block_pos + delta, end_pos + delta)
    with open(dst, "wb") as f:
        f.write(data)


def build_rewriter(tmp):
    exe = os.path.join(tmp, "vdb_rewrite")
    subprocess.run(["g++", "-O1", "-std=c++17", "-o", exe, os.path.join(HERE, "vdb_rewrite.cpp"),
                    "-lopenvdb", "-ltbb"], check=True)
    return exe


def write_bench(out_dir):
    """A 192^3 fog (about 7 M active voxels) of smooth noise-like values, 32-bit, three codecs."""
    import numpy as np
    n = 192
    i, j, k = np.meshgrid(*(np.arange(n, dtype=np.float32),) * 3, indexing="ij")
    values = 0.5 + 0.2 * np.sin(0.11 * i) * np.cos(0.07 * j) + 0.1 * np.sin(0.05 * k + 0.3 * i)
    values += 0.01 * np.random.default_rng(1).random(values.shape, dtype=np.float32)
    grid = vdb.FloatGrid(0.0)
    grid.name = "density"
    grid.copyFromArray(values.astype(np.float32))
    os.makedirs(out_dir, exist_ok=True)
    src = os.path.join(out_dir, "bench_blosc.vdb")
    vdb.write(src, [grid])
    with tempfile.TemporaryDirectory() as tmp:
        rewrite = build_rewriter(tmp)
        for name, flags in [("none", MASK), ("zip", ZIP | MASK)]:
            subprocess.run([rewrite, src, os.path.join(out_dir, f"bench_{name}.vdb"), str(flags)], check=True)
    print(f"wrote bench_{{none,zip,blosc}}.vdb ({grid.activeVoxelCount()} active voxels) into {out_dir}")


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--bench":
        write_bench(sys.argv[2])
        return
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out_dir = sys.argv[1]
    os.makedirs(out_dir, exist_ok=True)
    written = []

    def save(name, grids):
        path = os.path.join(out_dir, name)
        vdb.write(path, grids)
        written.append(path)
        return path

    with tempfile.TemporaryDirectory() as tmp:
        rewrite = build_rewriter(tmp)

        def recompress(src, name, flags):
            path = os.path.join(out_dir, name)
            subprocess.run([rewrite, src, path, str(flags)], check=True)
            written.append(path)

        # The small grid with every codec, 32-bit and half. Python writes OpenVDB's default
        # (Blosc + active mask); the rewriter writes the others.
        for half in (False, True):
            suffix = "f16" if half else "f32"
            grid = small_grid()
            grid.saveFloatAsHalf = half
            src = save(f"small_blosc_{suffix}.vdb", [grid])
            for codec, flags in [("none", NONE), ("mask", MASK), ("zip", ZIP | MASK),
                                 ("zipnomask", ZIP), ("bloscnomask", BLOSC)]:
                recompress(src, f"small_{codec}_{suffix}.vdb", flags)

        save("sparse_tiles.vdb", [sparse_grid()])

        density_grid = small_grid("density")
        temperature = vdb.FloatGrid(300.0)
        temperature.name = "temperature"
        temperature.fill((0, 0, 0), (9, 9, 9), 350.0, active=True)
        temperature.getAccessor().setValueOn((3, 4, 5), 1000.0)
        velocity = vdb.Vec3SGrid()
        velocity.name = "velocity"
        velocity.getAccessor().setValueOn((1, 2, 3), (1.0, 2.0, 3.0))
        save("multi.vdb", [temperature, density_grid, velocity])

        # A shallow copy shares the tree, so OpenVDB writes the copy as an instance.
        parent = small_grid("density")
        instance = parent.copy()
        instance.name = "density_instance"
        save("instanced.vdb", [parent, instance])

        def tiny(transform):
            grid = vdb.FloatGrid(0.0)
            grid.name = "density"
            grid.transform = transform
            acc = grid.getAccessor()
            acc.setValueOn((0, 0, 0), 1.0)
            acc.setValueOn((3, 4, 5), 2.0)
            acc.setValueOn((9, 2, 17), 3.0)
            return grid

        save("map_uniform_scale.vdb", [tiny(vdb.createLinearTransform(0.5))])
        t = vdb.createLinearTransform(0.25)
        t.translate((1.0, -2.0, 3.5))
        save("map_uniform_scale_translate.vdb", [tiny(t)])
        save("map_scale.vdb", [tiny(vdb.createLinearTransform(
            [[2, 0, 0, 0], [0, 3, 0, 0], [0, 0, 0.5, 0], [0, 0, 0, 1]]))])
        t = vdb.createLinearTransform([[2, 0, 0, 0], [0, 3, 0, 0], [0, 0, 0.5, 0], [0, 0, 0, 1]])
        t.translate((-1.0, 0.5, 7.0))
        save("map_scale_translate.vdb", [tiny(t)])
        t = vdb.createLinearTransform(0.5)
        t.rotate(0.3, vdb.Axis.Y)
        t.translate((1.0, 2.0, 3.0))
        save("map_affine.vdb", [tiny(t)])
        t = vdb.createLinearTransform(1.0)
        t.translate((10.0, -20.0, 0.5))
        tmp_src = os.path.join(tmp, "translate_src.vdb")
        vdb.write(tmp_src, [tiny(t)])
        to_translation_map(tmp_src, os.path.join(out_dir, "map_translation.vdb"))
        written.append(os.path.join(out_dir, "map_translation.vdb"))
        save("map_frustum.vdb", [tiny(vdb.createFrustumTransform((0, 0, 0), (10, 10, 10), 0.5, 2.0, 0.1))])

    for path in written:
        kind = "tiny" if os.path.basename(path).startswith("map_") else "full"
        describe(path, path[: -len(".vdb")] + ".expected.txt", kind)
    total = sum(os.path.getsize(p) for p in written)
    print(f"wrote {len(written)} .vdb files ({total} bytes) and their .expected.txt into {out_dir}")


if __name__ == "__main__":
    main()
