"""The two bones of a joint with what both cartilages need from them, built once.

:class:`BonePair` holds the head's and the socket's bone, their distance trees, smoothed
normals, facing gaps and winding numbers, and a cache (:meth:`BonePair.cached`) for results
the region rules and thickness models of both sides share (the shoulder's head sphere).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Hashable, Iterator
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, TypeVar

import numpy as np

from ..geometry.distance import SurfaceDistance, WindingNumbers
from ..geometry.normals import smooth_vertex_normals
from ..joints import HIP, Joint
from ..surface import Surface
from .joint_space import FacingGaps, facing_gaps

__all__ = ["BonePair"]

T = TypeVar("T")


@dataclass
class BonePair:
    """The two bones of a joint with their distance trees and smoothed normals, built once
    and shared by both cartilages.

    Attributes
    ----------
    head, socket : Surface
        The head's bone and the socket's bone (their ``name`` is used in messages).
    joint : Joint
        The preset that names the cartilages.
    """

    head: Surface
    socket: Surface
    joint: Joint = HIP
    timings: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        with self.timed("distance trees"):
            self.to_head = SurfaceDistance(self.head)
            self.to_socket = SurfaceDistance(self.socket)

    @contextlib.contextmanager
    def timed(self, step: str) -> Iterator[None]:
        """Add the seconds the ``with`` block takes to ``timings[step]`` (a step may run more
        than once; a block that raises adds nothing)."""
        t0 = time.perf_counter()
        yield
        self.timings[step] = self.timings.get(step, 0.0) + time.perf_counter() - t0

    def key(self, bone: Surface) -> str:
        """``"head"`` or ``"socket"``: which of the two ``bone`` is."""
        return "head" if bone is self.head else "socket"

    def other(self, bone: Surface) -> Surface:
        return self.socket if bone is self.head else self.head

    def to_other(self, bone: Surface) -> SurfaceDistance:
        return self.to_socket if bone is self.head else self.to_head

    def to_own(self, bone: Surface) -> SurfaceDistance:
        return self.to_head if bone is self.head else self.to_socket

    @cached_property
    def head_normals(self) -> np.ndarray:
        """(n, 3) float: smoothed unit vertex normals of the head's bone (extrusion
        directions)."""
        return smooth_vertex_normals(self.head)

    @cached_property
    def socket_normals(self) -> np.ndarray:
        """(n, 3) float: smoothed unit vertex normals of the socket's bone."""
        return smooth_vertex_normals(self.socket)

    def normals(self, bone: Surface) -> np.ndarray:
        return self.head_normals if bone is self.head else self.socket_normals

    def gaps(self, bone: Surface, reach: float) -> FacingGaps:
        """Facing gaps of ``bone``'s faces within ``reach`` mm of the other bone (cached; a
        wider earlier sample is cut down)."""
        key = self.key(bone)
        cache: dict[str, tuple[float, FacingGaps]] = self.__dict__.setdefault("_gaps", {})
        if key in cache and cache[key][0] >= reach:
            have = cache[key][1]
            if cache[key][0] == reach:
                return have
            k = have.gap <= reach
            return FacingGaps(have.faces[k], have.gap[k], have.cos_own[k], have.cos_other[k],
                              have.direction[k])
        other = self.other(bone)
        g = facing_gaps(bone, other, self.to_other(bone), reach, self.normals(bone),
                        self.normals(other))
        cache[key] = (reach, g)
        return g

    def winding(self, bone: Surface, query: np.ndarray) -> np.ndarray:
        """(q,) float winding numbers of points with respect to ``bone`` (cached tree)."""
        key = self.key(bone)
        cache = self.__dict__.setdefault("_wn", {})
        if key not in cache:
            cache[key] = WindingNumbers(bone)
        return cache[key](query)

    def cached(self, key: Hashable, make: Callable[[], T]) -> T:
        """``make()``, computed once per ``key`` for this pair of bones."""
        cache: dict[Hashable, Any] = self.__dict__.setdefault("_cache", {})
        if key not in cache:
            cache[key] = make()
        out: T = cache[key]
        return out
