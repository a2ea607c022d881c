"""Cartilage thickness over a footprint: the taper model (default) and the paper's blend.

``taper`` (default)
    Half the bone-to-bone gap (``factor`` x distance to the other bone, the gap capped at
    the joint space's 95th percentile) on the vertices where the bones face each other;
    over the rest of the footprint the harmonic extension of those values with free
    (natural) boundary values, which neither decays nor overshoots (a discrete maximum
    principle holds: cotangent weights clamped >= 0); then a smooth taper to ``rim``
    thickness confined to the band within ``rim_width`` mm of the rim:
    ``t = rim + (h - rim) s(d / rim_width)`` with ``s(u) = 3u^2 - 2u^3`` and ``d`` the
    distance to the rim.
``paper``
    Moshfeghifar et al.: the half gap on the extruded region, a (bi)harmonic blend to zero
    on the rim of the whole region, then raised to ``rim``. The blend decays across the
    entire grown region, not only near the rim.
"""

from __future__ import annotations

import numpy as np

from ..errors import GeometryError
from ..geometry.blend import blend, harmonic_extension
from ..geometry.distance import SurfaceDistance
from ..geometry.regions import boundary_vertices, region_vertices, rim_distance
from ..surface import Surface

__all__ = ["taper_thickness", "paper_thickness", "smoothstep"]


def smoothstep(u: np.ndarray) -> np.ndarray:
    """``3u^2 - 2u^3`` on [0, 1] (0 below, 1 above): C1 at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def taper_thickness(surface: Surface, region: np.ndarray, facing: np.ndarray,
                    to_other: SurfaceDistance, factor: float, rim: float, rim_width: float,
                    max_gap: float = np.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The taper model (see the module notes).

    Parameters
    ----------
    surface : Surface
        The bone.
    region : (m,) bool
        Footprint faces.
    facing : (m,) bool
        Faces where the bones face each other (within the region): their vertices take
        ``factor`` x the gap.
    to_other : SurfaceDistance
        Distance tree of the other bone.
    factor, rim, rim_width : float
        Thickness factor (0.5), rim thickness (mm), width of the rim band (mm).
    max_gap : float
        Gaps are capped here (mm) before taking the factor: the generator passes the joint
        space's 95th percentile, so the few facing faces where the bones already diverge
        (the fossa's edge, the rim) or a pit in the bone do not drive the extension.

    Returns
    -------
    vertices : (p,) int
        Sorted footprint vertex ids.
    thickness : (p,) float
    from_gap : (p,) bool
        Vertices whose (untapered) thickness is the half gap.
    """
    verts = region_vertices(surface, region)
    fv = region_vertices(surface, facing & region)
    if not len(fv):
        raise GeometryError("taper thickness: no facing vertex in the region")
    d, _, _ = to_other(surface.points[fv])
    h = harmonic_extension(surface, region, fv, factor * np.minimum(d, max_gap))[verts]
    if rim_width > 0:
        s = smoothstep(rim_distance(surface, region, verts, rim_width) / rim_width)
        t = rim + (h - rim) * s
    else:
        t = h.copy()
    t = np.maximum(t, rim)
    t[np.isin(verts, boundary_vertices(surface, region))] = rim
    return verts, t, np.isin(verts, fv)


def paper_thickness(surface: Surface, region: np.ndarray, extrude: np.ndarray,
                    to_other: SurfaceDistance, factor: float, order: int, rim: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's blend: ``factor`` x distance on ``extrude`` vertices, k-harmonic blend to
    0 on the region boundary, blunted to ``rim``. Returns as :func:`taper_thickness`."""
    verts = region_vertices(surface, region)
    ext_v = np.setdiff1d(region_vertices(surface, extrude), boundary_vertices(surface, region))
    d, _, _ = to_other(surface.points[ext_v])
    bnd = boundary_vertices(surface, region)
    f = blend(surface, region, np.r_[ext_v, bnd], np.r_[factor * d, np.zeros(len(bnd))],
              k=order)
    t = np.maximum(np.nan_to_num(f[verts], nan=0.0), rim)
    return verts, t, np.isin(verts, ext_v)
