"""Checks before a solve: what makes FEBio fail or lie, caught on the Parts.

- inverted elements (negative Jacobian at a corner; FEBio stops with "negative jacobian"),
- contact surfaces that are not outward boundary faces of their part (FEBio's contact then
  pushes the wrong way or finds nothing),
- initial cartilage-cartilage penetration (top vertices of one cartilage inside the other's
  closed boundary, by winding number),
- a prescribed displacement large against the cartilage stack under it.

:func:`presolve_checks` returns a list of :class:`~cargen_fe.febio.validate.Problem` (errors
and warnings, ``line`` None) and logs the warnings. The mesh helpers here (corner Jacobians,
FEBio's auto penalty) are shared with the writer.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np

from ..part import Part
from ..topology import boundary_faces, cell_corners, match_triangles
from .validate import Problem

__all__ = [
    "presolve_checks",
    "check_inverted",
    "check_surface_orientation",
    "check_penetration",
    "check_displacement",
    "corner_jacobians",
    "facet_auto_penalty",
]

log = logging.getLogger(__name__)

# ---------------------------------------------------------------------------- mesh helpers
def corner_jacobians(points: np.ndarray, cells: np.ndarray, cell_type: str) -> np.ndarray:
    """Determinants of the element Jacobian at each corner, up to a positive factor.

    Parameters
    ----------
    points : (n, 3) float
    cells : (k, c) int
    cell_type : {"tet4", "penta6", "hex8"}

    Returns
    -------
    (k, m) float
        m = 1 (tet4: six times the signed volume), 6 (penta6) or 8 (hex8). A cell is valid
        in FEBio only when all are positive. For penta6 FEBio's node order is bottom
        triangle 0, 1, 2 counter-clockwise seen from the top triangle 3, 4, 5 (3 above 0):
        FEBio's shape functions give ``dX/dr = x1 - x0``, ``dX/ds = x2 - x0`` on the bottom
        and ``dX/dt`` along the vertical edges, so this convention is positive in FEBio.
    """
    p = np.asarray(points, dtype=np.float64)
    c = np.asarray(cells, dtype=np.int64)

    def det(a, b, d):
        return np.einsum("ij,ij->i", np.cross(a, b), d)

    if cell_type == "tet4":
        x = p[c]
        return det(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], x[:, 3] - x[:, 0])[:, None]
    if cell_type == "penta6":
        x = p[c]
        nb = np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
        nt = np.cross(x[:, 4] - x[:, 3], x[:, 5] - x[:, 3])
        out = np.empty((len(c), 6))
        for k in range(3):
            e = x[:, k + 3] - x[:, k]
            out[:, k] = np.einsum("ij,ij->i", nb, e)
            out[:, k + 3] = np.einsum("ij,ij->i", nt, e)
        return out
    if cell_type == "hex8":
        x = p[c]
        out = np.empty((len(c), 8))
        for j, (o, r, s, t) in enumerate(cell_corners("hex8")):
            out[:, j] = det(x[:, r] - x[:, o], x[:, s] - x[:, o], x[:, t] - x[:, o])
        return out
    raise ValueError(f"unknown cell type {cell_type!r}")


def _local_volumes(part: Part) -> np.ndarray:
    """Signed volumes by tetrahedral decomposition (local helper)."""
    p, c = part.points, part.cells
    if part.cell_type == "tet4":
        return corner_jacobians(p, c, "tet4")[:, 0] / 6.0
    if part.cell_type == "penta6":
        tets = [(0, 1, 2, 3), (1, 2, 3, 4), (2, 3, 4, 5)]
    else:
        tets = [(0, 1, 3, 4), (1, 2, 3, 6), (1, 3, 4, 6), (1, 4, 5, 6), (3, 4, 6, 7)]
    vol = np.zeros(len(c))
    for t in tets:
        vol += corner_jacobians(p, c[:, list(t)], "tet4")[:, 0] / 6.0
    return vol


def facet_auto_penalty(part: Part, tris: np.ndarray, E: float, v: float) -> np.ndarray:
    """FEBio's auto penalty of each facet: M A / V (N/mm^3).

    M = E (1 - v) / ((1 + v)(1 - 2 v)) is the P-wave modulus (the normal stiffness FEBio
    derives from the material tangent at rest), A the facet area and V the volume of the
    element the facet belongs to. Facets that are not element faces get NaN.
    """
    tris = np.asarray(tris, dtype=np.int64)
    faces, owner = boundary_faces(part.cells, part.cell_type, part.n_points)
    idx, _ = match_triangles(tris, faces, part.n_points)
    p = part.points
    area = 0.5 * np.linalg.norm(np.cross(p[tris[:, 1]] - p[tris[:, 0]],
                                         p[tris[:, 2]] - p[tris[:, 0]]), axis=1)
    vol = np.abs(_local_volumes(part))
    m = E * (1 - v) / ((1 + v) * (1 - 2 * v))
    out = np.full(len(tris), np.nan)
    ok = idx >= 0
    cv = vol[owner[idx[ok]]]
    out[ok] = np.where(cv > 0, m * area[ok] / np.where(cv > 0, cv, 1.0), np.nan)
    return out


# ---------------------------------------------------------------------------- checks
def check_inverted(part: Part) -> list[Problem]:
    """Errors for cells with a non-positive corner Jacobian or volume."""
    jac = corner_jacobians(part.points, part.cells, part.cell_type)
    vol = _local_volumes(part)
    bad = (jac.min(axis=1) <= 0) | (vol <= 0)
    if not bad.any():
        return []
    ids = np.flatnonzero(bad)
    return [Problem(
        f"part {part.name}: {len(ids)} of {part.n_cells} {part.cell_type} cells are inverted "
        f"or flat (non-positive Jacobian; FEBio stops with a negative jacobian), first cells "
        f"(0-based) {ids[:5].tolist()}, smallest volume {float(vol.min()):.3g} mm^3",
        rule="inverted-elements")]


def check_surface_orientation(part: Part) -> list[Problem]:
    """Errors for surface triangles that are not outward boundary faces of the part."""
    faces, _ = boundary_faces(part.cells, part.cell_type, part.n_points)
    out = []
    for name, tris in part.surfaces.items():
        if not len(tris):
            continue
        idx, same = match_triangles(tris, faces, part.n_points)
        missing = int((idx < 0).sum())
        inward = int(((idx >= 0) & ~same).sum())
        if missing:
            out.append(Problem(
                f"part {part.name}: surface {name}: {missing} of {len(tris)} triangles are not "
                f"boundary faces of the part's cells", rule="surface-orientation"))
        if inward:
            what = "all" if inward == len(tris) else f"{inward} of {len(tris)}"
            out.append(Problem(
                f"part {part.name}: surface {name}: {what} triangles point into the part "
                f"(normals must point out of the part; flip them)", rule="surface-orientation"))
    return out


def _closed_boundary(part: Part) -> tuple[np.ndarray, np.ndarray]:
    faces, _ = boundary_faces(part.cells, part.cell_type, part.n_points, quads="split")
    return part.points, faces


def check_penetration(a: Part, b: Part, surface: str = "top", tol: float = 1e-4,
                      error_depth: float = 0.01) -> list[Problem]:
    """Vertices of ``a``'s ``surface`` inside ``b``'s closed boundary.

    Depths above ``tol`` (mm) are reported: a warning up to ``error_depth`` (mm), an error
    beyond (the initial overlap then loads the contact with a large force in the first step).
    """
    if surface not in a.surfaces or not len(a.surfaces[surface]):
        return []
    import igl

    q_ids = np.unique(a.surfaces[surface])
    q = np.ascontiguousarray(a.points[q_ids])
    vb, fb = _closed_boundary(b)
    if not len(fb):
        return []
    w = np.asarray(igl.fast_winding_number(vb, fb, q))
    inside = w > 0.5
    if not inside.any():
        return []
    d2, _, _ = igl.point_mesh_squared_distance(np.ascontiguousarray(q[inside]), vb, fb)
    depth = np.sqrt(np.asarray(d2))
    deep = depth > tol
    if not deep.any():
        return []
    dmax = float(depth.max())
    sev = "error" if dmax > error_depth else "warning"
    return [Problem(
        f"{a.name} {surface}: {int(deep.sum())} of {len(q_ids)} vertices lie inside "
        f"{b.name} (initial penetration up to {dmax:.4f} mm, mean {float(depth[deep].mean()):.4f} "
        f"mm)", severity=sev, rule="penetration")]


def _thickness(part: Part) -> tuple[np.ndarray, np.ndarray]:
    """Top vertex ids and their distance to the part's base surface."""
    import igl

    top = np.unique(part.surfaces["top"])
    d2, _, _ = igl.point_mesh_squared_distance(np.ascontiguousarray(part.points[top]),
                                               part.points, part.surfaces["base"])
    return top, np.sqrt(np.asarray(d2))


def check_displacement(femur_cart: Part, pelvis_cart: Part, displacement: float,
                       zone: float = 1.0, warn_ratio: float = 0.2) -> list[Problem]:
    """Warn when the push is large against the cartilage stack in the contact zone.

    The stack at a femoral top vertex within ``zone`` mm of the pelvic top surface is its
    femoral thickness + the gap + the pelvic thickness at the nearest pelvic top vertex.
    """
    for p in (femur_cart, pelvis_cart):
        if "top" not in p.surfaces or "base" not in p.surfaces:
            return []
    import igl
    from scipy.spatial import cKDTree

    ftop, tf = _thickness(femur_cart)
    ptop, tp = _thickness(pelvis_cart)
    qf = np.ascontiguousarray(femur_cart.points[ftop])
    g2, _, _ = igl.point_mesh_squared_distance(qf, pelvis_cart.points,
                                               pelvis_cart.surfaces["top"])
    gap = np.sqrt(np.asarray(g2))
    near = gap <= zone
    if not near.any():
        return [Problem(
            f"no femoral cartilage top vertex lies within {zone} mm of the pelvic cartilage: "
            f"the smallest gap is {float(gap.min()):.3f} mm, larger than the contact search "
            f"radius; the cartilages may never touch", severity="warning", rule="displacement")]
    _, nn = cKDTree(pelvis_cart.points[ptop]).query(qf[near])
    stack = tf[near] + gap[near] + tp[nn]
    mean, smin = float(stack.mean()), float(stack.min())
    ratio = displacement / mean if mean > 0 else np.inf
    if ratio <= warn_ratio:
        return []
    return [Problem(
        f"prescribed displacement {displacement:g} mm against a cartilage stack of mean "
        f"{mean:.2f} mm (min {smin:.2f} mm; femoral {float(tf[near].mean()):.2f} + pelvic "
        f"{float(tp[nn].mean()):.2f} mm) in the contact zone: {100 * ratio:.0f} % nominal "
        f"compression (above {100 * warn_ratio:.0f} %); expect slow or failed convergence",
        severity="warning", rule="displacement")]


def presolve_checks(parts: Sequence[Part], scenario=None, *, penetration_tol: float = 1e-4,
                    penetration_error: float = 0.01) -> list[Problem]:
    """Run every pre-solve check on the hip parts; log warnings; return all findings.

    Parameters
    ----------
    parts : sequence of Part
        The model parts (the hip names ``femur_cart``/``pelvis_cart`` enable the
        cartilage-cartilage checks).
    scenario : Scenario, optional
        Gives the displacement for the displacement check (default 1 mm).

    Returns
    -------
    list of Problem
        Errors (``severity == "error"``) mean FEBio will fail or the result is meaningless.

    Examples
    --------
    >>> from cargen_fe.febio.presolve import presolve_checks
    >>> presolve_checks([])
    []
    """
    problems: list[Problem] = []
    by_name = {p.name: p for p in parts}
    for p in parts:
        problems += check_inverted(p)
        problems += check_surface_orientation(p)
    fc, pc = by_name.get("femur_cart"), by_name.get("pelvis_cart")
    if fc is not None and pc is not None:
        problems += check_penetration(fc, pc, tol=penetration_tol, error_depth=penetration_error)
        problems += check_penetration(pc, fc, tol=penetration_tol, error_depth=penetration_error)
        disp = 1.0
        if scenario is not None:  # under force control only the seat is prescribed
            ld = scenario.load
            disp = ld.seat if ld.control == "force" else ld.displacement
        problems += check_displacement(fc, pc, disp)
    for pr in problems:
        if pr.severity == "warning":
            log.warning("pre-solve check: %s", pr.message)
    return problems
