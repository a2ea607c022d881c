"""Synthetic femur and hemipelvis with known anatomical frames, for the frame tests.

Each bone is a union of closed primitives (spheres, cylinders, flattened cylinders) placed in
an anatomical frame (x lateral, y anterior, z superior; a right bone), then moved into "scan"
coordinates by a rotation ``R`` and mirrored for a left bone. The frame algorithms use face
centroids and areas only, so overlapping primitives are fine.
"""

from __future__ import annotations

import numpy as np

from cargen_fe.phantom import revolve, sphere
from cargen_fe.surface import Surface


def _merge(parts: list[Surface], name: str) -> Surface:
    pts, faces, off = [], [], 0
    for s in parts:
        pts.append(s.points)
        faces.append(s.faces + off)
        off += s.n_points
    return Surface(np.vstack(pts), np.vstack(faces), name)


def _place(s: Surface, axis: np.ndarray, origin: np.ndarray, scale=(1.0, 1.0, 1.0)) -> Surface:
    """``s`` (built about +z) scaled, its +z turned onto ``axis``, moved to ``origin``."""
    p = s.points * np.asarray(scale)
    z = np.asarray(axis, float) / np.linalg.norm(axis)
    a = np.cross([0.0, 0.0, 1.0], z)
    if np.linalg.norm(a) < 1e-9:
        rot = np.eye(3) if z[2] > 0 else np.diag([1.0, -1.0, -1.0])
    else:
        a /= np.linalg.norm(a)
        t = np.arccos(np.clip(z[2], -1, 1))
        k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        rot = np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * (k @ k)
    return Surface(p @ rot.T + origin, s.faces, s.name)


def cylinder(r: float, length: float, h: float) -> Surface:
    """A closed cylinder from z = 0 to z = length."""
    return revolve(np.array([[0, 0], [r, 0], [r, length], [0, length]]), h)


def rotation(deg_x: float, deg_y: float, deg_z: float) -> np.ndarray:
    ax, ay, az = np.radians([deg_x, deg_y, deg_z])
    rx = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    ry = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    rz = np.array([[np.cos(az), -np.sin(az), 0], [np.sin(az), np.cos(az), 0], [0, 0, 1]])
    return rz @ ry @ rx


def to_scan(s: Surface, rot: np.ndarray, side: str, shift=(0.0, 0.0, 0.0)) -> Surface:
    """Anatomical -> scan coordinates: rotate, then mirror x for a left bone."""
    m = np.diag([-1.0 if side == "left" else 1.0, 1.0, 1.0])
    p = s.points @ rot.T @ m + np.asarray(shift)
    f = s.faces if side != "left" else s.faces[:, ::-1]
    return Surface(p, f, s.name)


def points_to_scan(p: np.ndarray, rot: np.ndarray, side: str, shift=(0.0, 0.0, 0.0)) -> np.ndarray:
    m = np.diag([-1.0 if side == "left" else 1.0, 1.0, 1.0])
    return np.asarray(p) @ rot.T @ m + np.asarray(shift)


R_HEAD = 24.0


def femur(h: float = 3.0, *, shaft_length: float = 120.0, condyles: bool = False,
          anteversion: float = 15.0, neck_shaft: float = 130.0) -> tuple[Surface, np.ndarray]:
    """A right femur in its frame (head centre at the origin): the surface and points on the
    head facing the acetabulum (superior-medial)."""
    # the shaft axis passes lateral of the head: neck from the head down-lateral at the
    # neck-shaft angle, turned anteriorly (anteversion: the head lies anterior of the shaft)
    a = np.radians(neck_shaft - 90.0)         # neck direction below horizontal
    v = np.radians(anteversion)
    neck_dir = np.array([np.cos(a) * np.cos(v), -np.cos(a) * np.sin(v), -np.sin(a)])
    neck_len = 45.0
    p1 = neck_dir * neck_len
    parts = [sphere(R_HEAD, h), _place(cylinder(14.0, neck_len, h), neck_dir, np.zeros(3))]
    top = p1 + np.array([0, 0, 20.0])
    parts.append(_place(cylinder(16.0, shaft_length + 20.0, h), [0, 0, -1.0], top))
    if condyles:
        end = top - np.array([0, 0, shaft_length + 20.0])
        # two condyles, posterior of the shaft axis, 25 mm either side of it
        for dx in (-25.0, 25.0):
            parts.append(_place(cylinder(22.0, 30.0, h), [0, 0, 1.0],
                                end + np.array([dx, -12.0, -30.0]), scale=(0.8, 1.2, 1.0)))
    s = _merge(parts, "synthetic femur")
    u = np.random.default_rng(1).normal(size=(800, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    cap = u[(u @ np.array([-0.5, 0.0, 0.85]) / np.linalg.norm([-0.5, 0.0, 0.85])) > 0.4]
    return s, R_HEAD * cap


def hemipelvis(h: float = 3.0) -> tuple[Surface, np.ndarray]:
    """A right hemipelvis in its frame (acetabulum centre at the origin): the surface and
    points on the acetabulum (the lunate surface's sphere, opening lateral, anterior and
    inferior)."""
    rs = R_HEAD + 2.0
    opening = np.array([0.6, 0.35, -0.72])
    opening /= np.linalg.norm(opening)
    parts = [_place(cylinder(rs + 12.0, 18.0, h), -opening, opening * 4.0)]
    # ilium: a flattened cylinder rising from the acetabulum, tilted back and out
    parts.append(_place(cylinder(30.0, 110.0, h), [0.15, -0.2, 1.0], [5.0, -5.0, 20.0],
                        scale=(0.35, 1.6, 1.0)))
    # the anterior superior iliac spine: a knob at the ilium's anterior upper edge
    parts.append(_place(sphere(8.0, h), [0, 0, 1.0], [18.0, 40.0, 95.0]))
    # pubis: from the acetabulum medially, anteriorly and down to the symphysis
    sym = np.array([-75.0, 35.0, -40.0])
    parts.append(_place(cylinder(9.0, float(np.linalg.norm(sym)), h), sym, [0, 0, 0]))
    parts.append(_place(sphere(11.0, h), [0, 0, 1.0], sym + [0, 6.0, 0]))  # pubic tubercle
    # ischium: down and back
    parts.append(_place(cylinder(11.0, 60.0, h), [-0.2, -0.6, -1.0], [0, -10.0, -15.0]))
    s = _merge(parts, "synthetic hemipelvis")
    u = np.random.default_rng(2).normal(size=(800, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    cup = u[u @ opening < -0.2]
    return s, rs * cup
