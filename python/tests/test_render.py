"""Rendering from Python: the same images as the CLI, bit for bit; the counters; progress."""

import subprocess

import numpy as np
import pytest

import kiri
from conftest import REPO, read_exr


def test_default_scene_matches_the_cli_bit_for_bit(kiri_bin, tmp_path):
    exr = tmp_path / "cli.exr"
    subprocess.run(
        [kiri_bin, "render", "--spp", "4", "--res", "64x48", "--seed", "3", "--quiet", "-o", exr],
        check=True,
        capture_output=True,
    )
    cli = read_exr(exr)
    py = kiri.render(kiri.default_scene(res=(64, 48)), spp=4, seed=3, progress=False)
    assert py.dtype == np.float32 and py.shape == (48, 64, 3)
    assert np.array_equal(py, cli), f"max difference {np.abs(py - cli).max()}"


def test_a_scene_file_with_shapes_matches_the_cli(kiri_bin, tmp_path):
    scene = REPO / "scenes" / "cornell-fog.toml"
    exr = tmp_path / "cli.exr"
    subprocess.run(
        [kiri_bin, "render", scene, "--spp", "2", "--res", "40x40", "--quiet", "-o", exr],
        check=True,
        capture_output=True,
    )
    py = kiri.render(kiri.load_file(scene, res=(40, 40)), spp=2, progress=False)
    assert np.array_equal(py, read_exr(exr))


def test_the_image_does_not_depend_on_the_thread_count():
    scene = kiri.default_scene(res=(32, 24))
    one = kiri.render(scene, spp=3, threads=1, progress=False)
    two = kiri.render(scene, spp=3, threads=2, progress=False)
    assert np.array_equal(one, two)


def test_info_carries_variance_and_counters():
    image, info = kiri.render(kiri.default_scene(res=(32, 24)), spp=8, info=True, progress=False)
    assert info["variance"].shape == image.shape and info["variance"].dtype == np.float32
    assert (info["variance"] >= 0).all() and info["variance"].max() > 0
    c = info["counters"]
    assert c["paths"] == 32 * 24 * 8
    assert c["paths_per_second"] > 0 and c["lookups"] > 0 and c["segments"] > 0
    assert c["real_collisions"] > 0 and c["majorant_violations"] == 0
    assert c["bad_samples"]["total"] == 0
    assert info["spp"] == 8 and info["passes"] == (0, 8)
    assert info["summary"].startswith("spp=8 ")


def test_pass_ranges_add_up_to_the_whole_render():
    scene = kiri.default_scene(res=(16, 12))
    whole, wi = kiri.render(scene, spp=6, info=True, progress=False)
    head, hi = kiri.render(scene, passes=(0, 2), info=True, progress=False)
    tail, ti = kiri.render(scene, passes=(2, 6), info=True, progress=False)
    assert ti["passes"] == (2, 6)
    # Means of 2 and 4 samples weighted back into the mean of 6 (up to f32 rounding).
    assert np.allclose((2 * head.astype(np.float64) + 4 * tail) / 6, whole, rtol=1e-5, atol=1e-7)


def test_progress_reaches_the_callback_in_order():
    seen = []
    kiri.render(kiri.default_scene(res=(16, 12)), spp=5, progress=seen.append)
    assert [p["next_pass"] for p in seen] == [0, 1, 2, 3, 4, 5]
    assert seen[0]["fraction"] == 0.0 and seen[-1]["fraction"] == 1.0
    assert all(a["paths"] <= b["paths"] for a, b in zip(seen, seen[1:]))


def test_an_exception_in_the_callback_stops_the_render_and_is_raised():
    calls = []

    def callback(p):
        calls.append(p)
        if p["next_pass"] == 2:
            raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError, match="from the callback"):
        kiri.render(kiri.default_scene(res=(16, 12)), spp=50, progress=callback)
    assert len(calls) == 3, "the render stopped at the pass boundary after the exception"


def test_progress_bar_without_tqdm_writes_a_meter(capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "tqdm", None)  # makes `import tqdm` fail
    monkeypatch.setitem(sys.modules, "tqdm.auto", None)
    kiri.render(kiri.default_scene(res=(8, 8)), spp=2, progress=True)
    err = capsys.readouterr().err
    assert "kiri 100.0% 2 spp" in err and "paths/s" in err


def test_overrides_are_checked_like_the_file(tmp_path):
    with pytest.raises(kiri.SceneError, match="spp must be at least 1"):
        kiri.render(kiri.default_scene(res=(8, 8)), spp=0, progress=False)
    with pytest.raises(kiri.SceneError, match="unknown render override"):
        kiri._kiri.render(kiri.default_scene(res=(8, 8)), None, False, majorant="auto")
    with pytest.raises(kiri.SceneError, match="expected one of"):
        kiri.default_scene(majorant="fastest")
    scene = kiri.default_scene(res=(8, 8), majorant="global")
    assert "64x" not in repr(scene) and scene.width == 8
