"""Element quality: vectorised metrics, a configurable gate, reports and their writers.

Metrics (all per element, arrays of shape ``(k,)``), for ``tet4``, ``penta6`` and ``hex8`` in
FEBio's node order (tet: ``(b-a)·((c-a)×(d-a)) > 0``; penta6: nodes 0-2 the bottom triangle,
counter-clockwise seen from the top triangle 3-5, node ``i+3`` above node ``i``; hex8: nodes
0-3 the bottom quad counter-clockwise seen from the top quad 4-7):

``volume``
    Signed volume in mm^3, exact (Gauss quadrature of the Jacobian for wedges and hexes);
    negative for an inverted element.
``min_dihedral``, ``max_dihedral``
    Smallest and largest angle (degrees) between two faces meeting at an edge: 6 edges of a
    tet, 9 of a wedge, 12 of a hex. A quad face's plane is the one normal to the cross
    product of its diagonals. Regular tet 70.53, regular prism 60 / 90, cube 90.
``scaled_jacobian``
    Minimum over the corners of ``det(e1, e2, e3) / (|e1||e2||e3|)`` for the three edges at
    the corner, normalised so that the regular tet / prism (equilateral, height = edge) /
    cube give 1 (factor sqrt(2) for tets, 2/sqrt(3) for wedges) and clipped to [-1, 1].
    Negative means an inverted corner.
``radius_ratio``
    Tets: ``3 * inradius / circumradius`` (1 regular, 0 flat). Wedges and hexes: the worst
    *corner tetrahedron* (a corner and its three edge neighbours), divided by the same value
    for the regular prism / cube, so 1 is ideal; it measures flatness (a thin wedge of a
    0.1 mm cartilage rim scores low although its Jacobian is fine), so it is reported but not
    gated by default.
``aspect_ratio``
    Tets: Verdict's ``l_max / (2 sqrt(6) r_in)`` (1 regular). Wedges and hexes: the worst
    corner tetrahedron's value divided by the regular element's, so 1 is ideal.
``edge_ratio``
    Longest over shortest edge.

The default gate (:class:`QualityThresholds`) is what FEBio users usually accept: no inverted
element, minimum dihedral >= 5 degrees, maximum dihedral <= 175 degrees, scaled Jacobian >=
0.1; the other metrics can be gated by setting their limits.

Examples
--------
>>> import numpy as np
>>> pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.]])
>>> rep = quality_report(pts, np.array([[0, 1, 2, 3]]), "tet4", name="corner")
>>> rep.passed, round(rep.metrics["min_dihedral"].min, 2)
(True, 54.74)
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field

import numpy as np

from ..cells import cell_centroids, cell_coordinates, scaled_jacobians_of, volumes_of
from ..errors import QualityError
from ..part import Part
from ..topology import cell_corners, cell_edges, cell_faces

__all__ = [
    "METRICS",
    "cell_metrics",
    "failing_cells",
    "QualityThresholds",
    "MetricSummary",
    "GateResult",
    "QualityReport",
    "quality_report",
    "require_quality",
]

log = logging.getLogger(__name__)

#: Metric names in report order.
METRICS = ("volume", "min_dihedral", "max_dihedral", "scaled_jacobian", "radius_ratio",
           "aspect_ratio", "edge_ratio")


def _edge_face_pairs(cell_type: str) -> list[tuple[int, int]]:
    """(face i, face j) meeting at each edge of :func:`~cargen_fe.topology.cell_edges`."""
    faces = cell_faces(cell_type)
    return [tuple(i for i, f in enumerate(faces) if a in f and b in f)  # type: ignore[misc]
            for a, b in cell_edges(cell_type)]


# ----------------------------------------------------------------------------- tet helpers
def _tet_parts(a, b, c, d):
    """Signed volume, inradius, circumradius, longest edge of tets given by corner arrays."""
    u, v, w = b - a, c - a, d - a
    det = np.einsum("ij,ij->i", u, np.cross(v, w))
    vol = det / 6.0
    faces = [(b, c, d), (a, d, c), (a, b, d), (a, c, b)]
    area = sum(0.5 * np.linalg.norm(np.cross(y - x, z - x), axis=1) for x, y, z in faces)
    avol = np.abs(vol)
    r_in = np.divide(3.0 * avol, area, out=np.zeros_like(avol), where=area > 0)
    num = (np.einsum("ij,ij->i", u, u)[:, None] * np.cross(v, w)
           + np.einsum("ij,ij->i", v, v)[:, None] * np.cross(w, u)
           + np.einsum("ij,ij->i", w, w)[:, None] * np.cross(u, v))
    with np.errstate(divide="ignore", invalid="ignore"):
        r_circ = np.linalg.norm(num, axis=1) / (12.0 * avol)
    lmax = np.max(np.stack([np.linalg.norm(e, axis=1)
                            for e in (u, v, w, c - b, d - b, d - c)]), axis=0)
    return vol, r_in, r_circ, lmax


def _tet_radius_aspect(a, b, c, d):
    _, r_in, r_circ, lmax = _tet_parts(a, b, c, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        rr = np.where(np.isfinite(r_circ) & (r_circ > 0), 3.0 * r_in / r_circ, 0.0)
        ar = np.where(r_in > 0, lmax / (2.0 * np.sqrt(6.0) * r_in), np.inf)
    return rr, ar


def _reference_element(cell_type: str) -> np.ndarray:
    if cell_type == "tet4":
        return np.array([[0, 0, 0], [1, 0, 0], [0.5, np.sqrt(3) / 2, 0],
                         [0.5, np.sqrt(3) / 6, np.sqrt(2.0 / 3.0)]])
    if cell_type == "penta6":
        tri = np.array([[0, 0, 0], [1, 0, 0], [0.5, np.sqrt(3) / 2, 0]])
        return np.vstack([tri, tri + [0, 0, 1.0]])
    sq = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    return np.vstack([sq, sq + [0, 0, 1.0]])


def _corner_tet_reference(cell_type: str) -> tuple[float, float]:
    x = _reference_element(cell_type)[None]
    rr, ar = _corner_tet_worst(x, cell_type)
    return float(rr[0]), float(ar[0])


def _corner_tet_worst(x: np.ndarray, cell_type: str) -> tuple[np.ndarray, np.ndarray]:
    rr_min = None
    ar_max = None
    for c in cell_corners(cell_type):
        rr, ar = _tet_radius_aspect(x[:, c[0]], x[:, c[1]], x[:, c[2]], x[:, c[3]])
        rr_min = rr if rr_min is None else np.minimum(rr_min, rr)
        ar_max = ar if ar_max is None else np.maximum(ar_max, ar)
    assert rr_min is not None and ar_max is not None
    return rr_min, ar_max


# ----------------------------------------------------------------------------- dihedrals
def _face_normals(x: np.ndarray, face: tuple[int, ...], centroid: np.ndarray) -> np.ndarray:
    if len(face) == 3:
        a, b, c = (x[:, i] for i in face)
        n = np.cross(b - a, c - a)
        fc = (a + b + c) / 3.0
    else:
        a, b, c, d = (x[:, i] for i in face)
        n = np.cross(c - a, d - b)
        fc = (a + b + c + d) / 4.0
    s = np.sign(np.einsum("ij,ij->i", n, fc - centroid))
    s[s == 0] = 1.0
    n = n * s[:, None]
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, ln, out=np.zeros_like(n), where=ln > 0)


def _dihedrals(x: np.ndarray, cell_type: str) -> np.ndarray:
    """(k, n_edges) dihedral angles in degrees."""
    cen = x.mean(axis=1)
    normals = [_face_normals(x, f, cen) for f in cell_faces(cell_type)]
    pairs = _edge_face_pairs(cell_type)
    out = np.empty((len(x), len(pairs)))
    for k, (i, j) in enumerate(pairs):
        ni, nj = normals[i], normals[j]
        cosang = np.einsum("ij,ij->i", ni, nj)
        sinang = np.linalg.norm(np.cross(ni, nj), axis=1)
        out[:, k] = 180.0 - np.degrees(np.arctan2(sinang, cosang))
    return out


# ----------------------------------------------------------------------------- metrics
def cell_metrics(points: np.ndarray, cells: np.ndarray, cell_type: str) -> dict[str, np.ndarray]:
    """Quality metrics of every cell (see the module docstring for the definitions).

    Parameters
    ----------
    points : (n, 3) float
    cells : (k, c) int
        ``c`` = 4, 6 or 8 node ids per cell, FEBio order.
    cell_type : {"tet4", "penta6", "hex8"}

    Returns
    -------
    dict of str to (k,) float
        Keys :data:`METRICS`.
    """
    x = cell_coordinates(points, cells, cell_type)  # (k, c, 3)
    k = len(x)
    if k == 0:
        return {m: np.zeros(0) for m in METRICS}
    sj = scaled_jacobians_of(x, cell_type)
    # edges
    el = np.stack([np.linalg.norm(x[:, a] - x[:, b], axis=1) for a, b in cell_edges(cell_type)],
                  axis=1)
    lmin, lmax = el.min(axis=1), el.max(axis=1)
    with np.errstate(divide="ignore"):
        edge_ratio = np.where(lmin > 0, lmax / np.where(lmin > 0, lmin, 1.0), np.inf)
    dih = _dihedrals(x, cell_type)
    vol = volumes_of(x, cell_type)
    if cell_type == "tet4":
        rr, ar = _tet_radius_aspect(x[:, 0], x[:, 1], x[:, 2], x[:, 3])
    else:
        rr, ar = _corner_tet_worst(x, cell_type)
        rr0, ar0 = _corner_tet_reference(cell_type)
        rr = rr / rr0
        ar = ar / ar0
    return {
        "volume": vol,
        "min_dihedral": dih.min(axis=1),
        "max_dihedral": dih.max(axis=1),
        "scaled_jacobian": sj,
        "radius_ratio": rr,
        "aspect_ratio": ar,
        "edge_ratio": edge_ratio,
    }


# ----------------------------------------------------------------------------- thresholds
@dataclass(frozen=True)
class QualityThresholds:
    """Limits of the quality gate; ``None`` switches a check off.

    Parameters
    ----------
    min_dihedral, max_dihedral : float or None
        Degrees.
    min_scaled_jacobian : float or None
    allow_inverted : bool
        When False (default) any element with volume <= 0 fails.
    min_radius_ratio, max_aspect_ratio, max_edge_ratio : float or None
        Not gated by default.
    """

    min_dihedral: float | None = 5.0
    max_dihedral: float | None = 175.0
    min_scaled_jacobian: float | None = 0.1
    allow_inverted: bool = False
    min_radius_ratio: float | None = None
    max_aspect_ratio: float | None = None
    max_edge_ratio: float | None = None

    def checks(self) -> list[tuple[str, str, float]]:
        """``(metric, ">=" or "<=" or ">", limit)`` for every active check."""
        out: list[tuple[str, str, float]] = []
        if not self.allow_inverted:
            out.append(("volume", ">", 0.0))
        for metric, op, val in (("min_dihedral", ">=", self.min_dihedral),
                                ("max_dihedral", "<=", self.max_dihedral),
                                ("scaled_jacobian", ">=", self.min_scaled_jacobian),
                                ("radius_ratio", ">=", self.min_radius_ratio),
                                ("aspect_ratio", "<=", self.max_aspect_ratio),
                                ("edge_ratio", "<=", self.max_edge_ratio)):
            if val is not None:
                out.append((metric, op, float(val)))
        return out

    def to_dict(self) -> dict:
        """The thresholds as a dict."""
        return asdict(self)


# ----------------------------------------------------------------------------- reports
@dataclass(frozen=True)
class MetricSummary:
    """Distribution of one metric over a part's cells."""

    min: float
    p1: float
    median: float
    p99: float
    max: float
    mean: float

    @classmethod
    def of(cls, values: np.ndarray) -> MetricSummary:
        v = np.asarray(values, dtype=np.float64)
        v = v[np.isfinite(v)] if np.isfinite(v).any() else v
        if not len(v):
            return cls(*([float("nan")] * 6))
        q = np.percentile(v, [0, 1, 50, 99, 100])
        return cls(float(q[0]), float(q[1]), float(q[2]), float(q[3]), float(q[4]),
                   float(v.mean()))


@dataclass(frozen=True)
class GateResult:
    """One check of the gate on one part."""

    metric: str
    op: str
    limit: float
    n_failed: int
    worst_ids: tuple[int, ...] = ()
    worst_values: tuple[float, ...] = ()
    worst_centroids: tuple[tuple[float, float, float], ...] = ()

    @property
    def passed(self) -> bool:
        return self.n_failed == 0

    def describe(self, part: str, n_cells: int) -> str:
        if self.passed:
            return f"{part}: {self.metric} {self.op} {self.limit:g}: ok"
        c = self.worst_centroids[0] if self.worst_centroids else (float("nan"),) * 3
        what = "inverted (volume <= 0)" if self.metric == "volume" else (
            f"{self.metric} {self.op} {self.limit:g} violated")
        return (f"{part}: {self.n_failed} of {n_cells} elements {what}; worst element "
                f"{self.worst_ids[0]} ({self.metric} = {self.worst_values[0]:.4g}) at "
                f"({c[0]:.2f}, {c[1]:.2f}, {c[2]:.2f}) mm")


@dataclass(frozen=True)
class QualityReport:
    """Quality of one part against a :class:`QualityThresholds` gate.

    ``values`` holds the per-element metric arrays (for histograms and VTU cell data); it is
    not written to JSON.
    """

    part: str
    cell_type: str
    n_cells: int
    n_points: int
    metrics: Mapping[str, MetricSummary]
    gates: tuple[GateResult, ...]
    thresholds: QualityThresholds
    values: Mapping[str, np.ndarray] = field(default_factory=dict, repr=False, compare=False)

    @property
    def passed(self) -> bool:
        """True when the part has elements and passed every gate."""
        return self.n_cells > 0 and all(g.passed for g in self.gates)

    @property
    def failures(self) -> list[GateResult]:
        """The gates the part failed."""
        return [g for g in self.gates if not g.passed]

    def message(self) -> str:
        """One line per failed check, or a one-line pass summary."""
        if self.n_cells == 0:
            return f"{self.part}: no elements"
        if self.passed:
            md = self.metrics["min_dihedral"].min
            sj = self.metrics["scaled_jacobian"].min
            return (f"{self.part}: {self.n_cells} {self.cell_type} passed (min dihedral "
                    f"{md:.2f} deg, min scaled Jacobian {sj:.3f})")
        return "\n".join(g.describe(self.part, self.n_cells) for g in self.failures)

    def to_dict(self) -> dict:
        """The report as a JSON-able dict (as in ``quality.json``)."""
        return {
            "part": self.part,
            "cell_type": self.cell_type,
            "n_cells": self.n_cells,
            "n_points": self.n_points,
            "passed": self.passed,
            "metrics": {k: asdict(v) for k, v in self.metrics.items()},
            "gates": [dict(asdict(g), passed=g.passed) for g in self.gates],
            "thresholds": self.thresholds.to_dict(),
        }


def _compare(values: np.ndarray, op: str, limit: float) -> np.ndarray:
    """Boolean mask of failing elements (NaN fails)."""
    with np.errstate(invalid="ignore"):
        if op == ">=":
            ok = values >= limit
        elif op == ">":
            ok = values > limit
        else:
            ok = values <= limit
    return ~ok


def failing_cells(points: np.ndarray, cells: np.ndarray, cell_type: str,
                  thresholds: QualityThresholds | None = None) -> np.ndarray:
    """(f,) int: ids of the cells that fail any check of the gate."""
    th = thresholds or QualityThresholds()
    values = cell_metrics(np.asarray(points, dtype=np.float64), cells, cell_type)
    bad = np.zeros(len(cells), dtype=bool)
    for metric, op, limit in th.checks():
        bad |= _compare(values[metric], op, limit)
    return np.flatnonzero(bad)


def quality_report(part_or_points: Part | np.ndarray, cells: np.ndarray | None = None,
                   cell_type: str | None = None, *,
                   thresholds: QualityThresholds | None = None, name: str | None = None,
                   n_worst: int = 5) -> QualityReport:
    """Measure a part (or raw arrays) against the quality gate.

    Parameters
    ----------
    part_or_points : Part or (n, 3) float
        A :class:`~cargen_fe.part.Part`, or node coordinates with ``cells`` and ``cell_type``.
    cells : (k, c) int, optional
    cell_type : str, optional
    thresholds : QualityThresholds, optional
        Defaults to ``QualityThresholds()``.
    name : str, optional
        Part name for messages (defaults to the Part's name or ``"mesh"``).
    n_worst : int
        How many worst elements to record per failed check.

    Returns
    -------
    QualityReport

    Examples
    --------
    >>> import numpy as np
    >>> pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.3, 0.001]])
    >>> rep = quality_report(pts, np.array([[0, 1, 2, 3]]), "tet4", name="sliver")
    >>> rep.passed, [g.metric for g in rep.failures]
    (False, ['min_dihedral', 'max_dihedral', 'scaled_jacobian'])
    """
    if isinstance(part_or_points, Part):
        part = part_or_points
        points, cells, cell_type = part.points, part.cells, part.cell_type
        name = name or part.name
    else:
        if cells is None or cell_type is None:
            raise ValueError("quality_report needs cells and cell_type with raw points")
        points = np.asarray(part_or_points, dtype=np.float64)
        name = name or "mesh"
    th = thresholds or QualityThresholds()
    values = cell_metrics(points, cells, cell_type)
    cells = np.asarray(cells, dtype=np.int64)
    gates = []
    cen = None
    for metric, op, limit in th.checks():
        v = values[metric]
        bad = np.flatnonzero(_compare(v, op, limit))
        if len(bad):
            order = np.argsort(v[bad]) if op != "<=" else np.argsort(-v[bad])
            worst = bad[order[:n_worst]]
            if cen is None:
                cen = cell_centroids(points, cells)
            gates.append(GateResult(metric, op, limit, len(bad), tuple(int(i) for i in worst),
                                    tuple(float(v[i]) for i in worst),
                                    tuple(tuple(float(c) for c in cen[i])  # type: ignore[misc]
                                          for i in worst)))
        else:
            gates.append(GateResult(metric, op, limit, 0))
    summaries = {m: MetricSummary.of(values[m]) for m in METRICS}
    return QualityReport(name, cell_type, len(cells), len(points), summaries, tuple(gates), th,
                         values)


def require_quality(report: QualityReport | Iterable[QualityReport]) -> None:
    """Raise :class:`~cargen_fe.errors.QualityError` when any report fails its gate.

    The message names the part, the metric, how many elements fail and where the worst one
    is, for example ``humerus_bone: 12 of 151234 elements min_dihedral >= 5 violated; worst
    element 8812 (min_dihedral = 1.9) at (-120.31, -30.02, -570.55) mm``.
    """
    reps = [report] if isinstance(report, QualityReport) else list(report)
    failed = [r for r in reps if not r.passed]
    if failed:
        raise QualityError("element quality gate failed:\n" +
                           "\n".join(r.message() for r in failed))


