"""Layered cartilage meshes on spherical shells and caps: volume, layers, surfaces, conformity."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import icosphere

from cargen_fe.errors import InputError
from cargen_fe.meshing.layered import layer_fractions, layered_cartilage, rim_quads, split_wedges
from cargen_fe.meshing.quality import quality_report
from cargen_fe.topology import boundary_faces, triangle_keys

R = 24.0


@pytest.fixture(scope="module")
def shell():
    """Sphere of radius 24 with a thickness varying linearly in z from 1 to 2 mm."""
    sph = icosphere(R, 4, project_each=True)
    base, faces = sph.points, sph.faces  # 5120 faces, edges about 1.8 mm
    u = base / R
    a, b = 1.5, 0.5
    t = a + b * u[:, 2]
    top = u * (R + t)[:, None]
    # exact shell volume: integral over the unit sphere of ((R + t)^3 - R^3) / 3
    vol = 4 * np.pi * (3 * R**2 * a + 3 * R * (a * a + b * b / 3) + (a**3 + a * b * b)) / 3
    return base, top, faces, vol


def _tri_normals(points, tris):
    a, b, c = (points[tris[:, k]] for k in range(3))
    return np.cross(b - a, c - a)


@pytest.mark.parametrize("cell_type", ["penta6", "tet4"])
@pytest.mark.parametrize("n_layers", [1, 3])
def test_sphere_shell_volume_layers_quality(shell, cell_type, n_layers):
    base, top, faces, vol = shell
    part = layered_cartilage(base, top, faces, n_layers, cell_type)
    rep = quality_report(part)
    assert rep.passed, rep.message()
    assert abs(rep.values["volume"].sum() - vol) / vol < 0.01
    per = 1 if cell_type == "penta6" else 3
    assert part.n_cells == n_layers * len(faces) * per
    assert part.n_points == (n_layers + 1) * len(base)
    # layer 0 is the base, bit for bit; the last layer the top
    assert np.array_equal(part.points[:len(base)], base)
    assert np.array_equal(part.points[n_layers * len(base):], top)
    assert np.array_equal(part.points[part.node_sets["base"]], base)


def test_wedges_beat_tets_on_the_shell(shell):
    base, top, faces, _ = shell
    w = quality_report(layered_cartilage(base, top, faces, 3, "penta6"))
    t = quality_report(layered_cartilage(base, top, faces, 3, "tet4"))
    assert w.metrics["min_dihedral"].min > 50 > t.metrics["min_dihedral"].min
    assert w.metrics["scaled_jacobian"].min > 0.9 > 0.5 > t.metrics["scaled_jacobian"].min


def test_surfaces_point_out_of_the_cartilage(shell):
    base, top, faces, _ = shell
    part = layered_cartilage(base, top, faces, 2)
    nb = _tri_normals(part.points, part.surfaces["base"])
    nt = _tri_normals(part.points, part.surfaces["top"])
    c_b = part.points[part.surfaces["base"]].mean(axis=1)
    c_t = part.points[part.surfaces["top"]].mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", nb, c_b) < 0)  # toward the bone (sphere centre)
    assert np.all(np.einsum("ij,ij->i", nt, c_t) > 0)
    assert "rim" not in part.surfaces  # a closed shell has none; penta6 never has one


@pytest.fixture(scope="module")
def cap():
    """The upper part (z > 0.3 R) of the shell: a patch with a rim, thinning to 0.1 mm."""
    sph = icosphere(R, 4, project_each=True)
    base, faces = sph.points, sph.faces
    keep = base[faces].mean(axis=1)[:, 2] > 0.3 * R
    f = faces[keep]
    used = np.unique(f)
    remap = np.full(len(base), -1)
    remap[used] = np.arange(len(used))
    b = base[used]
    u = b / R
    t = 0.1 + 1.9 * np.clip((u[:, 2] - 0.3) / 0.7, 0, 1) ** 0.5  # 0.1 mm at the rim
    return b, u * (R + t)[:, None], remap[f]


@pytest.mark.parametrize("cell_type", ["penta6", "tet4"])
def test_cap_is_conforming_and_closed(cap, cell_type):
    base, top, faces = cap
    part = layered_cartilage(base, top, faces, 3, cell_type)
    n = part.n_points
    if cell_type == "tet4":
        bf, _ = boundary_faces(part.cells, "tet4", n)
        # every interior face is shared by exactly two tets: boundary = base + top + rim
        expect = np.concatenate([part.surfaces[k] for k in ("base", "top", "rim")])
        assert len(bf) == len(expect)
        assert np.array_equal(np.sort(triangle_keys(bf, n)), np.sort(triangle_keys(expect, n)))
        # and with the same (outward) orientation
        ref = {tuple(np.roll(r, -int(np.argmin(r)))) for r in bf.tolist()}
        got = {tuple(np.roll(r, -int(np.argmin(r)))) for r in expect.tolist()}
        assert ref == got
    rim_nodes = part.node_sets["rim"]
    q = rim_quads(faces, len(base), 3)
    assert np.array_equal(np.unique(q), rim_nodes)
    # rim quads face outward: away from the z axis
    nq = np.cross(part.points[q[:, 2]] - part.points[q[:, 0]],
                  part.points[q[:, 3]] - part.points[q[:, 1]])
    radial = part.points[q].mean(axis=1) * [1, 1, 0]
    assert np.all(np.einsum("ij,ij->i", nq, radial) > 0)


def test_cap_rim_thin_wedges_pass_tets_do_not(cap):
    base, top, faces = cap
    w = quality_report(layered_cartilage(base, top, faces, 3, "penta6"))
    assert w.passed, w.message()
    t = quality_report(layered_cartilage(base, top, faces, 3, "tet4"))
    assert not t.passed  # 0.033 mm layers under 1.8 mm triangles


def test_split_wedges_is_conforming_for_any_numbering():
    rng = np.random.default_rng(0)
    sph = icosphere(10.0, 2, project_each=True)
    base, faces = sph.points, sph.faces
    p = len(base)
    perm = rng.permutation(p)  # scramble the vertex numbering
    inv = np.argsort(perm)
    b = base[perm]
    f = inv[faces]
    top = b * 1.1
    wedges = np.hstack([f, f + p])
    pts = np.vstack([b, top])
    tets = split_wedges(wedges)
    from cargen_fe.meshing.quality import cell_metrics

    assert np.all(cell_metrics(pts, tets, "tet4")["volume"] > 0)
    bf, _ = boundary_faces(tets, "tet4", len(pts))
    assert len(bf) == 2 * len(f)  # only base and top: every side face matched


def test_reversed_faces_are_flipped_and_bad_input_rejected(cap, caplog):
    base, top, faces = cap
    part = layered_cartilage(base, top, faces[:, [0, 2, 1]], 2)
    assert np.all(quality_report(part).values["volume"] > 0)
    assert "flipping" in caplog.text
    with pytest.raises(InputError, match="thickness is not positive at 1 vertices"):
        t2 = top.copy()
        t2[5] = base[5]
        layered_cartilage(base, t2, faces, 2)
    with pytest.raises(InputError, match="differ"):
        layered_cartilage(base, top[:-1], faces, 2)
    with pytest.raises(InputError, match="n_layers"):
        layered_cartilage(base, top, faces, 0)
    with pytest.raises(InputError, match="cell_type"):
        layered_cartilage(base, top, faces, 2, "hex8")


def test_grading_and_unused_points(cap):
    s = layer_fractions(3, 2.0)
    assert s[0] == 0 and s[-1] == 1 and np.allclose(np.diff(s)[1:] / np.diff(s)[:-1], 2.0)
    base, top, faces = cap
    extra_b = np.vstack([base, [[0, 0, 0.0]]])  # one point no face uses
    extra_t = np.vstack([top, [[0, 0, 1.0]]])
    part = layered_cartilage(extra_b, extra_t, faces, 2, grading=0.5)
    assert part.n_points == 3 * len(base)
    assert np.array_equal(part.points[:len(base)], base)
