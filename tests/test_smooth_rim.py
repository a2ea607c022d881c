"""The smooth rim: a surface cut along the zero set of a field (closed, manifold, conforming,
on the input surface), the smoothed rim of a region (area kept, staircase gone, triangles and
wedges well shaped) and the hip chain with it (checked with libigl)."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import check_joint_geometry, icosphere, igl_manifold, phantom, phantom_cartilage

from cargen_fe.cartilage.generate import generate_cartilage
from cargen_fe.cartilage.params import CartilageParams
from cargen_fe.config import override
from cargen_fe.errors import GeometryError, InputError
from cargen_fe.geometry.distance import SurfaceDistance
from cargen_fe.geometry.level_cut import level_cut
from cargen_fe.geometry.regions import (
    largest_component,
    manifold_region,
    pinch_edges,
    pinch_vertices,
    remove_ears,
)
from cargen_fe.geometry.rim import area_above, rim_smoothness, smooth_rim_cut
from cargen_fe.geometry.triangles import triangle_angles
from cargen_fe.meshing.layered import layered_cartilage
from cargen_fe.meshing.quality import quality_report
from cargen_fe.surface import Surface


def _sound(s: Surface) -> None:
    assert s.is_closed and s.is_consistently_oriented
    assert s.is_edge_manifold and s.is_vertex_manifold
    assert igl_manifold(s)
    assert s.face_areas.min() > 0


def _staircase(s: Surface, keep) -> np.ndarray:
    """A region of whole triangles, cleaned as the generator cleans its footprints."""
    return manifold_region(s, largest_component(s, remove_ears(s, keep)))


# ----------------------------------------------------------------------------- level cut
def test_a_plane_cuts_a_sphere_into_a_conforming_closed_surface():
    s = icosphere(20.0, 4)
    cut = level_cut(s, s.points[:, 2] - 7.3)
    c = cut.surface
    _sound(c)
    # the moved vertices slide along edges of the input, the new ones lie on edges between
    # them: on the input surface, or a chord's sag away from it
    assert SurfaceDistance(s)(c.points[cut.moved])[0].max() < 1e-9
    assert SurfaceDistance(s)(c.points)[0].max() < 0.02
    assert abs(c.volume / s.volume - 1) < 1e-3
    z = c.face_centroids[:, 2]
    assert np.all(z[cut.inside] > 7.3 - 1e-9) and np.all(z[~cut.inside] < 7.3 + 1e-9)
    # every face lies in (or, around a moved vertex, close to) its parent
    par = cut.parent
    assert np.all(np.einsum("ij,ij->i", c.face_normals, s.face_normals[par]) > 0.9)
    still = ~np.isin(s.faces, cut.moved).any(axis=1)  # parents no moved vertex reshaped
    assert np.allclose(np.bincount(par, weights=c.face_areas)[still], s.face_areas[still])
    # snapping leaves no sliver
    assert triangle_angles(c.points, c.faces).min() > 12.0
    assert len(cut.moved) and cut.displacement.max() <= 0.4 * s.edge_lengths.max() + 1e-9


def test_a_level_cut_refuses_a_wrong_field():
    s = icosphere(1.0, 1)
    with pytest.raises(GeometryError, match="one value per vertex"):
        level_cut(s, np.zeros(3))


def test_area_above_is_exact_for_a_linear_field():
    s = Surface(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), np.array([[0, 1, 2]]))
    x = s.points[:, 0]
    for level in (0.25, 0.5, 0.75):
        assert area_above(s, x, level) == pytest.approx(0.5 * (1 - level) ** 2)
        assert area_above(s, -x, -level) == pytest.approx(0.5 - 0.5 * (1 - level) ** 2)


# ----------------------------------------------------------------------------- rim cut
@pytest.mark.parametrize("edge", [1.5, 2.5])
def test_the_smooth_rim_keeps_the_area_and_loses_the_staircase(edge):
    s = phantom(edge).femur
    c = s.face_centroids
    region = _staircase(s, (c[:, 0] + 0.6 * c[:, 1] > 6.0) & (c[:, 2] > -10.0))
    before = rim_smoothness(s, region)
    cut = smooth_rim_cut(s, region, 2.0)
    _sound(cut.surface)
    after = rim_smoothness(cut.surface, cut.region)
    assert abs(cut.area_after / cut.area_before - 1) < 0.005
    assert after.loops == before.loops == 1
    assert before.reentrant >= 5 and after.reentrant == 0
    assert after.zigzag_per_cm < 0.25 * before.zigzag_per_cm
    assert after.turning_p95 < 0.5 * before.turning_p95
    assert len(pinch_vertices(cut.surface, cut.region)) == 0
    assert len(pinch_edges(cut.surface, cut.region)) == 0
    # the cut bone is the input bone, finer where it was cut
    assert SurfaceDistance(s)(cut.surface.points)[0].max() < 0.02
    assert abs(cut.surface.volume / s.volume - 1) < 5e-4
    changed = np.flatnonzero(np.isin(cut.surface.faces, np.r_[cut.moved, np.arange(
        s.n_points, cut.surface.n_points)]).any(axis=1))
    assert triangle_angles(cut.surface.points, cut.surface.faces[changed]).min() > 12.0


def test_a_hole_in_the_region_is_kept():
    """The fovea's hole in the femoral cartilage must survive the smoothing."""
    s = icosphere(24.0, 4)
    z = s.face_centroids[:, 2]
    region = _staircase(s, (z > 0.0) & (z < 23.0))
    cut = smooth_rim_cut(s, region, 2.0)
    assert rim_smoothness(s, region).loops == rim_smoothness(cut.surface, cut.region).loops == 2
    assert abs(cut.area_after / cut.area_before - 1) < 0.005


@pytest.mark.parametrize("edge", [2.0, 3.0])
def test_a_pinhole_is_filled_and_cuts_no_sliver(edge):
    """A one-face hole in a footprint (what is left of a pinch made manifold) is smaller
    than the smoothing: it is filled rather than cut into a loop of slivers, and the fovea's
    hole of the same footprint is kept."""
    from defect_bones import vertex_pinch

    from cargen_fe.geometry.regions import manifold_region

    s = phantom(edge).femur
    c = s.face_centroids
    polar = np.degrees(np.arccos(c[:, 2] / np.linalg.norm(c, axis=1)))
    region = manifold_region(s, (polar > 20) & (polar < 110))
    a = np.radians(70.0)
    pinched, _ = vertex_pinch(s, region, 24.0 * np.array([np.sin(a), 0, np.cos(a)]))
    holed = manifold_region(s, pinched)
    assert rim_smoothness(s, holed).loops == 3  # the outer rim, the fovea, the pinhole
    cut = smooth_rim_cut(s, holed, 2.0)
    assert cut.info["pinholes_filled"] == 1
    assert rim_smoothness(cut.surface, cut.region).loops == 2
    assert triangle_angles(cut.surface.points, cut.surface.faces[cut.region]).min() > 12.0
    assert "pinholes_filled" not in smooth_rim_cut(s, region, 2.0).info


def test_wedges_on_the_cut_triangles_pass_the_gate():
    s = phantom(2.0).femur
    c = s.face_centroids
    region = _staircase(s, c[:, 0] - 0.3 * c[:, 2] > 4.0)
    cut = smooth_rim_cut(s, region, 2.0)
    sub, vid = cut.surface.submesh(np.flatnonzero(cut.region))
    n = cut.surface.vertex_normals[vid]
    part = layered_cartilage(sub.points, sub.points + 0.1 * n, sub.faces, 3)
    rep = quality_report(part)
    assert rep.passed and rep.metrics["scaled_jacobian"].min > 0.3


def test_a_closed_or_empty_region():
    s = icosphere(5.0, 2)
    whole = np.ones(s.n_faces, dtype=bool)
    cut = smooth_rim_cut(s, whole, 2.0)
    assert cut.surface is s and cut.region.all()
    with pytest.raises(GeometryError, match="empty"):
        smooth_rim_cut(s, ~whole, 2.0)


# ----------------------------------------------------------------------------- the hip
def test_the_hip_chain_with_and_without_the_smooth_rim():
    hip = phantom_cartilage(2.0)  # the default: smooth rims
    ph = phantom(2.0)
    flat = generate_cartilage(ph.femur, ph.pelvis,
                              override(CartilageParams(), {"rim.smooth": False}))
    check_joint_geometry(hip)
    for bone in hip.bones.values():
        _sound(bone)
    for c, c0 in ((hip.head, flat.head), (hip.socket, flat.socket)):
        _sound(c.closed_surface)
        assert c.bone is hip.bone_of(c.name)
        assert abs(c.base_surface.area / c0.base_surface.area - 1) < 0.02, c.name
        rim = c.info["rim"]
        assert rim["after"]["reentrant"] == 0 and rim["after"]["loops"] == rim["before"]["loops"]
        assert c.thickness[c.rim_vertices].max() <= CartilageParams().head.rim_thickness + 1e-12
    assert "smooth_rim" in hip.measures_dict() and "smooth_rim" not in flat.measures_dict()
    femur, flat_femur = hip.bones["femur"], flat.bones["femur"]
    assert femur.n_faces >= flat_femur.n_faces and femur is not flat_femur


def test_rim_parameters_are_checked():
    with pytest.raises(InputError, match="rim.snap"):
        override(CartilageParams(), {"rim.snap": 0.7})
    with pytest.raises(InputError, match="rim.smoothing"):
        override(CartilageParams(), {"rim.smoothing": 0.0})
    assert CartilageParams.paper().rim.smooth is False
