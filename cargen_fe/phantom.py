"""A synthetic hip phantom with analytic answers: the built-in sample.

Both bones are surfaces of revolution about the z axis, meshed with near-equilateral
triangles of a chosen edge length, so results can be checked against known geometry:

* **Femur**: a spherical head of radius ``head_radius`` centred at the origin, with a fovea
  pit at its top pole; a concave head-neck junction (a sharp drop in mean curvature) at
  polar angle ``neck_angle``; a cylindrical neck, a flare and a shaft stub closed by a flat
  distal cut at ``z = -shaft_end``.
* **Pelvis**: a thick cup whose socket is a sphere of radius ``head_radius + gap`` around the
  same centre (so the joint gap is exactly ``gap`` on the lunate surface), with a deeper
  acetabular fossa at the socket pole, a rounded rim at polar angle ``rim_angle`` and an
  outer spherical surface. The load is applied along -z (pelvis toward femur).

Deterministic; the resolution is the target edge length in mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .surface import Surface

__all__ = ["HipPhantom", "hip_phantom", "revolve"]


def _resample(profile: np.ndarray, h: float) -> np.ndarray:
    """Resample a polyline (r, z) at arc-length spacing close to ``h``."""
    seg = np.linalg.norm(np.diff(profile, axis=0), axis=1)
    s = np.r_[0.0, np.cumsum(seg)]
    n = max(2, int(np.ceil(s[-1] / h)) + 1)
    t = np.linspace(0.0, s[-1], n)
    return np.c_[np.interp(t, s, profile[:, 0]), np.interp(t, s, profile[:, 1])]


def _zip(a: np.ndarray, b: np.ndarray, ang_a: np.ndarray, ang_b: np.ndarray) -> np.ndarray:
    """Triangulate the band between two rings (vertex ids ``a``, ``b``, angles increasing)."""
    na, nb = len(a), len(b)
    ev_ang = []
    ev_kind = []
    if na > 1:
        ev_ang.append(np.r_[ang_a[1:], ang_a[0] + 2 * np.pi])
        ev_kind.append(np.zeros(na, dtype=np.int64))
    if nb > 1:
        ev_ang.append(np.r_[ang_b[1:], ang_b[0] + 2 * np.pi])
        ev_kind.append(np.ones(nb, dtype=np.int64))
    ang = np.concatenate(ev_ang)
    kind = np.concatenate(ev_kind)
    order = np.argsort(ang, kind="stable")
    kind = kind[order]
    i = np.cumsum(kind == 0) - (kind == 0)  # A-events before this one
    j = np.cumsum(kind == 1) - (kind == 1)
    tri = np.where(
        (kind == 0)[:, None],
        np.c_[a[i % na], a[(i + 1) % na], b[j % nb]],
        np.c_[a[i % na], b[(j + 1) % nb], b[j % nb]],
    )
    return np.asarray(tri)


def revolve(profile: np.ndarray, h: float, name: str = "surface") -> Surface:
    """Surface of revolution of a profile about the z axis.

    Parameters
    ----------
    profile : (k, 2) float
        ``(r, z)`` polyline from one pole (``r = 0``) to the other.
    h : float
        Target edge length in mm.

    Returns
    -------
    Surface
        Closed and outward oriented.
    """
    prof = _resample(np.asarray(profile, dtype=np.float64), h)
    prof[0, 0] = prof[-1, 0] = 0.0
    pts = []
    rings = []
    angles = []
    start = 0
    for i, (r, z) in enumerate(prof):
        n = 1 if r < 1e-9 else max(3, int(round(2 * np.pi * r / h)))
        off = 0.5 * (i % 2)
        th = 2 * np.pi * (np.arange(n) + off) / n
        pts.append(np.c_[r * np.cos(th), r * np.sin(th), np.full(n, z)])
        rings.append(np.arange(start, start + n))
        angles.append(th)
        start += n
    faces = np.vstack([_zip(rings[i], rings[i + 1], angles[i], angles[i + 1])
                       for i in range(len(rings) - 1)])
    points = np.vstack(pts)
    s = Surface(points, faces, name)
    if s.volume < 0:
        s = Surface(points, faces[:, ::-1], name)
    return s


def _hermite(p0, t0, p1, t1, n=200):
    s = np.linspace(0, 1, n)[:, None]
    h00 = 2 * s**3 - 3 * s**2 + 1
    h10 = s**3 - 2 * s**2 + s
    h01 = -2 * s**3 + 3 * s**2
    h11 = s**3 - s**2
    return h00 * p0 + h10 * t0 + h01 * p1 + h11 * t1


@dataclass(frozen=True)
class HipPhantom:
    """The phantom's bones and the numbers tests check against."""

    femur: Surface
    pelvis: Surface
    head_radius: float
    gap: float
    neck_angle: float
    fovea_angle: float
    fossa_angle: float
    rim_angle: float


def hip_phantom(edge_length: float = 1.5, *, head_radius: float = 24.0, gap: float = 2.0,
                neck_angle: float = np.radians(130.0), fovea_angle: float = np.radians(25.0),
                fovea_depth: float = 5.0, fossa_angle: float = np.radians(28.0),
                fossa_depth: float = 4.0, rim_angle: float = np.radians(92.0),
                neck_radius: float = 13.0, shaft_radius: float = 16.0, shaft_end: float = 80.0,
                pelvis_outer_radius: float = 46.0) -> HipPhantom:
    """Build the synthetic hip.

    Parameters
    ----------
    edge_length : float
        Target triangle edge length (mm): the resolution.
    head_radius : float
        Femoral head radius (mm).
    gap : float
        Bone-to-bone gap on the lunate surface (mm); the cartilage there is ``gap / 2`` each.
    neck_angle : float
        Polar angle (rad, from +z) of the head-neck junction.
    fovea_angle, fovea_depth : float
        Angular radius (rad) and depth (mm) of the fovea pit at the head's pole.
    fossa_angle, fossa_depth : float
        Angular radius (rad) and extra depth (mm) of the acetabular fossa.
    rim_angle : float
        Polar angle (rad) of the acetabular rim.

    Returns
    -------
    HipPhantom

    Examples
    --------
    >>> ph = hip_phantom(3.0)
    >>> ph.femur.is_closed and ph.pelvis.is_closed
    True
    """
    R = head_radius
    # ---------------- femur profile, from the head pole down to the distal cut
    th = np.linspace(0.0, neck_angle, 400)
    rho = np.full_like(th, R)
    pit = th < fovea_angle
    rho[pit] -= fovea_depth * np.cos(0.5 * np.pi * th[pit] / fovea_angle) ** 2
    head = np.c_[rho * np.sin(th), rho * np.cos(th)]
    tan0 = np.array([np.cos(neck_angle), -np.sin(neck_angle)])
    z_neck = head[-1, 1] - 8.0
    p_neck = np.array([neck_radius, z_neck])
    scale = np.linalg.norm(p_neck - head[-1]) * 1.2
    fillet = _hermite(head[-1], tan0 * scale, p_neck, np.array([0.0, -1.0]) * scale)
    z_flare = z_neck - 18.0
    neck = np.array([[neck_radius, z_neck], [neck_radius, z_flare]])
    flare = _hermite(np.array([neck_radius, z_flare]), np.array([0.0, -10.0]),
                     np.array([shaft_radius, z_flare - 10.0]), np.array([0.0, -10.0]))
    shaft = np.array([[shaft_radius, z_flare - 10.0], [shaft_radius, -shaft_end]])
    cap = np.array([[shaft_radius, -shaft_end], [0.0, -shaft_end]])
    femur_prof = np.vstack([head, fillet[1:], neck[1:], flare[1:], shaft[1:], cap[1:]])
    femur = revolve(femur_prof, edge_length, "phantom femur")

    # ---------------- pelvis profile: socket pole -> socket -> rim -> outer surface -> pole
    Rs = R + gap
    th = np.linspace(0.0, rim_angle, 400)
    rho = np.full_like(th, Rs)
    fos = th < fossa_angle
    rho[fos] += fossa_depth * np.cos(0.5 * np.pi * th[fos] / fossa_angle) ** 2
    socket = np.c_[rho * np.sin(th), rho * np.cos(th)]
    Ro = pelvis_outer_radius
    lip_end = np.array([Ro * np.sin(rim_angle), Ro * np.cos(rim_angle)])
    t_in = np.array([np.cos(rim_angle), -np.sin(rim_angle)]) * 8.0
    t_out = -np.array([np.cos(rim_angle), -np.sin(rim_angle)]) * 8.0
    lip = _hermite(socket[-1], t_in + np.array([6.0, 0.0]), lip_end, t_out + np.array([6.0, 0]))
    th_o = np.linspace(rim_angle, 0.0, 400)
    outer = np.c_[Ro * np.sin(th_o), Ro * np.cos(th_o)]
    pelvis_prof = np.vstack([socket, lip[1:], outer[1:]])
    pelvis = revolve(pelvis_prof, edge_length, "phantom pelvis")
    return HipPhantom(femur, pelvis, R, gap, neck_angle, fovea_angle, fossa_angle, rim_angle)
