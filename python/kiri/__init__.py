"""Kiri (霧, "mist"): fast, unbiased rendering of non-exponential participating media.

Scenes are the renderer's own TOML scene format, read from a file or given as a dict of the
same tables; images come back as float32 numpy arrays::

    import kiri
    scene = kiri.load_file("scenes/cloud.toml", res=(256, 256), majorant="auto")
    image = kiri.render(scene, spp=64)                  # (height, width, 3) float32
    image, info = kiri.render(scene, spp=64, info=True)  # + per-pixel variance, counters

Beside rendering, :func:`sample_free_paths` and :func:`transmittance` run Kiri's trackers on
one medium, to study free-path distributions and estimators from Python.
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any, Callable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _kiri
from .errors import FilmError, KiriError, RenderError, SceneError, VolumeError

__version__: str = _kiri.__version__

Scene = _kiri.Scene

Renderer = _kiri.Renderer
Renderer.__doc__ = """A render advanced pass by pass, for watching an image converge::

    r = kiri.Renderer(scene, seed=3)   # render-time overrides: seed, threads, integrator, passes
    for _ in range(8):
        r.advance(4)                    # 4 more samples per pixel, GIL released
        show(r.image())                 # float32 (height, width, 3); r.variance(), r.counters()
    r.save("part.kfilm")                # a film file for kiri.merge, or to resume with kiri.render

After n passes its image equals ``kiri.render(scene, spp=n)`` bit for bit."""

PathLike = Union[str, "os.PathLike[str]"]


def load_file(path: PathLike, **overrides: Any) -> Scene:
    """Reads, validates and builds the scene file at ``path``.

    Keyword overrides take precedence over the file, exactly as the flags of ``kiri render``
    do: ``spp``, ``time_limit``, ``passes`` (a pair A, B), ``seed``, ``threads``,
    ``integrator``, ``res`` (a pair width, height), ``majorant``, ``majorant_res`` (N or a
    triple), ``two_stage``, ``residual``, ``output`` and ``variance``. Names (``majorant="auto"``)
    are spelled as in scene files.

    Raises ``FileNotFoundError``/``OSError`` if the file cannot be read, :class:`SceneError`
    if it is not a valid scene, :class:`VolumeError` if its density is at fault.
    """
    return _kiri.load_file(os.fspath(path), **overrides)


def load_dict(d: Mapping[str, Any], base_dir: Optional[PathLike] = None, **overrides: Any) -> Scene:
    """Builds a scene from a dict of the scene format: the TOML file's tables as dicts, its
    arrays of tables (``[[shape]]``, ``[[medium]]``) as lists of dicts, and the same keys. It
    goes through the same parser as a file, so the two cannot drift apart.

    A medium's density may be a numpy array: ``"density": {"type": "array", "data": a}``,
    with ``a`` a 3D float32 or float64 array of shape ``(nz, ny, nx)`` (Mitsuba 3's
    ``VolumeGrid`` order: ``a[k, j, i]`` is voxel x = i, y = j, z = k; a C-ordered array holds
    the bytes of a ``.vol`` file), C- or Fortran-ordered, spread over the medium's
    ``box_min``/``box_max`` like a ``.vol`` grid. Relative paths resolve against ``base_dir``
    (default: the working folder). Overrides are those of :func:`load_file`.
    """
    if not isinstance(d, Mapping):
        raise TypeError(f"load_dict takes a dict of the scene format, got {type(d).__name__}")
    base = None if base_dir is None else os.fspath(base_dir)
    return _kiri.load_dict(dict(d), base, **overrides)


def closed_sets() -> dict:
    """The names every closed set accepts — ``majorant``, ``integrator``, ``lookup``,
    ``first_flight``, ``framework`` — as scene files, the CLI and these functions spell them."""
    return _kiri.closed_sets()


def default_scene(**overrides: Any) -> Scene:
    """The built-in default scene (what ``kiri render`` renders without a file), overridden."""
    return _kiri.default_scene(**overrides)


ProgressCallback = Callable[[dict], None]


def _terminal_bar() -> Optional[ProgressCallback]:
    """A progress bar on stderr: tqdm's if it is installed, a one-line meter otherwise."""
    try:
        from tqdm.auto import tqdm
    except ImportError:
        tqdm = None
    state: dict = {}

    def update(p: dict) -> None:
        if tqdm is not None:
            bar = state.get("bar")
            if bar is None:
                bar = state["bar"] = tqdm(total=1000, unit="‰", desc="kiri", leave=False)
            bar.n = int(p["fraction"] * 1000)
            bar.set_postfix(spp=p["spp"], paths_s=f"{p['paths_per_second']:.3g}", refresh=False)
            bar.refresh()
            if p["fraction"] >= 1.0:
                bar.close()
            return
        f = p["fraction"]
        eta = p["elapsed"] * (1 - f) / f if f > 0 else float("nan")
        end = "\n" if f >= 1.0 else ""
        sys.stderr.write(
            f"\rkiri {f * 100:5.1f}% {p['spp']} spp {p['paths_per_second']:.3g} paths/s ETA {eta:.1f} s{end}"
        )
        sys.stderr.flush()

    return update


def _interactive() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def render(
    scene: Scene,
    *,
    spp: Optional[int] = None,
    time_limit: Optional[float] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    integrator: Optional[str] = None,
    passes: Optional[Tuple[int, int]] = None,
    info: bool = False,
    progress: Union[None, bool, ProgressCallback] = None,
    checkpoint: Optional[PathLike] = None,
    checkpoint_interval: float = 60.0,
    resume: Union[bool, str] = False,
    partial: Optional[PathLike] = None,
) -> Union[np.ndarray, Tuple[np.ndarray, dict]]:
    """Renders ``scene`` and returns its image as a float32 ``(height, width, 3)`` array of
    linear radiance, row 0 at the top.

    ``spp``, ``time_limit``, ``seed``, ``threads`` (0 = all cores), ``integrator`` and
    ``passes`` (render only passes ``[A, B)``) override the scene's ``[render]`` table. The same
    scene and seed give the same image bit for bit as ``kiri render``, at any thread count.

    With ``info=True`` it returns ``(image, info)``: ``info["variance"]`` is the per-pixel
    variance of the estimate (the squared standard error, shaped like the image),
    ``info["counters"]`` the tracking counters (``paths``, ``paths_per_second``, ``lookups``,
    ``null_collisions``, ``real_collisions``, ``segments``, ``bad_samples``, …), and ``spp``,
    ``passes``, ``wall_seconds`` and ``summary`` (the CLI's summary line).

    ``progress``: a callable receiving a dict (``fraction``, ``spp``, ``paths``,
    ``paths_per_second``, ``elapsed``, …) before the first pass and after each one; ``True``
    for a bar on stderr (tqdm's if installed); ``False`` for none; ``None`` (default) for a bar
    only when stderr is a terminal.

    ``checkpoint``: save the film to this file every ``checkpoint_interval`` seconds and when
    the render ends or is stopped (Ctrl-C included). ``resume=True`` continues that file (it
    must exist and be of this scene, settings and Kiri version: the image is then bit-identical
    to an uninterrupted render); ``resume="if-exists"`` continues it when it exists and starts
    afresh when it does not, so one call serves the first run and every rerun. ``partial``:
    write the film (exact sums, pass range, scene identity) to this file, for :func:`merge`.

    The GIL is released while it renders. Ctrl-C (or any exception the callback raises)
    stops the render at the next pass boundary and is raised once the workers have stopped.
    """
    if progress is None:
        progress = _interactive()
    callback: Optional[ProgressCallback]
    if progress is True:
        callback = _terminal_bar()
    elif progress is False:
        callback = None
    elif callable(progress):
        callback = progress
    else:
        raise TypeError("progress must be None, True, False or a callable taking a dict")
    overrides = dict(spp=spp, time_limit=time_limit, seed=seed, threads=threads, integrator=integrator, passes=passes)
    return _kiri.render(
        scene,
        callback,
        info,
        None if checkpoint is None else os.fspath(checkpoint),
        float(checkpoint_interval),
        resume,
        None if partial is None else os.fspath(partial),
        **{k: v for k, v in overrides.items() if v is not None},
    )


def merge(
    parts: Sequence[PathLike], *, allow_gaps: bool = False, partial: Optional[PathLike] = None
) -> Tuple[np.ndarray, dict]:
    """Merges partial renders (``render(..., passes=(a, b), partial=path)`` or ``kiri render
    --passes A..B --partial FILE``) of one scene into ``(image, info)``; ``info`` holds the
    ``variance``, ``spp``, ``passes``, ``gaps`` and ``bad_samples``. The parts may come in any
    order; parts of another scene, setting or Kiri version, overlapping parts, and (unless
    ``allow_gaps``) missing passes are refused. ``partial`` also writes the merged film, for
    merging in stages. Merging every pass range of a render gives its image bit for bit.
    """
    return _kiri.merge([os.fspath(p) for p in parts], bool(allow_gaps), None if partial is None else os.fspath(partial))


def sample_free_paths(
    medium: Mapping[str, Any],
    n: int = 100_000,
    *,
    origin: Sequence[float] = (0.5, 0.5, 0.5),
    direction: Sequence[float] = (0.0, 0.0, 1.0),
    s0: float = 0.0,
    uncorrelated: bool = False,
    seed: int = 1,
    base_dir: Optional[PathLike] = None,
) -> Tuple[np.ndarray, dict]:
    """Samples ``n`` free paths through one medium and returns ``(distances, counters)``.

    ``medium`` is a ``[medium]`` table of the scene format as a dict (``model``,
    ``first_flight``, ``density``, ``box_min``/``box_max``, ``lookup``, ``[majorant]``, …; a
    numpy density as in :func:`load_dict`): every law, convention, lookup and majorant
    structure is available. The flights start at ``origin`` along ``direction`` with age
    ``s0``: after a real scattering event by default, or with ``uncorrelated=True`` from an
    uncorrelated point (a camera) under the medium's first-flight convention. ``distances`` is
    a float32 array, ``inf`` for a flight that escaped. Flight ``i`` uses random stream
    ``(seed, i)``: the same numbers as ``kiri sample-free-paths`` for the same medium.
    """
    base = None if base_dir is None else os.fspath(base_dir)
    o = [float(x) for x in origin]
    d = [float(x) for x in direction]
    return _kiri.sample_free_paths(dict(medium), int(n), o, d, float(s0), bool(uncorrelated), int(seed), base)


def transmittance(
    medium: Mapping[str, Any],
    origins: Any,
    directions: Any,
    t_max: Any,
    *,
    s0: float = 0.0,
    uncorrelated: bool = False,
    estimates: int = 1,
    seed: int = 1,
    base_dir: Optional[PathLike] = None,
) -> Tuple[np.ndarray, dict]:
    """Ratio-tracked transmittance along rays, and the counters.

    ``origins`` and ``directions`` are ``(N, 3)`` arrays (directions are normalised here),
    ``t_max`` an ``(N,)`` array or one number: how far along each ray, in world units. Returns the mean of ``estimates`` independent unbiased estimates per ray as a
    float32 ``(N,)`` array. ``medium``, ``s0`` and ``uncorrelated`` are as in
    :func:`sample_free_paths`.
    """
    o = np.ascontiguousarray(origins, dtype=np.float32).reshape(-1, 3)
    d = np.ascontiguousarray(directions, dtype=np.float32).reshape(-1, 3)
    t = np.asarray(t_max, dtype=np.float32)
    if t.ndim == 0:
        t = np.full(o.shape[0], float(t), dtype=np.float32)
    base = None if base_dir is None else os.fspath(base_dir)
    return _kiri.transmittance(
        dict(medium), o, d, np.ascontiguousarray(t), float(s0), bool(uncorrelated), int(estimates), int(seed), base
    )


__all__ = [
    "Scene",
    "Renderer",
    "load_file",
    "load_dict",
    "default_scene",
    "closed_sets",
    "render",
    "merge",
    "sample_free_paths",
    "transmittance",
    "KiriError",
    "SceneError",
    "VolumeError",
    "RenderError",
    "FilmError",
    "__version__",
]
