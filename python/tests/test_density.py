"""Numpy densities: the axis order, the memory order, and equality with the `.vol` reader."""

import numpy as np
import pytest

import kiri
from conftest import write_vol


def scene_with(density, res=(24, 16)):
    return {
        "render": {"spp": 2, "seed": 7},
        "camera": {
            "type": "perspective",
            "origin": [0.5, 0.6, 3.0],
            "target": [0.5, 0.5, 0.5],
            "fov": 30.0,
            "width": res[0],
            "height": res[1],
        },
        "medium": {
            "box_min": [0.0, 0.0, 0.0],
            "box_max": [1.0, 1.0, 1.0],
            "scale": 6.0,
            "albedo": 0.8,
            "density": density,
            "model": {"type": "gamma2"},
            "majorant": {"structure": "grid-a", "res": 4},
        },
        "light": {"type": "constant", "radiance": 1.0},
    }


def lopsided(nz=5, ny=6, nx=7):
    """Voxels that differ along every axis: a wrong axis order cannot give the same image."""
    z, y, x = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    return (0.1 + x / nx + 2.0 * (y > ny // 2) + 0.5 * np.sin(3.0 * z)).astype(np.float32) ** 2


def test_a_numpy_density_renders_as_the_same_vol_file(tmp_path):
    voxels = lopsided()
    write_vol(tmp_path / "d.vol", voxels)
    from_vol = kiri.render(
        kiri.load_dict(scene_with({"type": "vol", "path": "d.vol"}), base_dir=tmp_path), progress=False
    )
    for array in [voxels, np.asfortranarray(voxels), voxels.astype(np.float64), voxels[::-1][::-1]]:
        from_array = kiri.render(kiri.load_dict(scene_with({"type": "array", "data": array})), progress=False)
        assert np.array_equal(from_vol, from_array), "the array and the .vol file hold the same voxels"
    swapped = np.ascontiguousarray(voxels.transpose(2, 1, 0))
    other = kiri.render(kiri.load_dict(scene_with({"type": "array", "data": swapped})), progress=False)
    assert not np.array_equal(from_vol, other), "the axes are (z, y, x): reversing them changes the image"


def test_a_numpy_density_samples_the_same_free_paths_as_the_vol_file(tmp_path):
    voxels = lopsided()
    write_vol(tmp_path / "d.vol", voxels)
    medium = scene_with(None)["medium"]
    kw = dict(n=20_000, origin=(0.05, 0.5, 0.5), direction=(1.0, 0.2, 0.1), seed=4)
    vol, _ = kiri.sample_free_paths({**medium, "density": {"type": "vol", "path": "d.vol"}}, base_dir=tmp_path, **kw)
    arr, _ = kiri.sample_free_paths({**medium, "density": {"type": "array", "data": voxels}}, **kw)
    assert np.array_equal(vol, arr)


def test_the_callers_dict_is_not_changed():
    d = scene_with({"type": "array", "data": lopsided()})
    kiri.load_dict(d)
    assert "data" in d["medium"]["density"]


@pytest.mark.parametrize(
    "data, message",
    [
        (np.zeros((4, 4)), "3D array"),
        (np.zeros((2, 2, 2), dtype=np.int32), "float32 or float64"),
        (np.full((2, 2, 2), -1.0), "voxel"),
        (np.array([[[0.0, np.nan], [0.0, 0.0]], [[0.0, 0.0], [0.0, 0.0]]]), "NaN"),
    ],
)
def test_a_bad_array_is_a_volume_error_naming_the_key(data, message):
    with pytest.raises(kiri.VolumeError, match=message) as e:
        kiri.load_dict(scene_with({"type": "array", "data": data}))
    assert "medium.density.data" in str(e.value)
    assert isinstance(e.value, ValueError)


def test_an_array_density_in_a_file_is_refused(tmp_path):
    d = scene_with({"type": "array"})
    with pytest.raises(kiri.VolumeError, match="numpy array"):
        kiri.load_dict(d)
