"""Type stubs of the compiled module `kiri._kiri`; users import `kiri`, whose wrappers carry
the documentation."""

from typing import Any, Callable, Optional

import numpy as np
import numpy.typing as npt

__version__: str

class Scene:
    """A built scene: its world, its `[render]` settings and the document it came from."""

    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def media(self) -> list[str]: ...
    @property
    def spp(self) -> int: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def name(self) -> str: ...
    def with_overrides(self, **overrides: Any) -> Scene: ...

class Renderer:
    """A render advanced pass by pass; it shares its scene."""

    def __init__(self, scene: Scene, **overrides: Any) -> None: ...
    def advance(self, passes: int = 1) -> None: ...
    @property
    def spp(self) -> int: ...
    def image(self) -> npt.NDArray[np.float32]: ...
    def variance(self) -> npt.NDArray[np.float32]: ...
    def counters(self) -> dict[str, Any]: ...
    def save(self, path: str) -> None: ...

def load_file(path: str, **overrides: Any) -> Scene: ...
def load_dict(d: dict[str, Any], base_dir: Optional[str] = None, **overrides: Any) -> Scene: ...
def default_scene(**overrides: Any) -> Scene: ...
def render(
    scene: Scene,
    progress: Optional[Callable[[dict[str, Any]], None]] = None,
    info: bool = False,
    checkpoint: Optional[str] = None,
    checkpoint_interval: float = 60.0,
    resume: bool | str | None = None,
    partial: Optional[str] = None,
    **overrides: Any,
) -> npt.NDArray[np.float32] | tuple[npt.NDArray[np.float32], dict[str, Any]]: ...
def merge(
    parts: list[str], allow_gaps: bool = False, partial: Optional[str] = None
) -> tuple[npt.NDArray[np.float32], dict[str, Any]]: ...
def sample_free_paths(
    medium_table: dict[str, Any],
    n: int = 100_000,
    origin: list[float] = ...,
    direction_: list[float] = ...,
    s0: float = 0.0,
    uncorrelated: bool = False,
    seed: int = 1,
    base_dir: Optional[str] = None,
) -> tuple[npt.NDArray[np.float32], dict[str, int]]: ...
def transmittance(
    medium_table: dict[str, Any],
    origins: npt.NDArray[np.float32],
    directions: npt.NDArray[np.float32],
    t_max: npt.NDArray[np.float32],
    s0: float = 0.0,
    uncorrelated: bool = False,
    estimates: int = 1,
    seed: int = 1,
    base_dir: Optional[str] = None,
) -> tuple[npt.NDArray[np.float32], dict[str, int]]: ...
def closed_sets() -> dict[str, list[str]]: ...
