#!/usr/bin/env python3
"""Writes a small fire as an OpenVDB file: soot density and temperature, for scenes/fire.toml.

    python3 tools/make_fire.py [OUT.vdb]        (default: target/fire.vdb)

Needs Debian's python3-openvdb and python3-numpy (apt-get install -y python3-openvdb
python3-numpy); run it with the Python they belong to (/usr/bin/python3 where pyenv or a venv
shadows it).

The plume: a column rising from a burner of radius 0.18 at y = 0, widening and drifting as it
rises, its edge displaced by fractal value noise that is stretched upwards (flames are
streaky), 64 x 128 x 64 voxels of 1/64 unit. Two grids share one transform: `density` (soot,
in [0, 1]; the scene's `scale` makes it extinction), and `temperature` in kelvin: about 2,300 K
in the core just above the burner, cooling with height and towards the edge to about 900 K,
where soot no longer glows visibly. Every voxel with soot is active in both grids. Deterministic.
"""

import os
import sys

try:
    import numpy as np
    import pyopenvdb as vdb
except ImportError as e:
    sys.exit(f"make_fire.py needs numpy and Debian's python3-openvdb ({e}); try /usr/bin/python3")

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from make_cloud import fbm  # noqa: E402  (the same fractal value noise as the cloud)

SHAPE = (64, 128, 64)  # voxels along x, y (up), z
VOXEL = 1.0 / 64.0
SEED = 20261221


def fire():
    rng = np.random.default_rng(SEED)
    x = (np.arange(SHAPE[0], dtype=np.float32)[:, None, None] + 0.5) * VOXEL - 0.5
    y = (np.arange(SHAPE[1], dtype=np.float32)[None, :, None] + 0.5) * VOXEL
    z = (np.arange(SHAPE[2], dtype=np.float32)[None, None, :] + 0.5) * VOXEL - 0.5
    # The column widens and sways as it rises.
    cx = 0.06 * np.sin(3.0 * y)
    cz = 0.05 * np.cos(2.3 * y + 0.7)
    r = np.sqrt((x - cx) ** 2 + (z - cz) ** 2)
    radius = 0.18 + 0.12 * y
    # Streaky noise: sample a taller field and squash it, so features are long in y.
    streaks = fbm((SHAPE[0], SHAPE[1] // 2, SHAPE[2]), rng, base_cell=16, octaves=4)
    streaks = np.repeat(streaks, 2, axis=1)
    inside = 1.0 - r / radius + 0.8 * (streaks - 0.5)
    edge = np.clip(inside / 0.35, 0.0, 1.0)
    density = edge * edge * (3.0 - 2.0 * edge)
    # Thins out towards the top of the box, and starts at the burner.
    top = np.clip((1.9 - y) / 0.5, 0.0, 1.0)
    density *= top * np.clip(y / 0.04, 0.0, 1.0)
    density *= 0.4 + 0.6 * fbm(SHAPE, rng, base_cell=8, octaves=3)
    density[density < 1e-3] = 0.0
    # Heat: hottest in the core low down, cooling upwards and outwards.
    core = np.clip(inside / 0.6, 0.0, 1.0)
    heat = core * np.exp(-y / 0.9)
    temperature = np.where(density > 0.0, 900.0 + 1400.0 * heat, 0.0)
    return density.astype(np.float32), temperature.astype(np.float32)


def grid(values, name):
    g = vdb.FloatGrid(0.0)
    g.name = name
    g.gridClass = vdb.GridClass.FOG_VOLUME
    g.copyFromArray(values, ijk=(0, 0, 0), tolerance=0.0)
    # The burner's centre at the origin, the plume rising along +y from y = 0: OpenVDB centres
    # voxel (i, j, k) at index (i, j, k), so the box's faces lie half a voxel beyond the centres.
    g.transform = vdb.createLinearTransform(voxelSize=VOXEL)
    g.transform.translate((VOXEL * (0.5 - SHAPE[0] / 2), 0.5 * VOXEL, VOXEL * (0.5 - SHAPE[2] / 2)))
    return g


def main():
    if len(sys.argv) > 2 or (len(sys.argv) == 2 and sys.argv[1] in ("-h", "--help")):
        sys.exit(__doc__)
    out = sys.argv[1] if len(sys.argv) == 2 else os.path.join(ROOT, "target", "fire.vdb")
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    density, temperature = fire()
    grids = [grid(density, "density"), grid(temperature, "temperature")]
    vdb.write(out, grids=grids)
    print(f"{out}: {grids[0].activeVoxelCount()} active voxels, temperatures "
          f"{temperature[density > 0].min():.0f}-{temperature.max():.0f} K, {os.path.getsize(out) / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
