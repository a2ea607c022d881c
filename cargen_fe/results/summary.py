"""Summarise FEBio results: stresses per domain, contact per surface, reaction forces.

Per state and per domain: von Mises stress from the plot file's Cauchy stress (stored as
xx, yy, zz, xy, yz, xz) -- max, 99th and 95th percentile, mean, and where the max sits
(element id and centroid) -- plus a smoothness figure that flags spurious peaks: the ratio
max / 99th percentile and the largest jump between face-neighbouring elements. Per surface
with contact data: max, mean and 95th-percentile contact pressure and the contact area.

The percentiles and means are weighted: von Mises by element volume (undeformed), contact
pressure by face area (deformed, over the faces in contact), so they are statistics of the
field over the cartilage's volume and the contact zone's area and do not move with the
element sizes (a graded mesh, finer in one region, would otherwise count that region more;
see :mod:`cargen_fe.stats`). Reaction forces on
held node sets from logfile node data ``Rx;Ry;Rz`` (or the plot's ``reaction forces``).

Domains whose name contains ``cart`` are cartilage; surfaces of sliding (not tied) contacts
are articulating. Nothing else depends on names.

Examples
--------
>>> from cargen_fe.febio.xplt import read_xplt
>>> from cargen_fe.results.summary import summarise
>>> s = summarise(read_xplt("model.xplt"))                  # doctest: +SKIP
>>> s.final.domain("humerus_cart").vm_max                   # doctest: +SKIP
1.1273
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..cells import cell_volumes
from ..febio.logfile import LogData
from ..febio.xplt import PlotDomain, PlotFile, PlotSurface, named
from ..stats import weighted_quantile
from ..surface import Surface
from ..topology import face_neighbours
from .contact import JUMP_MEDIAN_LIMIT, PEAK_P99_LIMIT, ContactSmoothness, contact_smoothness

__all__ = [
    "PEAK_RATIO_LIMIT",
    "JUMP_RATIO_LIMIT",
    "von_mises",
    "element_centroids",
    "face_areas",
    "is_cartilage",
    "DomainStats",
    "SurfaceStats",
    "ReactionStats",
    "StateSummary",
    "ResultsSummary",
    "summarise",
]

logger = logging.getLogger(__name__)

#: A domain's max above this multiple of its 99th percentile is flagged as a spurious peak.
PEAK_RATIO_LIMIT = 2.0
#: A jump between neighbouring elements above this multiple of the 99th percentile is flagged.
JUMP_RATIO_LIMIT = 1.0

def is_cartilage(name: str) -> bool:
    """True for domain names containing ``cart`` (any case)."""
    return "cart" in name.lower()


def von_mises(stress: np.ndarray) -> np.ndarray:
    """Von Mises stress of symmetric tensors.

    Parameters
    ----------
    stress : (k, 6) float
        Components xx, yy, zz, xy, yz, xz (FEBio's ``mat3fs`` order), MPa.

    Returns
    -------
    (k,) float64
        ``sqrt(((sxx-syy)^2 + (syy-szz)^2 + (szz-sxx)^2) / 2 + 3 (sxy^2 + syz^2 + sxz^2))``.
    """
    s = np.asarray(stress, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != 6:
        raise ValueError(f"stress must be (k, 6) (xx, yy, zz, xy, yz, xz), got {s.shape}")
    xx, yy, zz, xy, yz, xz = s.T
    return np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2)
                   + 3.0 * (xy * xy + yz * yz + xz * xz))


def element_centroids(nodes: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(k, 3) float64: mean of each element's nodes."""
    return np.asarray(nodes, dtype=np.float64)[np.asarray(cells)].mean(axis=1)


def face_areas(nodes: np.ndarray, surface: PlotSurface) -> np.ndarray:
    """(m,) float64: area of each face of ``surface`` (quads as two triangles)."""
    x = np.asarray(nodes, dtype=np.float64)
    f = surface.faces
    n = surface.nodes_per_face
    area = np.zeros(len(f), dtype=np.float64)
    if len(f) == 0:
        return area
    a, b, c = x[f[:, 0]], x[f[:, 1]], x[f[:, 2]]
    area += 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    quad = n >= 4
    if quad.any():
        fq = f[quad]
        a, c, d = x[fq[:, 0]], x[fq[:, 2]], x[fq[:, 3]]
        area[quad] += 0.5 * np.linalg.norm(np.cross(c - a, d - a), axis=1)
    return area


# --- result types ------------------------------------------------------------------------


def _r(x: float | None, digits: int = 7) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    return float(f"{x:.{digits}g}")


@dataclass(frozen=True)
class DomainStats:
    """Von Mises statistics of one domain at one state (MPa, mm).

    ``vm_p99``, ``vm_p95`` and ``vm_mean`` are weighted by element volume (the undeformed
    one); ``peak_ratio`` is max / 99th percentile; ``max_jump`` the largest difference between
    face-neighbouring elements and ``jump_ratio`` that over the 99th percentile;
    ``spurious_peak`` is set when either ratio exceeds its limit.
    """

    domain: str
    cartilage: bool
    n_elements: int
    vm_max: float
    vm_p99: float
    vm_p95: float
    vm_mean: float
    max_element_id: int
    max_position: tuple[float, float, float]
    max_position_deformed: tuple[float, float, float] | None
    peak_ratio: float | None
    max_jump: float | None
    max_jump_elements: tuple[int, int] | None
    jump_ratio: float | None
    spurious_peak: bool

    def to_dict(self) -> dict:
        return {
            "domain": self.domain, "cartilage": self.cartilage, "n_elements": self.n_elements,
            "von_mises": {"max": _r(self.vm_max), "p99": _r(self.vm_p99),
                          "p95": _r(self.vm_p95), "mean": _r(self.vm_mean), "unit": "MPa"},
            "max_at": {"element_id": self.max_element_id,
                       "centroid": [_r(v) for v in self.max_position],
                       "centroid_deformed": ([_r(v) for v in self.max_position_deformed]
                                             if self.max_position_deformed else None),
                       "unit": "mm"},
            "smoothness": {"peak_ratio": _r(self.peak_ratio), "max_jump": _r(self.max_jump),
                           "max_jump_elements": (list(self.max_jump_elements)
                                                 if self.max_jump_elements else None),
                           "jump_ratio": _r(self.jump_ratio),
                           "spurious_peak": self.spurious_peak},
        }


@dataclass(frozen=True)
class SurfaceStats:
    """Contact on one surface at one state (MPa, mm^2).

    ``pressure_mean`` and ``pressure_p95`` (the 95th percentile) are area-weighted over the
    faces in contact (pressure > 0; deformed face areas).
    ``contact_area_source`` is ``"plot"`` (FEBio's ``contact area``) or ``"faces"`` (sum of
    deformed areas of faces with positive pressure). ``smoothness`` (triangle surfaces in
    contact) holds the neighbour jumps, the percentiles and the peak ratio of the face map
    (:func:`~cargen_fe.results.contact.contact_smoothness`).
    """

    surface: str
    articulating: bool
    n_faces: int
    pressure_max: float | None
    pressure_mean: float | None
    contact_area: float | None
    contact_area_source: str | None
    faces_in_contact: int
    max_face_id: int | None
    pressure_p95: float | None = None
    smoothness: ContactSmoothness | None = None

    def to_dict(self) -> dict:
        sm = self.smoothness
        return {"surface": self.surface, "articulating": self.articulating,
                "n_faces": self.n_faces,
                "contact_pressure": {"max": _r(self.pressure_max),
                                     "mean": _r(self.pressure_mean),
                                     "p99": _r(sm.p99) if sm else None,
                                     "p95": _r(self.pressure_p95), "unit": "MPa",
                                     "max_face_id": self.max_face_id},
                "contact_area": {"value": _r(self.contact_area), "unit": "mm^2",
                                 "source": self.contact_area_source},
                "faces_in_contact": self.faces_in_contact,
                "smoothness": None if sm is None else {
                    "jump_median": _r(sm.jump_median), "jump_p95": _r(sm.jump_p95),
                    "peak_ratio": _r(sm.peak_ratio), "holes": sm.holes,
                    "pairs": sm.pairs, "checkerboard": sm.checkerboard,
                    "limits": {"jump_median": JUMP_MEDIAN_LIMIT,
                               "peak_ratio": PEAK_P99_LIMIT}}}


@dataclass(frozen=True)
class ReactionStats:
    """Total reaction force on a node set (N)."""

    node_set: str
    source: str
    force: tuple[float, float, float]
    n_nodes: int

    @property
    def magnitude(self) -> float:
        return float(np.linalg.norm(self.force))

    def to_dict(self) -> dict:
        return {"node_set": self.node_set, "source": self.source,
                "force": [_r(v) for v in self.force], "magnitude": _r(self.magnitude),
                "unit": "N", "n_nodes": self.n_nodes}


@dataclass(frozen=True)
class StateSummary:
    """Everything summarised at one output time."""

    index: int
    time: float
    status: int
    domains: tuple[DomainStats, ...]
    surfaces: tuple[SurfaceStats, ...]
    reactions: tuple[ReactionStats, ...]

    def domain(self, name: str) -> DomainStats:
        return named(self.domains, name, "domain with a stress summary", key="domain")

    def surface(self, name: str) -> SurfaceStats:
        return named(self.surfaces, name, "surface with a contact summary", key="surface")

    def to_dict(self) -> dict:
        return {"index": self.index, "time": _r(self.time, 9), "status": self.status,
                "domains": [d.to_dict() for d in self.domains],
                "surfaces": [s.to_dict() for s in self.surfaces],
                "reactions": [r.to_dict() for r in self.reactions]}


@dataclass(frozen=True)
class ResultsSummary:
    """The summary of one result set.

    Parameters
    ----------
    plot_file : Path or None
    model : Path or None
        The .feb, when known.
    units : str
    states : tuple of StateSummary
    run : dict or None
        Machine-readable run outcome (:meth:`RunOutcome.to_dict`), when known.
    notes : tuple of str
        Warnings worth reading (spurious peaks, zero reactions, ...).
    phases : tuple
        Per load phase of a force-controlled model (:mod:`cargen_fe.results.phases`).
    """

    plot_file: Path | None
    model: Path | None
    units: str
    states: tuple[StateSummary, ...]
    run: Mapping | None = None
    notes: tuple[str, ...] = ()
    limits: Mapping[str, float] = field(default_factory=lambda: {
        "peak_ratio": PEAK_RATIO_LIMIT, "jump_ratio": JUMP_RATIO_LIMIT})
    phases: tuple[Any, ...] = ()

    @property
    def final(self) -> StateSummary | None:
        """The summary of the last state (None without states)."""
        return self.states[-1] if self.states else None

    @property
    def status(self) -> str:
        """The run status when known, ``"results_only"`` for a plot file alone."""
        if self.run is not None:
            return str(self.run.get("status"))
        return "results_only"

    def to_dict(self) -> dict:
        """The summary as a JSON-able dict (as in ``*_summary.json``)."""
        return {
            "status": self.status,
            "run": dict(self.run) if self.run is not None else None,
            "plot_file": str(self.plot_file) if self.plot_file else None,
            "model": str(self.model) if self.model else None,
            "units": self.units or "mm-N-s",
            "n_states": len(self.states),
            "final_time": _r(self.final.time, 9) if self.final else None,
            "limits": dict(self.limits),
            "notes": list(self.notes),
            "final": self.final.to_dict() if self.final else None,
            "phases": [p.to_dict() for p in self.phases],
            "states": [s.to_dict() for s in self.states],
        }


# --- computing ---------------------------------------------------------------------------


class _DomainGeometry:
    """Per-domain quantities computed once for all states."""

    def __init__(self, dom: PlotDomain, nodes: np.ndarray) -> None:
        self.dom = dom
        self.centroids = element_centroids(nodes, dom.cells)
        try:
            self.volumes = np.abs(cell_volumes(nodes, dom.cells, dom.cell_type))
        except ValueError:  # a cell type without a volume formula: equal weights
            self.volumes = np.ones(dom.n_elements)
        if not self.volumes.sum() > 0:
            self.volumes = np.ones(dom.n_elements)
        try:
            self.pairs = face_neighbours(dom.cells, dom.cell_type)
        except ValueError:
            self.pairs = np.zeros((0, 2), dtype=np.int64)


def _domain_stats(geo: _DomainGeometry, stress: np.ndarray, disp: np.ndarray | None,
                  peak_limit: float, jump_limit: float) -> DomainStats | None:
    dom = geo.dom
    if stress.ndim != 2 or stress.shape[1] != 6 or stress.shape[0] != dom.n_elements:
        logger.warning("domain %s: stress has shape %s, expected (%d, 6); skipped", dom.name,
                       stress.shape, dom.n_elements)
        return None
    if dom.n_elements == 0:
        return None
    vm = von_mises(stress)
    i = int(np.argmax(vm))
    vmax = float(vm[i])
    p99, p95 = (float(v) for v in weighted_quantile(vm, geo.volumes, [0.99, 0.95]))
    peak_ratio = vmax / p99 if p99 > 0 else None
    jump = jump_pair = jump_ratio = None
    if len(geo.pairs):
        d = np.abs(vm[geo.pairs[:, 0]] - vm[geo.pairs[:, 1]])
        j = int(np.argmax(d))
        jump = float(d[j])
        a, b = geo.pairs[j]
        jump_pair = (int(dom.element_ids[a]), int(dom.element_ids[b]))
        jump_ratio = jump / p99 if p99 > 0 else None
    pos_def = None
    if disp is not None:
        pos_def = tuple(float(v) for v in
                        (geo.centroids[i] + np.asarray(disp, np.float64)[dom.cells[i]]
                         .mean(axis=0)))
    spurious = bool((peak_ratio is not None and peak_ratio > peak_limit)
                    or (jump_ratio is not None and jump_ratio > jump_limit))
    return DomainStats(
        domain=dom.name, cartilage=is_cartilage(dom.name), n_elements=dom.n_elements,
        vm_max=vmax, vm_p99=p99, vm_p95=p95,
        vm_mean=float(np.sum(vm * geo.volumes) / np.sum(geo.volumes)),
        max_element_id=int(dom.element_ids[i]),
        max_position=tuple(float(v) for v in geo.centroids[i]),  # type: ignore[arg-type]
        max_position_deformed=pos_def,  # type: ignore[arg-type]
        peak_ratio=peak_ratio, max_jump=jump, max_jump_elements=jump_pair,
        jump_ratio=jump_ratio, spurious_peak=spurious)


def _surface_stats(surf: PlotSurface, pressure: np.ndarray | None, area_var: np.ndarray | None,
                   nodes_now: np.ndarray, articulating: bool) -> SurfaceStats:
    pmax = pmean = p95 = area = None
    src = None
    n_contact = 0
    max_face = None
    smooth = None
    if pressure is not None:
        p = np.asarray(pressure, dtype=np.float64).reshape(surf.n_faces, -1)
        p = p.mean(axis=1) if p.shape[1] > 1 else p[:, 0]
        if p.size:
            k = int(np.argmax(p))
            pmax = float(p[k])
            if pmax > 0:
                max_face = int(surf.face_ids[k]) if surf.face_ids.size else k + 1
            on = p > 0
            n_contact = int(on.sum())
            fa = face_areas(nodes_now, surf)
            if n_contact:
                w = fa[on]
                pmean = float(np.sum(p[on] * w) / np.sum(w)) if w.sum() > 0 else float(
                    p[on].mean())
                p95 = (float(weighted_quantile(p[on], w, 0.95)) if w.sum() > 0
                       else float(np.percentile(p[on], 95.0)))
                if area_var is None:
                    area, src = float(fa[on].sum()), "faces"
                if np.all(surf.nodes_per_face == 3):
                    smooth = contact_smoothness(Surface(nodes_now, surf.faces[:, :3]), p)
            else:
                pmean = p95 = 0.0
                if area_var is None:
                    area, src = 0.0, "faces"
    if area_var is not None:
        area, src = float(np.asarray(area_var).ravel()[0]), "plot"
    return SurfaceStats(surface=surf.name, articulating=articulating, n_faces=surf.n_faces,
                        pressure_max=pmax, pressure_mean=pmean, contact_area=area,
                        contact_area_source=src, faces_in_contact=n_contact,
                        max_face_id=max_face, pressure_p95=p95, smoothness=smooth)


def _match_block(log: LogData, t: float, index: int, n_states: int) -> int | None:
    times = log.times
    if times.size == 0:
        return None
    tol = 1e-5 * max(1.0, abs(t))
    j = int(np.argmin(np.abs(times - t)))
    if abs(times[j] - t) <= tol:
        return j
    if times.size == n_states:
        return index
    return None


def _reactions(logfiles: Mapping[str, LogData], t: float, index: int, n_states: int,
               plot: PlotFile, state: int, held: Sequence[str],
               materials: Sequence[str] = ()) -> list[ReactionStats]:
    """Reactions on held node sets and on rigid bodies (``rigid_body_data`` ``Fx;Fy;Fz``,
    named by their material), each set listed once.

    A reaction is the force of the support on the body (N). A node set's comes from its
    logfile (``Rx;Ry;Rz``, FEBio's residual at the fixed degrees of freedom), else from the
    plot file's ``reaction forces``, which FEBio stores with the opposite sign (the nodal
    loads it sets to minus that residual, ``FESolidSolver2``) and which is turned here.
    """
    out: list[ReactionStats] = []
    for name, log in logfiles.items():
        rigid = log.kind == "rigid_body" and all(log.has(c) for c in ("Fx", "Fy", "Fz"))
        if not rigid and not all(log.has(c) for c in ("Rx", "Ry", "Rz")):
            continue
        j = _match_block(log, t, index, n_states)
        if j is None:
            continue
        block = log.blocks[j]
        if rigid:
            cols = [log.index(c) for c in ("Fx", "Fy", "Fz")]
            for k, mid in enumerate(block.ids.tolist()):
                body = materials[mid - 1] if 0 < mid <= len(materials) else f"rigid body {mid}"
                f = tuple(float(block.values[k, c]) for c in cols)
                out.append(ReactionStats(node_set=body, source=f"{name} (rigid body)",
                                         force=f, n_nodes=0))  # type: ignore[arg-type]
            continue
        f = tuple(float(block.values[:, log.index(c)].sum()) for c in ("Rx", "Ry", "Rz"))
        out.append(ReactionStats(node_set=log.set_name or "(all nodes)", source=name,
                                 force=f, n_nodes=int(block.ids.size)))  # type: ignore[arg-type]
    var = next((v for v in plot.variables("node") if "reaction force" in v), None)
    if var is not None and var in plot.states[state].node_data:
        rf = np.asarray(plot.states[state].node_data[var], dtype=np.float64)
        logged = {r.node_set for r in out}
        for ns in dict.fromkeys(held):  # a set held in x, y and z is listed once
            idx = plot.mesh.node_sets.get(ns)
            if idx is None or rf.shape[1] < 3 or ns in logged:
                continue
            f = tuple(-float(v) for v in rf[idx, :3].sum(axis=0))
            out.append(ReactionStats(node_set=ns, source=f"plot:{var}", force=f,  # type: ignore[arg-type]
                                     n_nodes=int(idx.size)))
    return out


def summarise(plot: PlotFile, *, info=None, logfiles: Mapping[str, LogData] | None = None,
              run: Mapping | None = None, states: Sequence[int] | None = None,
              peak_ratio_limit: float = PEAK_RATIO_LIMIT,
              jump_ratio_limit: float = JUMP_RATIO_LIMIT) -> ResultsSummary:
    """Summarise a plot file (and the run's logfiles) per state.

    Parameters
    ----------
    plot : PlotFile
    info : FebInfo, optional
        From :func:`cargen_fe.febio.febfile.read_feb_info`: tells which surfaces
        articulate and which node sets are held. Without it every surface with contact
        pressure counts as articulating.
    logfiles : mapping of str to LogData, optional
        Logfile data (for ``Rx;Ry;Rz``).
    run : mapping, optional
        :meth:`RunOutcome.to_dict` of the run, kept on the summary.
    states : sequence of int, optional
        State indices into ``plot.states`` to summarise (default: all).
    peak_ratio_limit, jump_ratio_limit : float
        Thresholds of the spurious-peak flag.

    Returns
    -------
    ResultsSummary
    """
    logfiles = logfiles or {}
    mesh = plot.mesh
    geos = [_DomainGeometry(d, mesh.nodes) for d in mesh.domains]
    artic = set(info.articulating_surfaces) if info is not None else None
    held = []
    materials: list[str] = []
    if info is not None:
        held = [b.node_set for b in info.boundaries
                if b.node_set and ("zero" in b.type or "prescribed" in b.type or
                                   "fix" in b.type)]
        materials = [name for name, _ in info.materials]
    has_stress = "stress" in plot.variables("domain")
    if not has_stress:
        logger.warning("%s: no 'stress' plot variable; no von Mises statistics",
                       plot.path.name)
    pvar = "contact pressure" if "contact pressure" in plot.variables("surface") else None
    avar = "contact area" if "contact area" in plot.variables("surface") else None
    idx = list(range(plot.n_states)) if states is None else [
        i + plot.n_states if i < 0 else i for i in states]
    out_states: list[StateSummary] = []
    notes: list[str] = []
    for i in idx:
        st = plot.states[i]
        disp = st.node_data.get("displacement")
        now = mesh.nodes + np.asarray(disp, np.float64) if disp is not None else mesh.nodes
        dstats = []
        if has_stress:
            per = st.element_data.get("stress", {})
            for geo in geos:
                if geo.dom.name in per:
                    ds = _domain_stats(geo, per[geo.dom.name], disp, peak_ratio_limit,
                                       jump_ratio_limit)
                    if ds is not None:
                        dstats.append(ds)
        sstats = []
        if pvar is not None:
            pdat = st.face_data.get(pvar, {})
            adat = st.face_data.get(avar, {}) if avar else {}
            for surf in mesh.surfaces:
                if surf.name not in pdat and surf.name not in adat:
                    continue
                p = pdat.get(surf.name)
                if artic is not None:
                    is_art = surf.name in artic
                else:
                    is_art = p is not None and bool(np.any(np.asarray(p) > 0))
                sstats.append(_surface_stats(surf, p, adat.get(surf.name), now, is_art))
        reacts = _reactions(logfiles, st.time, i, plot.n_states, plot, i, held, materials)
        out_states.append(StateSummary(index=i, time=st.time, status=st.status,
                                       domains=tuple(dstats), surfaces=tuple(sstats),
                                       reactions=tuple(reacts)))
    if out_states:
        fin = out_states[-1]
        for d in fin.domains:
            if d.spurious_peak:
                notes.append(
                    f"domain {d.domain}: possible spurious stress peak at element "
                    f"{d.max_element_id} (max/p99 = {d.peak_ratio or float('nan'):.2f}, "
                    f"largest neighbour jump/p99 = {d.jump_ratio or float('nan'):.2f})")
        for r in fin.reactions:
            if r.magnitude == 0.0 and info is not None:
                kinds = {b.type for b in info.boundaries if b.node_set == r.node_set}
                if "prescribed displacement" not in kinds:
                    notes.append(
                        f"reaction force on {r.node_set} is 0: FEBio fills Rx;Ry;Rz only for "
                        f"prescribed degrees of freedom; hold these nodes with a prescribed "
                        f"displacement of 0 to measure it")
        if info is not None:
            by_name = {s.surface: s for s in fin.surfaces}
            for c in info.contacts:
                prim, sec = by_name.get(c.primary), by_name.get(c.secondary)
                if (c.articulating and prim is not None and sec is not None
                        and (prim.pressure_max or 0) > 0 and not (sec.pressure_max or 0)):
                    notes.append(
                        f"{c.secondary} shows no contact pressure: it is the secondary surface "
                        f"of the single-pass contact {c.name}, and FEBio reports pressure on the "
                        f"primary ({c.primary}) only; sliding.two_pass = true reports both "
                        f"(twice the constraints: slower, and a less smooth map)")
        for sf in fin.surfaces:
            sm = sf.smoothness
            if sf.articulating and sm is not None and sm.checkerboard:
                notes.append(
                    f"contact pressure on {sf.surface} is not smooth: median jump between "
                    f"neighbouring faces {100 * (sm.jump_median or 0):.0f} % of the mean "
                    f"pressure in contact (limit {100 * JUMP_MEDIAN_LIMIT:.0f} %), peak "
                    f"{sm.peak_ratio or 0:.2f} x the 99th percentile (limit "
                    f"{PEAK_P99_LIMIT:g}), {sm.holes} faces at zero inside the contact zone; "
                    f"peak and area depend on the faces the contact points fell on (with "
                    f"augmented Lagrangian use sliding.smooth_aug = true)")
        if artic and not any(s.articulating for s in fin.surfaces):
            notes.append(f"no contact data on the articulating surfaces "
                         f"({', '.join(sorted(artic))}) in the plot file")
    return ResultsSummary(plot_file=plot.path, model=info.path if info is not None else None,
                          units=plot.units, states=tuple(out_states), run=run,
                          notes=tuple(notes),
                          limits={"peak_ratio": peak_ratio_limit,
                                  "jump_ratio": jump_ratio_limit})
