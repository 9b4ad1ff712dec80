"""Every exception type is raised by a real bad input, with the CLI's message."""

import subprocess

import numpy as np
import pytest

import kiri
from conftest import REPO


def test_a_missing_file_is_file_not_found():
    with pytest.raises(FileNotFoundError, match="no-such-scene.toml"):
        kiri.load_file("no-such-scene.toml")


def test_a_typo_is_a_scene_error_naming_the_key(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text((REPO / "scenes" / "default.toml").read_text().replace("[render]", "[render]\nsppp = 3", 1))
    with pytest.raises(kiri.SceneError, match="sppp") as e:
        kiri.load_file(path)
    assert str(path) in str(e.value)
    assert isinstance(e.value, ValueError) and isinstance(e.value, kiri.KiriError)


def test_a_scene_error_carries_the_clis_message(kiri_bin, tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text((REPO / "scenes" / "default.toml").read_text().replace("albedo = 0.9", "albedo = 1.5"))
    cli = subprocess.run([kiri_bin, "render", path, "--quiet"], capture_output=True, text=True)
    assert cli.returncode != 0
    with pytest.raises(kiri.SceneError) as e:
        kiri.load_file(path)
    assert cli.stderr.strip() == f"error: {e.value}", "the same words as the CLI"


def test_a_dict_with_a_wrong_type_names_the_table():
    with pytest.raises(kiri.SceneError, match="camera"):
        kiri.load_dict({"camera": {"type": "perspective", "origin": "here"}})


def test_a_malformed_vol_file_is_a_volume_error(tmp_path):
    (tmp_path / "bad.vol").write_bytes(b"VOL\x03garbage")
    d = {
        "camera": {"type": "perspective", "origin": [0, 0, 3], "target": [0, 0, 0], "fov": 30, "width": 8, "height": 8},
        "medium": {
            "box_min": [-1, -1, -1],
            "box_max": [1, 1, 1],
            "albedo": 0.5,
            "density": {"type": "vol", "path": "bad.vol"},
        },
        "light": {"type": "constant", "radiance": 1.0},
    }
    with pytest.raises(kiri.VolumeError, match="bad.vol"):
        kiri.load_dict(d, base_dir=tmp_path)


def test_an_array_density_in_a_scene_file_is_a_scene_error(tmp_path):
    path = tmp_path / "array.toml"
    text = (REPO / "scenes" / "default.toml").read_text()
    start = text.index("[medium.density]")
    end = text.index("[", start + 1)
    path.write_text(text[:start] + '[medium.density]\ntype = "array"\n\n' + text[end:])
    with pytest.raises(kiri.SceneError, match="cannot hold them"):
        kiri.load_file(path)


def test_a_bad_argument_type_is_a_type_error():
    with pytest.raises(TypeError):
        kiri.load_dict(["not", "a", "dict"])
    with pytest.raises(TypeError, match="numpy array"):
        kiri.sample_free_paths(
            {"box_min": [0, 0, 0], "box_max": [1, 1, 1], "albedo": 0.5, "density": {"type": "array", "data": [1.0]}}
        )


def test_a_bad_ray_is_a_scene_error():
    medium = {"box_min": [0, 0, 0], "box_max": [1, 1, 1], "albedo": 0.5, "density": {"type": "constant", "value": 1.0}}
    with pytest.raises(kiri.SceneError, match="direction"):
        kiri.sample_free_paths(medium, 10, direction=(0, 0, 0))
    with pytest.raises(kiri.SceneError, match=r"t_max\[1\]"):
        kiri.transmittance(medium, np.zeros((2, 3)), np.ones((2, 3)), np.array([1.0, -1.0]))
