"""Kiri's exceptions. Each carries the message ``kiri`` on the command line prints for the same
bad input, naming the file (or dict) and the key at fault.

- :class:`KiriError`: the base of every error Kiri raises itself.
- :class:`SceneError` (also a ``ValueError``): a scene, a key or a value is wrong.
- :class:`VolumeError` (a :class:`SceneError`): a density grid is wrong or unreadable: a
  malformed ``.vol`` or ``.vdb`` file, a NaN or negative voxel, an array of the wrong shape.
- :class:`RenderError` (also a ``RuntimeError``): a render could not run or resume.
- :class:`FilmError` (also an ``OSError``): a checkpoint or partial film file could not be
  read or written.

A scene file that cannot be read raises the built-in ``FileNotFoundError`` or ``OSError``.
"""


class KiriError(Exception):
    """Base class of Kiri's errors."""


class SceneError(KiriError, ValueError):
    """A scene, one of its keys or one of its values is wrong."""


class VolumeError(SceneError):
    """A density grid is wrong or unreadable."""


class RenderError(KiriError, RuntimeError):
    """A render could not run, or could not resume."""


class FilmError(KiriError, OSError):
    """A checkpoint or partial film file could not be read or written."""


__all__ = ["KiriError", "SceneError", "VolumeError", "RenderError", "FilmError"]
