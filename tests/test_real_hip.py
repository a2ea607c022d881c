"""The shared real hip: invariants and closeness to the research code's measures."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from cargen_fe.geometry.distance import SurfaceDistance
from cargen_fe.geometry.intersect import intersecting_pairs, self_intersections

pytestmark = [pytest.mark.slow, pytest.mark.needs_shared]

#: The research code's results on this hip (method.md).
RESEARCH = {"femoral": (5891.0, 0.84), "acetabular": (3122.0, 0.99)}


@functools.lru_cache(maxsize=1)
def _hip(hip_dir_str: str):
    from pathlib import Path

    from cargen_fe.cartilage.generate import generate_hip_cartilage
    from cargen_fe.io import read_surface

    d = Path(hip_dir_str)
    femur, _ = read_surface(d / "lfemur.stl")
    pelvis, _ = read_surface(d / "lpelvis.stl")
    return generate_hip_cartilage(femur, pelvis)


@pytest.fixture(scope="module")
def hip(hip_dir):
    return _hip(str(hip_dir))


def test_measures_close_to_research_code(hip):
    for m in (hip.femoral_measures, hip.acetabular_measures):
        area, mean = RESEARCH[m.name]
        assert abs(m.coverage_area - area) / area < 0.15, (m.name, m.coverage_area)
        assert abs(m.mean_thickness_vertex - mean) / mean < 0.15, (m.name, m.mean_thickness_vertex)
    assert 1500 < hip.contact_area < 2600  # research code: about 2017 mm^2


def test_invariants(hip):
    for c in (hip.femoral, hip.acetabular):
        s = c.closed_surface
        assert s.is_closed and s.is_edge_manifold and s.is_consistently_oriented
        assert s.volume > 0
        assert len(self_intersections(s)) == 0
        d, _, _ = SurfaceDistance(c.bone)(c.base_points)
        assert d.max() <= 1e-9
    cf, ca = hip.femoral.closed_surface, hip.acetabular.closed_surface
    assert len(intersecting_pairs(cf.points, cf.faces, ca.points, ca.faces)) == 0
    import igl

    for me, other in ((hip.femoral, ca), (hip.acetabular, cf)):
        q = np.vstack([me.top_points, me.top_surface.face_centroids])
        assert np.all(igl.fast_winding_number(other.points, other.faces, q) < 0.5)
    assert hip.femoral_measures.rim_loops == 2  # a ring around the fovea, as in the research


def test_same_defaults_on_a_coarser_segmentation(hip, hip_dir):
    """The shared hip decimated to a quarter of its triangles (edges about 2.1 mm on the femur
    and 3.1 mm on the pelvis, coarser than most segmentations) gives the same cartilage with
    the same defaults: widths are in mm, not in triangle layers."""
    import igl

    from cargen_fe.cartilage.generate import generate_hip_cartilage
    from cargen_fe.cleaning import clean_surface

    coarse = []
    for bone in (hip.femur, hip.pelvis):
        v, f, _, _ = igl.decimate(bone.points, bone.faces, bone.n_faces // 4)
        s, _ = clean_surface(v, f, "decimated")
        assert s.mean_edge_length > 1.8
        coarse.append(s)
    low = generate_hip_cartilage(*coarse)
    for a, b in ((hip.femoral_measures, low.femoral_measures),
                 (hip.acetabular_measures, low.acetabular_measures)):
        assert abs(b.coverage_area - a.coverage_area) / a.coverage_area < 0.10, a.name
        assert abs(b.mean_thickness - a.mean_thickness) / a.mean_thickness < 0.15, a.name
    assert low.interface.intersecting_pairs == 0 and low.interface.inside_points == 0
