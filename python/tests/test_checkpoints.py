"""Checkpoints, resume and merging from Python: the same exactness as the CLI's."""

import numpy as np
import pytest

import kiri


def scene():
    return kiri.default_scene(res=(24, 16))


class StopAfter(Exception):
    pass


def stop_after(n):
    def callback(p):
        if p["next_pass"] == n:
            raise StopAfter()

    return callback


def test_an_interrupted_render_resumes_to_the_uninterrupted_image(tmp_path):
    whole = kiri.render(scene(), spp=9, progress=False)
    ck = tmp_path / "ck.kfilm"
    with pytest.raises(StopAfter):
        kiri.render(scene(), spp=9, checkpoint=ck, checkpoint_interval=3600, progress=stop_after(4))
    assert ck.exists(), "the stop saved a checkpoint"
    image, info = kiri.render(scene(), spp=9, checkpoint=ck, resume=True, info=True, progress=False)
    assert info["resumed_passes"] == 4
    assert np.array_equal(image, whole)


def test_resume_if_exists_starts_afresh_then_resumes(tmp_path):
    whole = kiri.render(scene(), spp=6, progress=False)
    ck = tmp_path / "job.kfilm"
    with pytest.raises(StopAfter):
        kiri.render(scene(), spp=6, checkpoint=ck, resume="if-exists", progress=stop_after(2))
    image, info = kiri.render(scene(), spp=6, checkpoint=ck, resume="if-exists", info=True, progress=False)
    assert info["resumed_passes"] == 2 and np.array_equal(image, whole)
    with pytest.raises(FileNotFoundError):
        (tmp_path / "none.kfilm").stat()
    fresh, info = kiri.render(scene(), spp=6, checkpoint=tmp_path / "none.kfilm", resume="if-exists", info=True, progress=False)
    assert info["resumed_passes"] == 0 and np.array_equal(fresh, whole)


def test_resume_refuses_another_render_and_a_corrupt_file(tmp_path):
    ck = tmp_path / "ck.kfilm"
    kiri.render(scene(), spp=2, checkpoint=ck, progress=False)
    with pytest.raises(kiri.RenderError, match="seed"):
        kiri.render(scene(), spp=4, seed=9, checkpoint=ck, resume=True, progress=False)
    data = bytearray(ck.read_bytes())
    data[len(data) // 2] ^= 0xFF
    ck.write_bytes(bytes(data))
    with pytest.raises(kiri.FilmError) as e:
        kiri.render(scene(), spp=4, checkpoint=ck, resume="if-exists", progress=False)
    assert isinstance(e.value, OSError)
    with pytest.raises(kiri.SceneError, match="checkpoint=PATH"):
        kiri.render(scene(), spp=4, resume=True, progress=False)


def test_partial_renders_merge_to_the_whole_render(tmp_path):
    whole, wi = kiri.render(scene(), spp=7, info=True, progress=False)
    parts = []
    for a, b in [(3, 7), (0, 1), (1, 3)]:
        p = tmp_path / f"p{a}-{b}.kfilm"
        kiri.render(scene(), passes=(a, b), partial=p, progress=False)
        parts.append(p)
    merged, info = kiri.merge(parts)
    assert info["passes"] == (0, 7) and info["spp"] == 7 and info["gaps"] == []
    assert np.array_equal(merged, whole) and np.array_equal(info["variance"], wi["variance"])
    with pytest.raises(kiri.RenderError, match="no part covers passes 1..3"):
        kiri.merge([parts[0], parts[1]])
    gapped, info = kiri.merge([parts[0], parts[1]], allow_gaps=True)
    assert info["gaps"] == [(1, 3)] and info["spp"] == 5
    with pytest.raises(kiri.RenderError, match="overlap"):
        kiri.merge(parts + [parts[2]])


def test_a_renderer_advanced_pass_by_pass_equals_one_render(tmp_path):
    whole, wi = kiri.render(scene(), spp=5, seed=3, info=True, progress=False)
    r = kiri.Renderer(scene(), seed=3, threads=2)
    r.advance(3)
    assert r.spp == 3 and r.counters()["paths"] == 24 * 16 * 3
    r.advance(2)
    assert np.array_equal(r.image(), whole) and np.array_equal(r.variance(), wi["variance"])
    # Its film continues through kiri.render's resume, and merges.
    ck = tmp_path / "r.kfilm"
    r.save(ck)
    more = kiri.render(scene(), spp=7, seed=3, checkpoint=ck, resume=True, progress=False)
    assert np.array_equal(more, kiri.render(scene(), spp=7, seed=3, progress=False))
    merged, info = kiri.merge([ck])
    assert info["passes"] == (0, 7) and np.array_equal(merged, more)
