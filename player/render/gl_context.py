"""A headless OpenGL context for offscreen rendering: EGL first, then OSMesa, with a clear error when neither works.

MuJoCo picks its context class from ``MUJOCO_GL`` once, when it is first imported; the player imports MuJoCo long
before a render starts, so this module builds the context itself from MuJoCo's own EGL and OSMesa wrappers
(``mujoco.egl``, ``mujoco.osmesa``), whatever ``MUJOCO_GL`` was at import time. A ``MUJOCO_GL`` set by the user
to ``egl``, ``osmesa`` or ``glfw`` is the only one tried.
"""

from __future__ import annotations

import ctypes.util
import importlib
import os
import sys
from typing import Any, NamedTuple

from player.errors import RenderError

__all__ = ["CANDIDATES", "GLContext", "open_gl_context"]

#: What is tried, in order, when ``MUJOCO_GL`` is unset: EGL (Mesa's llvmpipe works with no GPU), then OSMesa.
CANDIDATES = ("egl", "osmesa")
#: Every value of ``MUJOCO_GL`` that can render offscreen here (glfw needs a display).
_KNOWN = ("egl", "osmesa", "glfw")
#: The shared library each needs.
_LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}


class GLContext(NamedTuple):
    """An OpenGL context made current, and which ``MUJOCO_GL`` value it came from.

    Attributes:
        context: MuJoCo's context object (``make_current()``, ``free()``).
        backend: ``egl``, ``osmesa`` or ``glfw``.
    """

    context: Any
    backend: str


def open_gl_context(
    width: int, height: int, candidates: tuple[str, ...] | None = None, environ: dict[str, str] | None = None
) -> GLContext:
    """Create an offscreen OpenGL context of at least ``width`` x ``height`` pixels and make it current.

    Args:
        width: Frame width (pixels); OSMesa allocates its buffer at this size.
        height: Frame height (pixels).
        candidates: The ``MUJOCO_GL`` values to try, in order; ``None`` uses ``MUJOCO_GL`` when it is set, and
            :data:`CANDIDATES` otherwise.
        environ: The environment to read ``MUJOCO_GL`` from (``os.environ`` by default).

    Raises:
        RenderError: No candidate gave a context; the message lists every value tried and why each failed.
    """
    env = os.environ if environ is None else environ
    if candidates is None:
        chosen = env.get("MUJOCO_GL", "").strip().lower()
        if chosen and chosen not in _KNOWN:
            raise RenderError(
                f"MUJOCO_GL={chosen} cannot render offscreen; expected one of {', '.join(_KNOWN)} "
                "(or leave it unset to try egl, then osmesa)"
            )
        candidates = (chosen,) if chosen else CANDIDATES
    failures = []
    for backend in candidates:
        try:
            return GLContext(_create(backend, width, height), backend)
        except Exception as exc:  # each GL stack fails its own way (ImportError, RuntimeError, GLError...)
            failures.append(f"MUJOCO_GL={backend}: {_first_sentence(exc)}")
    raise RenderError(
        "no offscreen OpenGL available (tried "
        + "; ".join(failures)
        + "). Install Mesa's EGL (apt install libegl1) or OSMesa (apt install libosmesa6)"
    )


def _first_sentence(exc: Exception) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text.split(". ")[0].rstrip(".")


def _create(backend: str, width: int, height: int) -> Any:
    if backend not in _KNOWN:
        raise ValueError(f"unknown GL backend {backend!r}; expected one of: {', '.join(sorted(_KNOWN))}")
    library = _LIBRARIES.get(backend)
    if library is not None and ctypes.util.find_library(library) is None:
        # Checked first: MuJoCo's wrappers fail later, and half-built contexts then complain on garbage collection.
        raise RuntimeError(f"lib{library} not found")
    if backend in ("egl", "osmesa"):
        _select_pyopengl_platform(backend)
    module = importlib.import_module(f"mujoco.{backend}")
    context = module.GLContext(width, height)
    try:
        context.make_current()
    except Exception:
        context.free()
        raise
    return context


def _select_pyopengl_platform(backend: str) -> None:
    """Point PyOpenGL at ``backend``, re-importing it if an earlier attempt loaded it for another platform.

    PyOpenGL binds its platform (``PYOPENGL_PLATFORM``) when first imported, and MuJoCo's wrappers refuse a
    mismatch; after a failed EGL attempt the OSMesa one needs a fresh PyOpenGL.
    """
    current = os.environ.get("PYOPENGL_PLATFORM", "").lower()
    if current == backend:
        return
    if current and "OpenGL" in sys.modules:
        for name in [n for n in sys.modules if n == "OpenGL" or n.startswith("OpenGL.")]:
            del sys.modules[name]
        for name in [n for n in sys.modules if n.startswith(("mujoco.egl", "mujoco.osmesa"))]:
            del sys.modules[name]
    os.environ["PYOPENGL_PLATFORM"] = backend
