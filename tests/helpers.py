"""Small deterministic meshes made in code."""

from __future__ import annotations

import functools

import numpy as np

from cargen_fe.surface import Surface


def icosphere(radius: float = 1.0, subdivisions: int = 3, center=(0.0, 0.0, 0.0), *,
              project_each: bool = False, name: str = "icosphere") -> Surface:
    """An icosahedron split ``subdivisions`` times (4x the faces each), on a sphere.

    ``project_each`` puts the new vertices on the sphere after every split (near-equal
    triangles); otherwise only at the end (libigl's upsample, then one projection).
    """
    import igl

    v, f = igl.icosahedron()
    for _ in range(subdivisions):
        v, f = igl.upsample(v, f)
        if project_each:
            v = v / np.linalg.norm(v, axis=1, keepdims=True)
    v = v / np.linalg.norm(v, axis=1, keepdims=True) * radius + np.asarray(center)
    return Surface(v, f.astype(np.int64), name)


@functools.lru_cache(maxsize=4)
def phantom(edge: float = 2.0):
    from cargen_fe.phantom import hip_phantom

    return hip_phantom(edge)


@functools.lru_cache(maxsize=4)
def phantom_cartilage(edge: float = 2.0):
    from cargen_fe.cartilage.generate import generate_hip_cartilage

    ph = phantom(edge)
    return generate_hip_cartilage(ph.femur, ph.pelvis)
