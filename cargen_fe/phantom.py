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

:func:`shoulder_phantom` is the shoulder's: a spherical humeral head whose articular cap ends
at a neck groove before a tubercle ridge, and a shallow glenoid dish flatter than the head,
tilted off the head's axis (:class:`ShoulderPhantom` has the answers).

Deterministic; the resolution is the target edge length in mm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .joints import get_joint
from .surface import Surface

__all__ = ["HipPhantom", "hip_phantom", "revolve", "revolve_segments", "sphere", "GapPhantom",
           "gap_phantom", "cap_plate", "sacrum_phantom", "ShoulderPhantom", "shoulder_phantom",
           "joint_phantom", "PHANTOM_NOTES"]

#: What each joint's phantom (:func:`joint_phantom`) is, for help texts.
PHANTOM_NOTES = {
    "hip": "a femoral head of radius 24 mm, a 2 mm joint gap, a fovea, an acetabular fossa",
    "shoulder": "a humeral head on a glenoid dish",
}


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
    return _revolve_sampled(_resample(np.asarray(profile, dtype=np.float64), h), h, name)


def revolve_segments(segments: list[np.ndarray], h: float, name: str = "surface") -> Surface:
    """Like :func:`revolve`, but each ``(r, z)`` segment is resampled on its own, so the
    corners between segments stay exact (a plate's rim edges)."""
    parts = [_resample(np.asarray(seg, dtype=np.float64), h) for seg in segments]
    return _revolve_sampled(np.vstack([parts[0], *(q[1:] for q in parts[1:])]), h, name)


def sphere(radius: float, h: float, name: str = "sphere") -> Surface:
    """A sphere about the origin, revolved from a half circle of 60 points
    (:func:`revolve`).

    Parameters
    ----------
    radius : float
        mm.
    h : float
        Target edge length in mm.

    Returns
    -------
    Surface
        Closed and outward oriented, its poles on the z axis.

    Examples
    --------
    >>> s = sphere(10.0, 2.0)
    >>> s.is_closed, round(s.volume / (4 / 3 * np.pi * 1000), 2)
    (True, 0.98)
    """
    t = np.linspace(0.0, np.pi, 60)
    return revolve(np.c_[radius * np.sin(t), radius * np.cos(t)], h, name)


def _revolve_sampled(prof: np.ndarray, h: float, name: str) -> Surface:
    """Revolve a profile already sampled at about ``h`` (first and last point on the axis)."""
    prof = prof.copy()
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


class _Sides:
    """``head`` and ``socket``: a phantom's bones by their role (the class names its fields
    ``HEAD`` and ``SOCKET``)."""

    HEAD: ClassVar[str]
    SOCKET: ClassVar[str]

    @property
    def head(self) -> Surface:
        """The head's bone."""
        return getattr(self, self.HEAD)

    @property
    def socket(self) -> Surface:
        """The socket's bone."""
        return getattr(self, self.SOCKET)


@dataclass(frozen=True)
class HipPhantom(_Sides):
    """The phantom's bones and the numbers tests check against."""

    HEAD: ClassVar[str] = "femur"
    SOCKET: ClassVar[str] = "pelvis"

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
                pelvis_outer_radius: float = 46.0,
                collar: tuple[float, float, float] | None = None) -> HipPhantom:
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

    collar : (z, radius, thickness), optional
        A thin flange around the femoral shaft at height ``z`` reaching out to ``radius``
        (mm), ``thickness`` mm thick: a thin wall, like an iliac wing (for tests of the
        bone mesher).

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
    if collar is not None:
        zc, rc, tc = collar
        top, bot = zc + tc / 2, zc - tc / 2
        a = np.linspace(0.5 * np.pi, -0.5 * np.pi, 9)
        tip = np.c_[rc - tc / 2 + tc / 2 * np.cos(a), zc + tc / 2 * np.sin(a)]
        shaft = np.vstack([[[shaft_radius, z_flare - 10.0], [shaft_radius, top + 1.0],
                            [shaft_radius + 1.0, top]], tip,
                           [[shaft_radius + 1.0, bot], [shaft_radius, bot - 1.0],
                            [shaft_radius, -shaft_end]]])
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


# ----------------------------------------------------------------------------- gap joints
def cap_plate(r_in: float, r_out: float, alpha: float, h: float, name: str) -> Surface:
    """A plate between two concentric spheres about the origin: polar angle 0..``alpha``
    (from +z), a conical rim, triangles of about ``h`` mm with exact rim corners."""
    def arc(radius: float, a0: float, a1: float) -> np.ndarray:
        t = np.linspace(a0, a1, 400)
        return np.c_[radius * np.sin(t), radius * np.cos(t)]

    rim = np.array([[r_out * np.sin(alpha), r_out * np.cos(alpha)],
                    [r_in * np.sin(alpha), r_in * np.cos(alpha)]])
    return revolve_segments([arc(r_out, 0.0, alpha), rim, arc(r_in, alpha, 0.0)], h, name)


@dataclass(frozen=True)
class GapPhantom:
    """Two concentric spherical-cap plates with a gap of known width between them.

    The primary plate's outer sphere (``radius``) faces the secondary plate's inner sphere
    (``radius + gap``); the secondary overhangs the primary, so every primary face of the
    outer sphere lies exactly ``gap`` from the secondary. The gap layer then has, exactly:
    :attr:`area_primary`, :attr:`area_secondary`, thickness ``gap`` and :attr:`volume`.
    """

    primary: Surface
    secondary: Surface
    radius: float
    gap: float
    alpha: float

    @property
    def area_primary(self) -> float:
        """Area of the primary's outer cap (mm^2): 2 pi R^2 (1 - cos alpha)."""
        return float(2 * np.pi * self.radius ** 2 * (1 - np.cos(self.alpha)))

    @property
    def area_secondary(self) -> float:
        """Area of the same cap on the secondary's inner sphere (mm^2)."""
        return float(2 * np.pi * (self.radius + self.gap) ** 2 * (1 - np.cos(self.alpha)))

    @property
    def volume(self) -> float:
        """Volume of the spherical shell sector between them (mm^3)."""
        return float(2 * np.pi / 3 * (1 - np.cos(self.alpha))
                     * ((self.radius + self.gap) ** 3 - self.radius ** 3))

    def torsion_torque(self, shear_modulus: float, angle: float) -> float:
        """Torque (N mm) that turns the secondary by ``angle`` (rad) about z with the primary
        held, the layer linear elastic with ``shear_modulus`` (MPa), both plates rigid.

        Exact elasticity solution between concentric spheres: ``u_phi = (A r + B / r^2)
        sin(theta)`` with ``u = 0`` at ``R`` and ``angle (R + g) sin(theta)`` at ``R + g``
        (the conical rim is traction free), so ``A = angle / (1 - (R / (R + g))^3)`` and
        ``M = 6 pi mu A R^3 (2/3 - cos a + cos^3 a / 3)``.
        """
        r, g, a = self.radius, self.gap, self.alpha
        amp = angle / (1.0 - (r / (r + g)) ** 3)
        return float(6 * np.pi * shear_modulus * amp * r ** 3
                     * (2.0 / 3.0 - np.cos(a) + np.cos(a) ** 3 / 3.0))


def gap_phantom(edge_length: float = 1.5, *, gap: float = 3.0, radius: float = 40.0,
                plate_thickness: float = 6.0, alpha: float = np.radians(30.0),
                overhang: float = np.radians(10.0)) -> GapPhantom:
    """Two offset curved plates with a gap of known width: the gap joints' phantom.

    Parameters
    ----------
    edge_length : float
        Target triangle edge length (mm).
    gap : float
        Width of the joint space (mm).
    radius : float
        Radius of the primary plate's outer sphere (mm).
    plate_thickness : float
        Thickness of each plate (mm).
    alpha : float
        Half-angle (rad) of the primary plate; the secondary spans ``alpha + overhang``.

    Examples
    --------
    >>> ph = gap_phantom(3.0)
    >>> ph.primary.is_closed and ph.secondary.is_closed, round(ph.area_primary)
    (True, 1347)
    """
    prim = cap_plate(radius - plate_thickness, radius, alpha, edge_length, "phantom primary")
    sec = cap_plate(radius + gap, radius + gap + plate_thickness, alpha + overhang,
                    edge_length, "phantom secondary")
    return GapPhantom(prim, sec, radius, gap, alpha)


def sacrum_phantom(edge_length: float = 1.5, *, pelvis_outer_radius: float = 46.0,
                   gap: float = 2.0, thickness: float = 8.0,
                   alpha: float = np.radians(35.0)) -> Surface:
    """A "sacrum" for the hip phantom: a cap plate over the top (+z) of the phantom pelvis's
    outer sphere, ``gap`` mm from it, so the phantom has a sacroiliac-like gap joint of known
    width (the demo's ``--joints all``)."""
    r_in = pelvis_outer_radius + gap
    return cap_plate(r_in, r_in + thickness, alpha, edge_length, "phantom sacrum")


# ----------------------------------------------------------------------------- shoulder
def _bump(u: np.ndarray) -> np.ndarray:
    """``cos^2(pi u / 2)`` on (-1, 1), 0 outside: a smooth bump of half-width 1."""
    return np.where(np.abs(u) < 1.0, np.cos(0.5 * np.pi * u) ** 2, 0.0)


def _tilt(points: np.ndarray, angle: float) -> np.ndarray:
    """Points turned by ``angle`` (rad) about the x axis through the origin."""
    c, s = np.cos(angle), np.sin(angle)
    rot = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return np.asarray(points) @ rot.T


#: The shoulder phantom's plate behind the glenoid face: its mean extra depth (mm), and how
#: much deeper it is at the inferior (-y) and posterior (+x) rim than at the centre (mm).
_BODY_MEAN, _BODY_INFERIOR, _BODY_POSTERIOR = 18.0, 12.0, 5.0
#: The wall next to the face's rim keeps its height over this many mm (the rim's normals do
#: not see the wedge).
_BODY_KEEP = 6.0


def _body_wedge(points: np.ndarray, z_edge: float, height: float, rim: float) -> np.ndarray:
    """The phantom scapula's plate made a wedge: the points behind the face's edge
    (``z > z_edge + _BODY_KEEP``) keep their fraction of the plate's ``height``, which grows
    linearly toward the inferior (-y) and the posterior (+x) rim, so that the bone's
    farthest point is inferior and its surface lies posterior of the glenoid, as on a
    scapula (a right one: lateral -z, superior +y, anterior -x before the tilt)."""
    p = np.array(points, dtype=np.float64)
    keep = z_edge + _BODY_KEEP
    behind = p[:, 2] > keep + 1e-9
    frac = (p[behind, 2] - keep) / (height - _BODY_KEEP)
    h = (height - _BODY_KEEP + _BODY_INFERIOR * (-p[behind, 1] / rim)
         + _BODY_POSTERIOR * (p[behind, 0] / rim))
    p[behind, 2] = keep + frac * h
    return p


@dataclass(frozen=True)
class ShoulderPhantom(_Sides):
    """The shoulder phantom's bones and the numbers tests check against (mm, mm^2, rad).

    The head's centre is the origin and its axis +z; the glenoid's axis is +z turned by
    ``tilt`` about the x axis (:attr:`glenoid_axis`).
    """

    HEAD: ClassVar[str] = "humerus"
    SOCKET: ClassVar[str] = "scapula"

    humerus: Surface
    scapula: Surface
    head_radius: float
    gap: float
    neck_angle: float
    glenoid_radius: float
    glenoid_angle: float
    tilt: float
    tubercle: np.ndarray

    @property
    def head_area(self) -> float:
        """The articular cap up to the neck: ``2 pi R^2 (1 - cos neck_angle)``."""
        return float(2 * np.pi * self.head_radius ** 2 * (1 - np.cos(self.neck_angle)))

    @property
    def glenoid_area(self) -> float:
        """The glenoid face: ``2 pi Rg^2 (1 - cos glenoid_angle)``."""
        return float(2 * np.pi * self.glenoid_radius ** 2 * (1 - np.cos(self.glenoid_angle)))

    @property
    def glenoid_extent(self) -> float:
        """The glenoid face's diameter (a circle: both superior-inferior and
        anterior-posterior): ``2 Rg sin glenoid_angle``."""
        return float(2 * self.glenoid_radius * np.sin(self.glenoid_angle))

    @property
    def glenoid_axis(self) -> np.ndarray:
        """(3,) float: unit direction from the head's centre to the glenoid's centre."""
        return _tilt(np.array([[0.0, 0.0, 1.0]]), self.tilt)[0]

    def rim_gap(self) -> float:
        """The bone-to-bone gap at the glenoid's rim (mm): wider than :attr:`gap` at its
        centre, the glenoid being flatter than the head."""
        zc = self.head_radius + self.gap - self.glenoid_radius
        a = self.glenoid_angle
        return float(np.hypot(self.glenoid_radius * np.sin(a),
                              zc + self.glenoid_radius * np.cos(a)) - self.head_radius)


def shoulder_phantom(edge_length: float = 1.5, *, head_radius: float = 24.0,
                     gap: float = 2.0, neck_angle: float = np.radians(80.0),
                     groove_depth: float = 2.5, tubercle_height: float = 3.0,
                     glenoid_radius: float | None = None,
                     glenoid_half_width: float = 15.0, glenoid_depth: float = 8.0,
                     tilt: float = np.radians(30.0), shaft_radius: float = 13.0,
                     shaft_end: float = 70.0) -> ShoulderPhantom:
    """Build the synthetic shoulder.

    Parameters
    ----------
    edge_length : float
        Target triangle edge length (mm).
    head_radius : float
        Humeral head radius (mm; 24 +- 2.1, Iannotti et al. 1992).
    gap : float
        Bone-to-bone gap at the glenoid's centre (mm).
    neck_angle : float
        Polar angle (rad, from the head's axis +z) where the articular cap ends: a groove
        ``groove_depth`` mm deep follows, then a tubercle ridge ``tubercle_height`` mm
        outside the sphere (around the whole head: a ring, the tubercles of the phantom).
    glenoid_radius : float, optional
        Radius of the glenoid's concave face (mm); default the head's radius plus the gap
        plus 8 mm (flatter than the head: the bony glenoid's radius exceeds the head's).
    glenoid_half_width : float
        Radius of the circular glenoid face seen along its axis (mm).
    glenoid_depth : float
        Thickness of the glenoid plate behind the face's centre (mm); the scapula's body
        behind it adds a wedge (:data:`_BODY_MEAN` deep on average, deeper inferiorly and
        posteriorly).
    tilt : float
        The glenoid's axis makes this angle (rad) with the head's.
    shaft_radius, shaft_end : float
        The humeral shaft's radius and its length below the head's centre (mm).

    Returns
    -------
    ShoulderPhantom

    Examples
    --------
    >>> ph = shoulder_phantom(3.0)
    >>> ph.humerus.is_closed and ph.scapula.is_closed
    True
    >>> round(ph.glenoid_extent, 1), round(ph.head_area)
    (30.0, 2991)
    """
    R = head_radius
    # ---------------- humerus: cap, groove, tubercle ridge, then down to the shaft
    ridge = neck_angle + np.radians(22.0)
    end = ridge + np.radians(12.0)
    th = np.linspace(0.0, end, 900)
    groove_c, groove_w = neck_angle + np.radians(7.0), np.radians(7.0)
    rho = (R - groove_depth * _bump((th - groove_c) / groove_w)
           + tubercle_height * _bump((th - ridge) / np.radians(12.0)))
    head = np.c_[rho * np.sin(th), rho * np.cos(th)]
    z_top = head[-1, 1] - 8.0
    neck = _hermite(head[-1], np.array([np.cos(end), -np.sin(end)]) * 10.0,
                    np.array([shaft_radius, z_top]), np.array([0.0, -10.0]))
    shaft = np.array([[shaft_radius, z_top], [shaft_radius, -shaft_end], [0.0, -shaft_end]])
    humerus = revolve(np.vstack([head, neck[1:], shaft[1:]]), edge_length, "phantom humerus")
    rt = R + tubercle_height
    tubercle = np.array([0.0, rt * np.sin(ridge), rt * np.cos(ridge)])

    # ---------------- scapula: a dish whose face is a sphere flatter than the head
    Rg = R + gap + 8.0 if glenoid_radius is None else float(glenoid_radius)
    alpha = float(np.arcsin(glenoid_half_width / Rg))
    zc = R + gap - Rg  # the face's centre, beyond the head's

    def arc(a0: float, a1: float) -> np.ndarray:
        t = np.linspace(a0, a1, 300)
        return np.c_[Rg * np.sin(t), zc + Rg * np.cos(t)]

    rim = glenoid_half_width
    face = arc(0.0, alpha)
    z_edge = float(face[-1, 1])
    # the plate behind the face is revolved at its mean height, then made a wedge
    # (:func:`_body_wedge`): deeper inferiorly and posteriorly, as the scapula's body lies
    z_back = R + gap + glenoid_depth + _BODY_MEAN
    height = z_back - z_edge
    wall = np.array([face[-1], [rim, z_back]])
    back = np.array([[rim, z_back], [0.0, z_back]])
    dish = revolve_segments([face, wall, back], edge_length, "phantom scapula")
    body = _body_wedge(dish.points, z_edge, height, rim)
    scapula = Surface(_tilt(body, tilt), dish.faces, dish.name)
    return ShoulderPhantom(humerus, scapula, R, gap, float(neck_angle), float(Rg), alpha,
                           float(tilt), tubercle)


def joint_phantom(joint: str, edge_length: float = 1.5) -> dict[str, Surface]:
    """A joint's phantom bones (:data:`PHANTOM_NOTES`) by the joint's bone names, the head's
    bone first.

    Examples
    --------
    >>> list(joint_phantom("shoulder", 3.0))
    ['humerus', 'scapula']
    """
    j = get_joint(joint)
    ph = _PHANTOMS[j.name](edge_length)
    return {j.head.bone: ph.head, j.socket.bone: ph.socket}


#: The phantom of each joint preset (:func:`joint_phantom`).
_PHANTOMS: dict[str, Callable[[float], _Sides]] = {"hip": hip_phantom,
                                                  "shoulder": shoulder_phantom}
