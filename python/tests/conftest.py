"""Shared fixtures: the repository's folders and its `kiri` binary (for CLI comparisons)."""

import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def kiri_bin() -> pathlib.Path:
    """The `kiri` command-line program: $KIRI_BIN, or the repository's release build (built
    here if missing, so a comparison with the CLI can never be skipped)."""
    path = pathlib.Path(os.environ.get("KIRI_BIN", REPO / "target" / "release" / "kiri"))
    if not path.exists():
        subprocess.run(["cargo", "build", "--release", "--bin", "kiri"], cwd=REPO, check=True)
    assert path.exists(), f"no kiri binary at {path}"
    return path


def read_exr(path: pathlib.Path):
    """An RGB float32 EXR as a (height, width, 3) array, read by the OpenEXR reference library."""
    import numpy as np
    import OpenEXR

    with OpenEXR.File(str(path)) as f:
        channels = f.channels()
        if "RGB" in channels:
            return np.asarray(channels["RGB"].pixels, dtype=np.float32)
        return np.stack([np.asarray(channels[c].pixels, dtype=np.float32) for c in "RGB"], axis=-1)


def write_vol(path: pathlib.Path, voxels_zyx, box=((0, 0, 0), (1, 1, 1))):
    """A Mitsuba 3 `.vol` file (float32, one channel) of an array indexed [z, y, x], written
    from the format's specification: 'VOL', version 3, encoding 1, x/y/z resolution, channels,
    bounding box, then the values with x fastest."""
    import struct

    import numpy as np

    a = np.ascontiguousarray(voxels_zyx, dtype=np.float32)
    nz, ny, nx = a.shape
    with open(path, "wb") as f:
        f.write(b"VOL" + bytes([3]))
        f.write(struct.pack("<i", 1))
        f.write(struct.pack("<iii", nx, ny, nz))
        f.write(struct.pack("<i", 1))
        f.write(struct.pack("<6f", *box[0], *box[1]))
        f.write(a.tobytes(order="C"))
