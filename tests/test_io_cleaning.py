"""Reading and cleaning surfaces, and the errors bad files give."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import icosphere

from cargen_fe.cleaning import clean_surface, triangle_angles
from cargen_fe.errors import InputError
from cargen_fe.io import read_surface, write_surface
from cargen_fe.surface import Surface


def _soup(s: Surface):
    """Every face with its own three vertices (an STL-like soup)."""
    return s.points[s.faces].reshape(-1, 3), np.arange(3 * s.n_faces).reshape(-1, 3)


@pytest.mark.parametrize("suffix", [".stl", ".obj", ".ply", ".off", ".vtk", ".vtu"])
def test_formats_round_trip(tmp_path, suffix):
    s = icosphere(20.0, 2)
    path = write_surface(tmp_path / f"ball{suffix}", s)
    r, rep = read_surface(path)
    assert r.n_faces == s.n_faces and r.is_closed and r.volume > 0
    assert abs(r.volume - s.volume) / s.volume < 1e-5


def test_clean_merges_duplicates_and_orients():
    s = icosphere(10.0, 2)
    p, f = _soup(s)
    f = f.copy()
    f[::3] = f[::3, ::-1]  # scramble orientation of a third of the faces
    f = np.vstack([f, f[:5]])  # duplicate faces
    c, rep = clean_surface(p, f, "soup")
    assert c.n_points == s.n_points and c.n_faces == s.n_faces
    assert rep.merged_vertices == len(p) - s.n_points
    assert rep.duplicate_faces == 5
    assert c.is_closed and c.is_consistently_oriented and c.volume > 0


def test_clean_flips_inside_out():
    s = icosphere(10.0, 2)
    c, rep = clean_surface(s.points, s.faces[:, ::-1], "inverted")
    assert c.volume > 0 and rep.flipped_orientation


def test_clean_drops_small_pieces_and_fills_small_hole():
    a = icosphere(10.0, 2)
    b = icosphere(1.0, 1, center=(50, 0, 0))
    pts = np.vstack([a.points, b.points])
    faces = np.vstack([a.faces[1:], b.faces + a.n_points])  # a has a one-face hole
    c, rep = clean_surface(pts, faces, "two")
    assert rep.dropped_pieces == 1 and rep.filled_holes == 1
    assert c.is_closed


def test_clean_repairs_cap_slivers():
    s = icosphere(10.0, 3)
    p = s.points.copy()
    # push one vertex almost onto the opposite edge of a neighbour face -> a cap
    f0 = s.faces[0]
    mid = 0.5 * (p[f0[1]] + p[f0[2]])
    p[f0[0]] = mid + 0.02 * (p[f0[0]] - mid)
    before = triangle_angles(p, s.faces).min()
    c, rep = clean_surface(p, s.faces, "capped")
    assert rep.flipped_edges >= 1
    assert rep.min_angle_after > before


def test_nonmanifold_edge_is_refused():
    s = icosphere(10.0, 1)
    e = s.faces[0]
    extra = np.array([[e[0], e[1], s.n_points]])
    pts = np.vstack([s.points, [[30.0, 30.0, 30.0]]])
    with pytest.raises(InputError, match="non-manifold"):
        clean_surface(pts, np.vstack([s.faces, extra]), "bad.stl")


def test_metres_are_converted_with_a_warning(tmp_path, caplog):
    s = icosphere(0.02, 2)  # a 40 mm ball written in metres
    path = write_surface(tmp_path / "m.stl", s)
    r, rep = read_surface(path)
    assert abs(r.bounds[1, 0] - 20.0) < 0.01
    assert any("metres" in m for m in caplog.messages)
    with pytest.raises(InputError, match="metres"):
        read_surface(path, units="mm")
    r2, _ = read_surface(path, units="m")
    assert abs(r2.bounds[1, 0] - 20.0) < 0.01


@pytest.mark.parametrize("content,match", [
    (b"", "empty"),
    (b"solid x\nfacet normal 0 0 1\n outer loop\n vertex 0 0", "could not be read|not a mesh"),
    (b"\x00\x01garbage" * 10, "could not be read|not a mesh|no vertices|truncated"),
])
def test_bad_files_name_the_file(tmp_path, content, match):
    path = tmp_path / "bone.stl"
    path.write_bytes(content)
    with pytest.raises(InputError, match=match) as exc:
        read_surface(path)
    assert "bone.stl" in str(exc.value)


def test_truncated_binary_stl(tmp_path):
    s = icosphere(10.0, 2)
    full = write_surface(tmp_path / "full.stl", s)
    data = full.read_bytes()
    cut = tmp_path / "cut.stl"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(InputError, match="cut.stl"):
        read_surface(cut)


def test_missing_file():
    with pytest.raises(InputError, match="not found"):
        read_surface("/nonexistent/femur.stl")


def test_nan_coordinates(tmp_path):
    import meshio

    s = icosphere(10.0, 1)
    p = s.points.copy()
    p[3] = np.nan
    meshio.write(tmp_path / "nan.vtk", meshio.Mesh(p, [("triangle", s.faces)]))
    with pytest.raises(InputError, match="NaN"):
        read_surface(tmp_path / "nan.vtk")


def test_non_triangle_cells(tmp_path):
    import meshio

    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]) * 10
    meshio.write(tmp_path / "tet.vtu", meshio.Mesh(pts, [("tetra", np.array([[0, 1, 2, 3]]))]))
    with pytest.raises(InputError, match="triangle"):
        read_surface(tmp_path / "tet.vtu")


def test_large_hole_is_refused():
    s = icosphere(30.0, 3)
    c = s.face_centroids
    keep = c[:, 2] < 0.0  # an open hemisphere: a hole of perimeter ~188 mm... and bigger
    s = Surface(s.points * 1.5, s.faces)
    with pytest.raises(InputError, match="open"):
        clean_surface(s.points, s.faces[keep], "cut.stl")
