#!/usr/bin/env python3
"""Writes a cumulus-like cloud as an OpenVDB file: the sparse medium of scenes/cloud.toml.

    python3 tools/make_cloud.py [OUT.vdb]        (default: target/cloud.vdb)

Needs Debian's python3-openvdb and python3-numpy (apt-get install -y python3-openvdb
python3-numpy); run it with the Python they belong to (/usr/bin/python3 where pyenv or a venv
shadows it). The file is written with the zip codec when g++ and libopenvdb-dev are present:
tools/vdb_rewrite.cpp rewrites it with OpenVDB's own writer (Python's bindings cannot choose the
codec and Debian's OpenVDB defaults to Blosc); otherwise it keeps the default codec and says so.

The cloud: a cluster of overlapping spheres (a broad base puff, smaller ones heaped on top),
each surface displaced by fractal value noise, with soft edges (density rises over a band
inside the displaced surface) and a flattened base, in a 384 x 256 x 384 voxel box of 1 cm
voxels. Densities are in [0, 1]; the scene's `scale` makes them extinction. Every voxel with a
non-zero density is active (5.2 million), everything else is background 0 and inactive.
Deterministic: the same file (values) on every run.
"""

import os
import shutil
import subprocess
import sys
import tempfile

try:
    import numpy as np
    import pyopenvdb as vdb
except ImportError as e:
    sys.exit(f"make_cloud.py needs numpy and Debian's python3-openvdb ({e}); try /usr/bin/python3")

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

SHAPE = (384, 256, 384)  # voxels along x, y (up), z
VOXEL = 0.01  # world units per voxel
SEED = 20261217
# OpenVDB's io::COMPRESS_* flags: zip values, active-mask compression of inactive ones.
ZIP_AND_MASK = 1 | 2


def value_noise(shape, cell, rng):
    """Value noise with lattice spacing `cell` voxels, smoothly (C1) interpolated, in [0, 1].

    Trilinear interpolation of a lattice sampled on a regular grid is separable, so it is done
    one axis at a time: memory stays at the size of the output.
    """
    lattice = rng.random(tuple(s // cell + 2 for s in shape), dtype=np.float32)
    out = lattice
    for axis, n in enumerate(shape):
        x = np.arange(n, dtype=np.float32) / cell
        i = np.floor(x).astype(np.int64)
        t = x - i
        t = t * t * (3.0 - 2.0 * t)
        a = np.take(out, i, axis=axis)
        b = np.take(out, i + 1, axis=axis)
        bshape = [1, 1, 1]
        bshape[axis] = n
        t = t.reshape(bshape)
        out = a + (b - a) * t
    return out


def fbm(shape, rng, base_cell=64, octaves=4):
    """Fractal sum of value noise octaves, normalized to [0, 1]."""
    total = np.zeros(shape, dtype=np.float32)
    amp, norm, cell = 1.0, 0.0, base_cell
    for _ in range(octaves):
        total += amp * value_noise(shape, cell, rng)
        norm += amp
        amp *= 0.5
        cell = max(cell // 2, 2)
    return total / norm


def spheres(rng):
    """Centres and radii (voxels): a base puff, a ring of puffs around it, smaller ones above."""
    cx, cz = SHAPE[0] / 2, SHAPE[2] / 2
    out = [(cx, 110.0, cz, 80.0)]
    for k in range(7):
        a = 2 * np.pi * k / 7 + rng.uniform(-0.3, 0.3)
        d = rng.uniform(70, 110)
        out.append((cx + d * np.cos(a), rng.uniform(85, 110), cz + d * np.sin(a), rng.uniform(45, 62)))
    for _ in range(5):
        a = rng.uniform(0, 2 * np.pi)
        d = rng.uniform(0, 50)
        out.append((cx + d * np.cos(a), rng.uniform(155, 180), cz + d * np.sin(a), rng.uniform(34, 50)))
    return out


def cloud():
    rng = np.random.default_rng(SEED)
    # Coverage: the largest normalized depth inside any sphere, 1 at a centre, 0 on its surface.
    coverage = np.full(SHAPE, -1.0, dtype=np.float32)
    x = np.arange(SHAPE[0], dtype=np.float32)[:, None, None]
    y = np.arange(SHAPE[1], dtype=np.float32)[None, :, None]
    z = np.arange(SHAPE[2], dtype=np.float32)[None, None, :]
    for (sx, sy, sz, r) in spheres(rng):
        d = np.sqrt((x - sx) ** 2 + (y - sy) ** 2 + (z - sz) ** 2)
        np.maximum(coverage, 1.0 - d / r, out=coverage)
    # Billowy surface: displace by fractal noise (in units of the sphere radius).
    coverage += 0.7 * (fbm(SHAPE, rng, base_cell=40, octaves=5) - 0.5)
    # Soft edge: density rises from 0 at the displaced surface to full over a band inside it.
    edge = np.clip(coverage / 0.22, 0.0, 1.0)
    density = edge * edge * (3.0 - 2.0 * edge)
    # A flattened base, as condensation sets in at one altitude.
    base = np.clip((y - 40.0) / 18.0, 0.0, 1.0)
    density *= base * base * (3.0 - 2.0 * base)
    # Inner variation, so the interior is not a flat slab.
    density *= 0.55 + 0.45 * fbm(SHAPE, rng, base_cell=32, octaves=3)
    density[density < 1e-4] = 0.0
    return density.astype(np.float32)


def write_zip(src, dst):
    """Rewrites `src` with the zip codec by OpenVDB's own writer; False when it cannot."""
    source = os.path.join(HERE, "vdb_rewrite.cpp")
    if not (os.path.exists(source) and shutil.which("g++")):
        return False
    with tempfile.TemporaryDirectory() as tmp:
        exe = os.path.join(tmp, "vdb_rewrite")
        built = subprocess.run(["g++", "-O1", "-std=c++17", "-o", exe, source, "-lopenvdb", "-ltbb"])
        if built.returncode != 0:
            return False
        subprocess.run([exe, src, dst, str(ZIP_AND_MASK)], check=True)
    return True


def main():
    if len(sys.argv) > 2 or (len(sys.argv) == 2 and sys.argv[1] in ("-h", "--help")):
        sys.exit(__doc__)
    out = sys.argv[1] if len(sys.argv) == 2 else os.path.join(ROOT, "target", "cloud.vdb")
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    density = cloud()
    grid = vdb.FloatGrid(0.0)
    grid.name = "density"
    grid.gridClass = vdb.GridClass.FOG_VOLUME
    grid.copyFromArray(density, ijk=(0, 0, 0), tolerance=0.0)
    # Centre the cloud's box over the origin in x and z, its base voxel row at y = 0.
    grid.transform = vdb.createLinearTransform(voxelSize=VOXEL)
    grid.transform.translate((-VOXEL * SHAPE[0] / 2, 0.0, -VOXEL * SHAPE[2] / 2))
    with tempfile.TemporaryDirectory() as tmp:
        plain = os.path.join(tmp, "cloud.vdb")
        vdb.write(plain, grids=[grid])
        codec = "zip"
        if not write_zip(plain, out):
            shutil.copyfile(plain, out)
            codec = "OpenVDB's default (no g++/libopenvdb-dev or tools/vdb_rewrite.cpp for zip)"
    lo, hi = grid.evalActiveVoxelBoundingBox()
    print(f"{out}: {grid.activeVoxelCount()} active voxels in {grid.leafCount()} leaves, "
          f"active bbox {lo} .. {hi}, codec {codec}, {os.path.getsize(out) / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
