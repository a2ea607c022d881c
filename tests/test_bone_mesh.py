"""Bone meshing: footprint kept exactly, node sets, child-process safety, real hip (slow)."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest
from helpers import icosphere

from cargen_fe.errors import MeshingError
from cargen_fe.meshing._child import run_in_child
from cargen_fe.meshing.bone import mesh_bone, mesh_bone_detailed
from cargen_fe.meshing.node_sets import (
    against_direction_nodes,
    far_side_nodes,
    long_axis,
    shaft_end_nodes,
)
from cargen_fe.meshing.optimize import improve_tets, tet_q
from cargen_fe.meshing.quality import quality_report
from cargen_fe.surface import Surface
from cargen_fe.topology import boundary_faces, triangle_keys


@pytest.fixture(scope="module")
def femur():
    from cargen_fe.phantom import hip_phantom

    return hip_phantom(2.0).femur  # head radius 24 at the origin, distal cut at z = -80


@pytest.fixture(scope="module")
def pelvis():
    from cargen_fe.phantom import hip_phantom

    return hip_phantom(2.0).pelvis


def fixed_end(bone: Surface) -> dict:
    """The ``fixed`` set of a long bone: its shaft end away from the joint (5 mm)."""
    axis = long_axis(bone.points, bone.faces)
    return {"fixed": lambda pts, c: shaft_end_nodes(pts, c, 5.0, axis=axis)}


def load_top(direction=(0.0, 0.0, -1.0)) -> dict:
    """The ``load`` set of a bone pushed along ``direction``: its far slab against it."""
    return {"load": lambda pts, c: against_direction_nodes(pts, c, direction, 5.0)}


def head_cap(s: Surface, z: float = 12.0) -> np.ndarray:
    c = s.face_centroids
    return np.flatnonzero((c[:, 2] > z) & (np.linalg.norm(c, axis=1) > 20))


@pytest.fixture(scope="module")
def femur_mesh(femur):
    return mesh_bone_detailed(femur, head_cap(femur), "femur_bone", node_sets=fixed_end(femur))


def test_footprint_is_the_bone_faces_bit_for_bit(femur, femur_mesh):
    part = femur_mesh.part
    fp = head_cap(femur)
    tri = part.surfaces["footprint"]
    assert tri.shape == (len(fp), 3)
    assert np.array_equal(part.points[tri], femur.points[femur.faces[fp]])
    assert femur_mesh.footprint_distance == 0.0
    # they are boundary faces of the tets, with normals out of the bone
    n = part.n_points
    bf, _ = boundary_faces(part.cells, "tet4", n)
    assert np.isin(triangle_keys(tri, n), triangle_keys(bf, n)).all()
    nrm = np.cross(part.points[tri[:, 1]] - part.points[tri[:, 0]],
                   part.points[tri[:, 2]] - part.points[tri[:, 0]])
    assert np.all(np.einsum("ij,ij->i", nrm, part.points[tri].mean(axis=1)) > 0)


def test_bone_mesh_quality_and_fixed_set(femur_mesh):
    part = femur_mesh.part
    assert part.cell_type == "tet4" and part.role == "bone"
    rep = quality_report(part)
    assert rep.passed, rep.message()
    fixed = part.node_sets["fixed"]
    z = part.points[:, 2]
    assert len(fixed) > 10
    assert z[fixed].max() <= z.min() + 5.0 + 1e-9  # the distal cut, opposite the head
    assert np.all(np.isin(np.flatnonzero(z < z.min() + 4.0), fixed))
    s = femur_mesh.summary()
    assert s["footprint_distance_mm"] == 0 and s["node_sets"]["fixed"] == len(fixed)
    assert {"tetgen", "improve", "total"} <= set(s["seconds"])


def test_pelvis_load_set(pelvis):
    cap = np.flatnonzero(np.linalg.norm(pelvis.face_centroids, axis=1) < 27)  # the socket
    part = mesh_bone(pelvis, cap, "pelvis_bone", node_sets=load_top(), repair=False)
    load = part.node_sets["load"]
    z = part.points[:, 2]
    assert len(load) > 10 and z[load].min() >= z.max() - 5.0 - 1e-9
    # a custom selector and another load direction
    part2 = mesh_bone(pelvis, cap, "p2", node_sets={
        "side": lambda pts, c: against_direction_nodes(pts, c, (-1.0, 0, 0), 3.0)})
    x = part2.points[:, 0]
    assert x[part2.node_sets["side"]].min() >= x.max() - 3.0 - 1e-9


def test_node_set_functions():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(2000, 3)) * [2, 2, 30]  # long in z
    c, ax = long_axis(pts)
    assert abs(abs(ax[2]) - 1) < 1e-2
    fixed = shaft_end_nodes(pts, np.array([0, 0, 50.0]), 5.0)
    assert pts[fixed, 2].max() <= pts[:, 2].min() + 5 + 1e-9
    fixed2 = shaft_end_nodes(pts, np.array([0, 0, -50.0]), 5.0)
    assert pts[fixed2, 2].min() >= pts[:, 2].max() - 5 - 1e-9
    # far from the joint through the centroid: a joint on the +x side holds the -x end
    box = rng.uniform(-1.0, 1.0, size=(2000, 3)) * [20, 2, 2]
    far = far_side_nodes(box, np.array([30.0, 0, 0]), 1.0)
    assert box[far, 0].max() <= box[:, 0].min() + 1.05 and len(far) > 20
    with pytest.raises(ValueError):
        against_direction_nodes(pts, np.zeros(3), (0, 0, 0))


def test_bad_inputs(femur):
    with pytest.raises(MeshingError, match="outside"):
        mesh_bone(femur, np.array([femur.n_faces]), "femur_bone")
    with pytest.raises(MeshingError, match="empty footprint"):
        mesh_bone(femur, np.array([], dtype=int), "femur_bone")
    with pytest.raises(MeshingError, match="unknown backend"):
        mesh_bone(femur, head_cap(femur), "femur_bone", backend="gmsh")
    opened = Surface(femur.points, femur.faces[1:], "open")
    with pytest.raises(MeshingError, match="not closed"):
        mesh_bone(opened, np.array([0]), "femur_bone")


def test_timeout_becomes_meshing_error(femur):
    t = time.perf_counter()
    with pytest.raises(MeshingError, match=r"femur_bone: TetGen timed out after 0.01 s"):
        mesh_bone(femur, head_cap(femur), "femur_bone", timeout=0.01)
    assert time.perf_counter() - t < 20


def _crash():
    os._exit(7)


def _killed():
    os.kill(os.getpid(), signal.SIGKILL)


def _raise():
    raise ValueError("no tets today")


def _sleep():
    time.sleep(30)


def test_child_crash_error_and_hang():
    with pytest.raises(MeshingError, match=r"p: Tool crashed \(exit code 7\)"):
        run_in_child(_crash, label="p", tool="Tool", timeout=30)
    with pytest.raises(MeshingError, match="killed by signal SIGKILL"):
        run_in_child(_killed, label="p", tool="Tool", timeout=30)
    with pytest.raises(MeshingError, match="p: Tool failed: ValueError: no tets today"):
        run_in_child(_raise, label="p", tool="Tool", timeout=30)
    t = time.perf_counter()
    with pytest.raises(MeshingError, match="timed out after 0.5 s"):
        run_in_child(_sleep, label="p", tool="Tool", timeout=0.5)
    assert time.perf_counter() - t < 10
    assert run_in_child(np.add, 2, 3, label="p", tool="Tool", timeout=30) == 5


def test_tetgen_writes_nothing_in_the_cwd(tmp_path, monkeypatch, femur):
    from cargen_fe.meshing.tetgen_backend import tetrahedralize

    monkeypatch.chdir(tmp_path)
    p = femur.points.copy()
    top = int(np.argmax(p[:, 2]))
    p[top] = [0.0, 0.0, -100.0]  # pulled through the whole bone: TetGen refuses
    # TetGen refuses ("self-intersections") or even aborts (malloc corruption seen here)
    with pytest.raises(MeshingError, match="bad: TetGen (failed|crashed)"):
        tetrahedralize(Surface(p, femur.faces), name="bad", timeout=60)
    assert list(tmp_path.iterdir()) == []


def test_tetgen_max_volume_caps_the_tets():
    from cargen_fe.cells import cell_volumes
    from cargen_fe.meshing.tetgen_backend import TetgenOptions, tetrahedralize

    s = icosphere(10.0, 2, name="ball")
    _, free = tetrahedralize(s, timeout=60)
    nodes, tets = tetrahedralize(s, options=TetgenOptions(max_volume=5.0), timeout=60)
    vol = cell_volumes(nodes, tets, "tet4")
    # TetGen keeps the surface (-Y): a few tets on it stay a little above the limit
    assert np.mean(vol <= 5.0) > 0.99 and vol.max() < 7.5 and len(tets) > 2 * len(free)
    assert vol.sum() == pytest.approx(cell_volumes(*tetrahedralize(s, timeout=60), "tet4").sum())


def test_improve_tets_removes_a_planted_sliver():

    from cargen_fe.meshing.tetgen_backend import tetrahedralize

    s = icosphere(10.0, 1, name="surface")
    nodes, tets = tetrahedralize(s, timeout=60)
    interior = np.setdiff1d(np.arange(len(nodes)), np.unique(s.faces))
    assert len(interior)
    # flatten the star of an interior vertex onto one of its neighbours' planes
    bad = nodes.copy()
    k = interior[0]
    star = tets[np.any(tets == k, axis=1)]
    other = star[0][star[0] != k]
    bad[k] = bad[other].mean(axis=0) + 1e-3 * (bad[k] - bad[other].mean(axis=0))
    q0 = tet_q(bad, tets)
    if q0.min() <= 0:
        pytest.skip("planted vertex inverted a tet")
    p2, t2, rep = improve_tets(bad, tets)
    assert rep.bad_before >= 1 and rep.bad_after == 0
    assert np.array_equal(p2[: s.n_points], s.points)  # surface untouched
    assert tet_q(p2, t2).min() > 0.12 - 1e-9


def test_ftetwild_backend_on_a_sphere():
    pytest.importorskip("pytetwild")
    s = icosphere(10.0, 2, name="ball")
    fp = np.flatnonzero(s.face_centroids[:, 2] > 7)
    res = mesh_bone_detailed(s, fp, "ball", backend="ftetwild", timeout=300)
    part = res.part
    assert quality_report(part).passed
    from cargen_fe.meshing.quality import cell_metrics

    assert np.all(cell_metrics(part.points, part.cells, "tet4")["volume"] > 0)
    assert len(part.surfaces["footprint"]) > 0
    assert 0 <= res.footprint_distance < 0.5  # rebuilt surface: close, not coincident
    assert res.notes


# ----------------------------------------------------------------------------- real hip
def _made_up_footprint(bone: Surface, other: Surface, delta: float) -> np.ndarray:
    """Faces whose barycentre is within ``delta`` of the other bone (step 1 of the method)."""
    import igl

    d2, _, _ = igl.point_mesh_squared_distance(bone.face_centroids, other.points, other.faces)
    return np.flatnonzero(np.sqrt(d2) < delta)


@pytest.fixture(scope="module")
def shared_bones(hip_dir):
    from cargen_fe.io import read_surface

    femur, _ = read_surface(hip_dir / "lfemur.stl")
    pelvis, _ = read_surface(hip_dir / "lpelvis.stl")
    return femur, pelvis


@pytest.mark.slow
@pytest.mark.needs_shared
@pytest.mark.parametrize("which", ["femur", "pelvis"])
def test_shared_hip_bone(shared_bones, which):
    femur, pelvis = shared_bones
    bone, other, delta = (femur, pelvis, 4.2) if which == "femur" else (pelvis, femur, 3.0)
    fp = _made_up_footprint(bone, other, delta)
    assert len(fp) > 1000
    t = time.perf_counter()
    res = mesh_bone_detailed(bone, fp, f"{which}_bone",
                             node_sets=fixed_end(bone) if which == "femur" else load_top())
    dt = time.perf_counter() - t
    part = res.part
    rep = quality_report(part)
    assert rep.passed, rep.message()
    assert res.footprint_distance == 0.0
    assert np.array_equal(part.points[part.surfaces["footprint"]], bone.points[bone.faces[fp]])
    assert res.repair.intersections_after == 0
    assert part.n_cells < 400_000
    assert part.node_sets["fixed" if which == "femur" else "load"].size > 50
    assert dt < 60, f"{dt:.1f} s"


# ----------------------------------------------------------------------------- defect bones
def _defects():
    from defect_bones import collared, crossing_sheets, fold, needles_and_caps, twisted_patch

    s = collared(2.0).femur
    return {"thin crossing": crossing_sheets(s, [24, 0, -49], 4.0, 3.5),
            "crossing sheets": crossing_sheets(s, [24, 0, -49], 7.0, 4.0),
            "tangential fold": fold(s, np.array([16, 0, -70.0]), 1.8)[0],
            "twisted patch": twisted_patch(s, [16, 0, -70]),
            "needles and caps": needles_and_caps(s, [0, 16, -70])}


@pytest.mark.parametrize("defect", ["thin crossing", "crossing sheets", "tangential fold",
                                    "twisted patch", "needles and caps"])
def test_defect_bones_mesh_and_pass_the_gate(defect):
    """Full resolution (the bone as segmented): repair + TetGen + optimiser + retries."""
    from defect_bones import collared_footprint

    from cargen_fe.meshing.quality import failing_cells

    bone = _defects()[defect]
    fp = collared_footprint(2.0)
    res = mesh_bone_detailed(bone, fp, "femur_bone", node_sets=fixed_end(bone))
    part = res.part
    assert len(failing_cells(part.points, part.cells, "tet4")) == 0
    fp_nodes = part.points[part.surfaces["footprint"]]
    assert np.array_equal(fp_nodes, bone.points[bone.faces[fp]])


def test_retries_remove_tets_below_the_gate():
    """The thin crossing: repaired, the two sheets nearly touch (0.02 mm) and TetGen leaves
    6 tets below the gate; finer triangles there make it worse (the refinement is not used),
    the retry fairs the spot and passes."""
    from defect_bones import collared_footprint

    from cargen_fe.meshing.quality import failing_cells

    bone = _defects()["thin crossing"]
    fp = collared_footprint(2.0)
    once = mesh_bone_detailed(bone, fp, "femur_bone", retries=0)
    assert len(failing_cells(once.part.points, once.part.cells, "tet4")) > 0
    assert once.attempts == 2 and not once.refines  # the refinement tried, not used
    assert any("not used" in n for n in once.notes)
    res = mesh_bone_detailed(bone, fp, "femur_bone")
    assert res.attempts == 3 and any("retry 1 of 3" in n for n in res.notes)
    assert len(failing_cells(res.part.points, res.part.cells, "tet4")) == 0
    assert 0 < res.surface_moved < 3.0
    assert res.summary()["attempts"] == 3


@pytest.mark.slow
def test_a_wall_thinner_than_its_triangles_passes_the_gate_on_a_finer_surface():
    """A 0.45 mm collar at 1.5 mm triangles (the bone as segmented): TetGen and the
    optimiser leave about a hundred flat tets across the wall; the surface is refined there
    (nothing moves, the footprint and its ring untouched) and TetGen passes."""
    from cargen_fe.cartilage.generate import generate_cartilage
    from cargen_fe.cartilage.params import CartilageParams
    from cargen_fe.config import override
    from cargen_fe.meshing.quality import failing_cells
    from cargen_fe.phantom import hip_phantom

    ph = hip_phantom(1.5, collar=(-50.0, 32.0, 0.45))
    jc = generate_cartilage(ph.femur, ph.pelvis,
                            override(CartilageParams(), {"rim.smooth": False}))
    bone, fp = jc.bones["femur"], jc.head.footprint
    res = mesh_bone_detailed(bone, fp, "femur_bone", retries=0, repair=False)
    assert len(failing_cells(res.part.points, res.part.cells, "tet4")) == 0
    assert res.refines and res.refines[0].failing_tets > 50 and res.cavities is None
    assert res.seconds["total"] < 90
    assert res.surface_moved == 0.0
    part = res.part
    assert np.array_equal(part.points[part.surfaces["footprint"]], bone.points[bone.faces[fp]])
    # the bone's surface is the given one, finer: every boundary node on it
    from cargen_fe.geometry.distance import SurfaceDistance
    from cargen_fe.topology import boundary_faces

    bf, _ = boundary_faces(part.cells, "tet4", part.n_points)
    assert SurfaceDistance(bone)(part.points[np.unique(bf)])[0].max() < 1e-9


@pytest.mark.slow
def test_the_last_tet_across_a_thin_wall_goes_with_its_cavity_optimised():
    """A 0.7 mm collar at 3 mm triangles (about a quarter of their size; the femur cut along
    the smooth rim): the refinement and the retries leave a tet below the gate where the
    collar meets the shaft; the cavity step, the optimiser working on each cavity's new tets,
    lifts it."""
    from cargen_fe.cartilage.generate import generate_cartilage
    from cargen_fe.meshing.quality import failing_cells
    from cargen_fe.phantom import hip_phantom

    ph = hip_phantom(3.0, collar=(-50.0, 32.0, 0.7))
    jc = generate_cartilage(ph.femur, ph.pelvis)
    res = mesh_bone_detailed(jc.bones["femur"], jc.head.footprint, "femur_bone")
    assert len(failing_cells(res.part.points, res.part.cells, "tet4")) == 0
    rep = res.cavities
    assert rep is not None and rep.bad_before >= 1 and rep.bad_after == 0 and rep.cavities >= 1


def test_remesh_cavities_replaces_a_planted_sliver_and_keeps_the_surface():
    """The last resort after the retries: the cavity around a failing tet is re-meshed by
    TetGen with its boundary kept (the surface nodes and faces unchanged)."""
    from cargen_fe.meshing.cavity import remesh_cavities
    from cargen_fe.meshing.quality import failing_cells
    from cargen_fe.meshing.tetgen_backend import tetrahedralize

    s = icosphere(10.0, 1, name="surface")
    nodes, tets = tetrahedralize(s, timeout=60)
    same, same_t, rep0 = remesh_cavities(nodes, tets)
    assert rep0.bad_before == 0 and rep0.cavities == 0 and np.array_equal(same_t, tets)
    interior = np.setdiff1d(np.arange(len(nodes)), np.unique(s.faces))
    bad = nodes.copy()
    k = interior[0]
    star = tets[np.any(tets == k, axis=1)]
    other = star[0][star[0] != k]
    bad[k] = bad[other].mean(axis=0) + 1e-3 * (bad[k] - bad[other].mean(axis=0))
    if tet_q(bad, tets).min() <= 0:
        pytest.skip("planted vertex inverted a tet")
    assert len(failing_cells(bad, tets, "tet4")) > 0
    p2, t2, rep = remesh_cavities(bad, tets)
    assert rep.bad_before > 0 and rep.bad_after < rep.bad_before and rep.cavities >= 1
    assert np.array_equal(p2[:s.n_points], s.points)
    from cargen_fe.topology import boundary_faces, match_triangles

    bf, _ = boundary_faces(t2, "tet4", len(p2))
    idx, _ = match_triangles(s.faces, bf, len(p2))
    assert np.all(idx >= 0) and len(bf) == s.n_faces
