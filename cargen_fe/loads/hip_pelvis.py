"""The anatomical frame of a hemipelvis, from its shape.

One hemipelvis has no left-right partner, so the anterior pelvic plane (both anterior
superior iliac spines and both pubic tubercles) cannot be built as it is from a whole pelvis.
:func:`hemipelvis_frame` builds its one-sided analogue from four features of the shape:

1. the **acetabulum**: the centre of a sphere fitted to the acetabular cartilage footprint
   (the origin) and its opening (from the footprint's centroid through the centre);
2. the **ilium**: the direction from the acetabulum to the far end of the bone (the faces
   farther than 70 % of the largest distance: the iliac crest) gives a first superior axis;
3. the **pubic symphysis**: the bone within 10 mm of the most medial point below the
   acetabulum (area-weighted centroid). The *lateral* axis is
   the bisector, across the superior axis, of the acetabular opening (which is turned
   anteriorly by the acetabular anteversion) and the direction away from the symphysis (turned
   posteriorly, the symphysis lying anterior-medial of the acetabulum): the two turns
   largely cancel. The symphysis is anterior, which tells anterior from posterior;
4. the **anterior superior iliac spine** (the most anterior point of the ilium above the
   acetabulum) and the **pubic tubercle** (the most anterior point of the medial pubis): the
   superior axis is the line from the tubercle to the spine, across the lateral axis, as in the
   anterior pelvic plane.

How the frame's axes lie against the scan's and against landmark frames on real hips is
measured in the loads tutorial (``benchmarks/bench_loads.py``).
"""

from __future__ import annotations

import numpy as np

from ..errors import GeometryError
from ..geometry.fitting import unit
from ..surface import Surface
from .frame import Frame, socket_opening

__all__ = ["hemipelvis_frame"]

_FAR = 0.7          # the iliac crest: faces beyond this fraction of the largest distance
_MEDIAL_REACH = 10.0  # mm: the symphysis is the bone within this of the most medial point
#                      below the acetabulum (a distance, so any mesh resolution gives it)
_ILIUM_HIGH = 0.3   # the spine is searched above this fraction of the largest distance
_PUBIS_MEDIAL = 0.25  # the tubercle is searched medial of this fraction of it


def _across(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    return unit(v - (v @ axis) * axis)


def hemipelvis_frame(pelvis: Surface, socket_points: np.ndarray,
                     name: str = "pelvis") -> Frame:
    """The hemipelvis's frame (origin the acetabulum's centre) from its shape.

    Parameters
    ----------
    pelvis : Surface
        The hemipelvis (mm).
    socket_points : (n, 3) float
        Points on the acetabulum (its cartilage footprint's vertices).
    name : str
        The bone's name for the frame.

    Returns
    -------
    Frame
        ``details`` holds the acetabulum's fit and opening and the features found (scan
        coordinates, mm).

    Raises
    ------
    GeometryError
        A feature not found (a bone too small or not a hemipelvis).
    """
    c, opening, radius, sigma = socket_opening(socket_points)
    cen, area = pelvis.face_centroids, pelvis.face_areas
    r = cen - c
    dist = np.linalg.norm(r, axis=1)
    dmax = float(dist.max())
    far = dist > _FAR * dmax
    z = unit((r[far] * area[far, None]).sum(axis=0))
    lateral = _across(opening, z)
    below = np.flatnonzero(r @ z < 0)
    if len(below) < 10:
        raise GeometryError(f"{pelvis.name}: no bone below the acetabulum (no pubis found)")
    sym = np.zeros(3)
    for _ in range(3):
        medial = -(r[below] @ lateral)
        pick = below[medial >= medial.max() - _MEDIAL_REACH]
        sym = (r[pick] * area[pick, None]).sum(axis=0) / area[pick].sum()
        lateral = unit(_across(opening, z) + _across(-sym, z))
    y0 = np.cross(z, lateral)
    sign = 1.0 if y0 @ sym > 0 else -1.0
    anterior = sign * y0
    rv = pelvis.points - c  # extreme points on the vertices: on the surface at any size
    high = np.flatnonzero(rv @ z > _ILIUM_HIGH * dmax)
    pubis = np.flatnonzero((rv @ z < 0) & (rv @ lateral < -_PUBIS_MEDIAL * dmax))
    if len(high) == 0 or len(pubis) == 0:
        raise GeometryError(f"{pelvis.name}: the iliac spine or the pubic tubercle was not "
                            "found (is this a hemipelvis?)")
    asis = rv[high[np.argmax(rv[high] @ anterior)]]
    tubercle = rv[pubis[np.argmax(rv[pubis] @ anterior)]]
    z = _across(asis - tubercle, lateral)
    anterior = unit(np.cross(z, lateral))
    if anterior @ sym < 0:
        anterior = -anterior
    axes = np.stack([lateral, anterior, z])
    details = {"acetabulum_radius_mm": radius, "acetabulum_fit_sigma_mm": sigma,
               "opening": opening, "symphysis": c + sym, "iliac_spine": c + asis,
               "pubic_tubercle": c + tubercle, "crest_to_superior_deg": float(np.degrees(
                   np.arccos(np.clip(unit((r[far] * area[far, None]).sum(axis=0)) @ z,
                                     -1.0, 1.0))))}
    method = ("acetabulum sphere fit (origin); lateral: the bisector of the acetabular "
              "opening and the direction away from the pubic symphysis; superior: pubic "
              "tubercle to anterior superior iliac spine; anterior: towards the pubis")
    return Frame(bone=name, origin=c, axes=axes, method=method, details=details)
