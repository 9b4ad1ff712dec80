"""Writes tests/data/mitsuba-3x4x5.vol with Mitsuba 3's own VolumeGrid writer (the reference
implementation of the .vol format), so Kiri's reader is tested on a file it did not write.

    pip install mitsuba==3.9.1 numpy && python3 tests/data/make_mitsuba_vol.py

Voxel (x, y, z) holds x + 10 y + 100 z + 0.5 (x fastest in the file); the file's bounding box
is Mitsuba's default unit cube.
"""
import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
nx, ny, nz = 3, 4, 5
z, y, x = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
values = (x + 10 * y + 100 * z + 0.5).astype(np.float32)[..., np.newaxis]  # [z, y, x, channel]
mi.VolumeGrid(values).write("mitsuba-3x4x5.vol")
print("wrote mitsuba-3x4x5.vol", values.shape)
