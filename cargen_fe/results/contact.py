"""How readable a contact-pressure map is: neighbour jumps, peak over p99, nodal pressures.

A contact solution whose pressure alternates between neighbouring faces (a checkerboard)
gives a peak and a contact area that depend on which face an integration point fell on.
:func:`contact_smoothness` measures it on one surface: over the pairs of edge-adjacent faces
of which at least one is in contact (pressure > 0), the jump ``|p_a - p_b|`` relative to
the area-weighted mean pressure in contact (median and 95th percentile), the peak over the
area-weighted 99th percentile of the faces in contact, and the faces at zero pressure all
of whose edge neighbours are in contact (holes in the zone; a face on the surface's own
boundary, such as the cartilage's rim around a hole of the footprint where the contact zone
reaches it, has a side with no neighbour and is never inside the zone). A smooth map of a mesh
resolving the load has a median jump of a few percent, from the pressure gradient alone;
the checkerboard of single-face augmented Lagrangian contact gives 30-50 % (docs:
explanation/fe-model).

:func:`nodal_pressure` gives the area-weighted mean of the faces around each node, the map
drawn as a continuous field next to the per-face map.

Examples
--------
>>> import numpy as np
>>> from cargen_fe.surface import Surface
>>> s = Surface(np.array([[0., 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]),
...             np.array([[0, 1, 2], [0, 2, 3]]))
>>> c = contact_smoothness(s, np.array([2.0, 1.0]))
>>> round(c.jump_median, 3), c.faces_in_contact
(0.667, 2)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..records import Record
from ..stats import weighted_quantile
from ..surface import Surface

__all__ = ["JUMP_MEDIAN_LIMIT", "PEAK_P99_LIMIT", "ContactSmoothness", "contact_smoothness",
           "nodal_pressure"]

#: A median neighbour jump above this fraction of the mean pressure in contact flags a
#: checkerboard.
JUMP_MEDIAN_LIMIT = 0.15
#: A peak contact pressure above this multiple of the 99th percentile flags a spike.
PEAK_P99_LIMIT = 1.5


@dataclass(frozen=True)
class ContactSmoothness(Record):
    """Smoothness of one face pressure map (pressures in MPa; jumps as fractions of the mean).

    Attributes
    ----------
    faces_in_contact : int
    mean : float
        Area-weighted mean pressure over the faces in contact.
    p95, p99, peak : float
        Percentiles (weighted by face area) and maximum over the faces in contact.
    peak_ratio : float or None
        ``peak / p99``.
    jump_median, jump_p95 : float or None
        Median and 95th percentile of ``|p_a - p_b| / mean`` over edge-adjacent face pairs
        with at least one face in contact (None without such pairs).
    pairs : int
        Number of those pairs.
    holes : int
        Faces at zero pressure, away from the surface's boundary, whose edge neighbours
        are all in contact.
    checkerboard : bool
        ``jump_median`` above :data:`JUMP_MEDIAN_LIMIT` or ``peak_ratio`` above
        :data:`PEAK_P99_LIMIT`.
    """

    faces_in_contact: int
    mean: float
    p95: float
    p99: float
    peak: float
    peak_ratio: float | None
    jump_median: float | None
    jump_p95: float | None
    pairs: int
    holes: int
    checkerboard: bool


def _edge_pairs(surface: Surface) -> np.ndarray:
    adj = sp.triu(surface.face_adjacency, k=1).tocoo()
    return np.stack([adj.row, adj.col], axis=1).astype(np.int64)


def contact_smoothness(surface: Surface, pressure: np.ndarray) -> ContactSmoothness | None:
    """Neighbour jumps and peak ratio of a per-face pressure map (see the module docstring).

    Parameters
    ----------
    surface : Surface
        The contact surface (deformed or not: areas weight the mean).
    pressure : (m,) float
        Pressure per face (MPa).

    Returns
    -------
    ContactSmoothness or None
        None when no face is in contact.
    """
    p = np.asarray(pressure, dtype=np.float64).ravel()
    if p.shape != (surface.n_faces,):
        raise ValueError(f"pressure has {p.size} values for {surface.n_faces} faces")
    on = p > 0
    if not on.any():
        return None
    area = surface.face_areas
    w = area[on]
    mean = float(np.sum(p[on] * w) / np.sum(w)) if w.sum() > 0 else float(p[on].mean())
    if w.sum() > 0:
        p95, p99 = (float(v) for v in weighted_quantile(p[on], w, [0.95, 0.99]))
    else:
        p95, p99 = (float(v) for v in np.percentile(p[on], [95.0, 99.0]))
    peak = float(p.max())
    pairs = _edge_pairs(surface)
    pa, pb = p[pairs[:, 0]], p[pairs[:, 1]]
    use = (pa > 0) | (pb > 0)
    jumps = np.abs(pa - pb)[use] / mean if mean > 0 else np.zeros(0)
    med = float(np.median(jumps)) if jumps.size else None
    j95 = float(np.percentile(jumps, 95.0)) if jumps.size else None
    n = surface.n_faces
    touching = (np.bincount(pairs[:, 0], weights=pb > 0, minlength=n)
                + np.bincount(pairs[:, 1], weights=pa > 0, minlength=n))
    degree = np.bincount(pairs.ravel(), minlength=n)
    # faces with a boundary edge: at the rim of the surface, so at most at the zone's edge
    rim = np.zeros(n, dtype=bool)
    if len(surface.boundary_edges):
        npt = np.int64(surface.n_points)
        he = np.sort(surface.edges_directed, axis=1)  # row k * n + i: edge k of face i
        on_rim = np.isin(he[:, 0] * npt + he[:, 1],
                         surface.boundary_edges[:, 0] * npt + surface.boundary_edges[:, 1])
        rim[np.flatnonzero(on_rim) % n] = True
    holes = int(np.sum(~on & ~rim & (degree > 0) & (touching == degree)))
    ratio = peak / p99 if p99 > 0 else None
    flag = bool((med is not None and med > JUMP_MEDIAN_LIMIT)
                or (ratio is not None and ratio > PEAK_P99_LIMIT))
    return ContactSmoothness(faces_in_contact=int(on.sum()), mean=mean, p95=p95, p99=p99,
                             peak=peak, peak_ratio=ratio, jump_median=med, jump_p95=j95,
                             pairs=int(use.sum()), holes=holes, checkerboard=flag)


def nodal_pressure(surface: Surface, pressure: np.ndarray) -> np.ndarray:
    """(n,) float64: at each node the area-weighted mean pressure of its faces (0 at nodes
    of no face).

    Parameters
    ----------
    surface : Surface
    pressure : (m,) float
        Pressure per face.
    """
    p = np.asarray(pressure, dtype=np.float64).ravel()
    f = surface.faces
    w = np.repeat(surface.face_areas, 3)
    num = np.bincount(f.ravel(), weights=np.repeat(p, 3) * w, minlength=surface.n_points)
    den = np.bincount(f.ravel(), weights=w, minlength=surface.n_points)
    out = np.zeros(surface.n_points, dtype=np.float64)
    np.divide(num, den, out=out, where=den > 0)
    return out
