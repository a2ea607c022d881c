"""The .xplt reader on real FEBio 4.11 outputs and on synthetic files of the same layout."""

from __future__ import annotations

import logging
import struct

import numpy as np
import pytest
from _xplt_writer import State, Var, block_tets, chunk, write_xplt

from cargen_fe.errors import ResultsError
from cargen_fe.febio import xplt as X
from cargen_fe.febio.logfile import read_logfile
from cargen_fe.febio.xplt import read_xplt
from cargen_fe.results.summary import von_mises

DOMAINS = ("femur_bone", "femur_cart", "pelvis_cart", "pelvis_bone")


@pytest.fixture(scope="module")
def plain(febio_fixtures):
    return read_xplt(febio_fixtures / "blocks_tied_sliding" / "model_small.xplt")


@pytest.fixture(scope="module")
def compressed(febio_fixtures):
    return read_xplt(febio_fixtures / "blocks_compressed_plot" / "model_comp.xplt")


def test_header_and_dictionary(plain, compressed):
    assert plain.version == 0x35 and compressed.version == 0x35
    assert plain.compression == 0 and compressed.compression != 0
    assert plain.software.startswith("FEBio 4") and plain.units == "mm-N-s"
    assert plain.variables("node") == ("displacement",)
    assert plain.variables("domain") == ("stress",)
    assert set(plain.variables("surface")) == {"contact pressure", "contact gap",
                                               "contact area"}
    stress = plain.item("stress", "domain")
    assert stress.type_name == "mat3fs" and stress.n_components == 6
    assert stress.format_name == "item"
    assert plain.item("contact area").format_name == "region"


def test_mesh(plain):
    m = plain.mesh
    assert m.n_nodes == 192 and m.nodes.shape == (192, 3) and m.nodes.dtype == np.float64
    assert np.array_equal(m.node_ids, np.arange(1, 193))
    assert m.domain_names == DOMAINS
    for k, d in enumerate(m.domains):
        assert d.cell_type == "tet4" and d.n_elements == 108
        assert d.cells.shape == (108, 4) and d.cells.dtype == np.int64
        assert np.array_equal(d.element_ids, np.arange(1, 109) + 108 * k)
        # every tet is positively oriented in the reference configuration
        v = m.nodes[d.cells]
        vol = np.einsum("ij,ij->i", np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]),
                        v[:, 3] - v[:, 0]) / 6
        assert np.all(vol > 0)
        assert vol.sum() == pytest.approx({0: 400, 1: 150, 2: 150, 3: 400}[k], rel=1e-5)
    assert m.domain("femur_cart").part_id == 2 and m.parts == {1: "bone", 2: "cartilage"}
    assert "femur_cart_top" in m.surface_names and len(m.surfaces) == 6
    top = m.surface("femur_cart_top")
    assert top.faces.shape == (18, 3) and np.all(top.nodes_per_face == 3)
    assert np.allclose(m.nodes[top.faces][..., 2], 5.5)  # the top of the femoral cartilage
    assert set(m.node_sets) >= {"femur_distal", "pelvis_top"}
    assert np.allclose(m.nodes[m.node_sets["femur_distal"], 2], 0.0)
    assert np.array_equal(m.element_sets["femur_cart"][:3], [109, 110, 111])
    with pytest.raises(KeyError, match="femur_cart"):
        m.domain("nope")


def test_states(plain):
    assert plain.n_states == 11
    assert np.allclose(plain.times, np.linspace(0, 1, 11), atol=1e-6)
    st = plain.states[-1]
    assert st.status == 0
    assert st.node_data["displacement"].shape == (192, 3)
    for name in DOMAINS:
        assert plain.element_data("stress", name).shape == (108, 6)
    assert plain.face_data("contact pressure", "femur_cart_top").shape == (18, 1)
    assert plain.face_data("contact area", "femur_cart_top").shape == (1,)
    assert st.element_status is not None and st.element_status.shape == (432,)
    # the pelvis top was pushed 0.2 mm down
    top = plain.mesh.node_sets["pelvis_top"]
    assert np.allclose(plain.node_data("displacement")[top, 2], -0.2, atol=1e-6)
    with pytest.raises(KeyError, match="no plot variable 'strain'"):
        plain.element_data("strain", "femur_cart")
    with pytest.raises(KeyError, match="no values on domain"):
        plain.element_data("stress", "femur_nope")


def test_arrays_are_read_only(plain):
    with pytest.raises(ValueError):
        plain.mesh.nodes[0, 0] = 1.0
    with pytest.raises(ValueError):
        plain.element_data("stress", "femur_cart")[0, 0] = 1.0


def test_compressed_equals_uncompressed(plain, compressed):
    # two separate FEBio runs of one model: equal to solver round-off (the linear solver is
    # threaded), so compare with a tolerance; test_synthetic_compression_is_lossless is exact
    assert compressed.n_states == plain.n_states
    assert np.array_equal(compressed.times, plain.times)
    assert np.array_equal(compressed.mesh.nodes, plain.mesh.nodes)
    for a, b in zip(plain.mesh.domains, compressed.mesh.domains, strict=True):
        assert a.name == b.name and np.array_equal(a.cells, b.cells)
    for sa, sb in zip(plain.states, compressed.states, strict=True):
        np.testing.assert_allclose(sb.node_data["displacement"], sa.node_data["displacement"],
                                   rtol=1e-5, atol=1e-9)
        for name in DOMAINS:
            np.testing.assert_allclose(sb.element_data["stress"][name],
                                       sa.element_data["stress"][name], rtol=1e-5, atol=1e-6)
        assert sa.face_data.keys() == sb.face_data.keys()
        for var, per in sa.face_data.items():
            assert per.keys() == sb.face_data[var].keys()
            for surf, arr in per.items():
                np.testing.assert_allclose(sb.face_data[var][surf], arr, rtol=1e-5, atol=1e-6)


def test_synthetic_compression_is_lossless(tmp_path):
    a = read_xplt(_cube_model(tmp_path / "a", compression=0)[0])
    b = read_xplt(_cube_model(tmp_path / "b", compression=1)[0])
    assert a.compression == 0 and b.compression == 1
    for sa, sb in zip(a.states, b.states, strict=True):
        assert sa.time == sb.time
        assert np.array_equal(sa.node_data["displacement"], sb.node_data["displacement"])
        for var, per in sa.element_data.items():
            for dom, arr in per.items():
                assert np.array_equal(arr, sb.element_data[var][dom])
        for var, per in sa.face_data.items():
            for surf, arr in per.items():
                assert np.array_equal(arr, sb.face_data[var][surf])


def test_von_mises_matches_logfile_effective_stress(plain, febio_fixtures):
    log = read_logfile(febio_fixtures / "blocks_tied_sliding" / "model_small_stress.txt")
    dom = plain.mesh.domain("femur_cart")
    assert log.times.size == plain.n_states
    for k in range(plain.n_states):
        ids, eff = log.column("effective stress", k)
        assert np.array_equal(ids, dom.element_ids)
        vm = von_mises(plain.element_data("stress", "femur_cart", k))
        np.testing.assert_allclose(vm, eff, rtol=1e-6, atol=1e-9)
        # the six components too (xx, yy, zz, xy, yz, xz)
        comps = np.stack([log.column(c, k)[1] for c in ("sx", "sy", "sz", "sxy", "syz",
                                                        "sxz")], axis=1)
        np.testing.assert_allclose(plain.element_data("stress", "femur_cart", k), comps,
                                   rtol=1e-6, atol=1e-7)


def test_contact_data_matches_logfile(plain, febio_fixtures):
    folder = febio_fixtures / "blocks_tied_sliding"
    area = read_logfile(folder / "model_small_carea.txt")
    cp = read_logfile(folder / "model_small_cpress.txt")
    surf = plain.mesh.surface("femur_cart_top")
    for k in range(plain.n_states):
        a = float(plain.face_data("contact area", "femur_cart_top", k)[0])
        assert a == pytest.approx(area.column("contact area", k)[1][0], rel=1e-6)
        ids, p = cp.column("contact pressure", k)
        assert np.array_equal(ids, surf.face_ids)
        np.testing.assert_allclose(plain.face_data("contact pressure", "femur_cart_top", k)[:, 0],
                                   p, rtol=1e-6, atol=1e-9)


def test_selected_states(febio_fixtures):
    p = read_xplt(febio_fixtures / "blocks_compressed_plot" / "model_comp.xplt", states=[-1, 0])
    assert p.n_states == 2 and p.times[0] == 0.0 and p.times[1] == pytest.approx(1.0)
    with pytest.raises(ResultsError, match="out of range"):
        read_xplt(febio_fixtures / "blocks_compressed_plot" / "model_comp.xplt", states=[11])


# --- broken files -------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["blocks_tied_sliding/model_small.xplt",
                                  "blocks_compressed_plot/model_comp.xplt"])
@pytest.mark.parametrize("cut", [5, 20, 600, 2000, 40000, -100, -3])
def test_truncated_files_raise_naming_the_file(febio_fixtures, tmp_path, name, cut):
    data = (febio_fixtures / name).read_bytes()
    bad = tmp_path / "cut.xplt"
    bad.write_bytes(data[:cut])
    with pytest.raises(ResultsError, match=r"cut\.xplt") as err:
        read_xplt(bad)
    assert "truncated" in str(err.value) or "no mesh" in str(err.value)


@pytest.mark.parametrize("name", ["blocks_tied_sliding/model_small.xplt",
                                  "blocks_compressed_plot/model_comp.xplt"])
def test_truncated_last_state_dropped_when_lenient(febio_fixtures, tmp_path, name, caplog):
    data = (febio_fixtures / name).read_bytes()
    bad = tmp_path / "cut.xplt"
    bad.write_bytes(data[:-100])
    with caplog.at_level(logging.WARNING):
        p = read_xplt(bad, strict=False)
    assert p.n_states == 10 and "truncated" in caplog.text


def test_empty_file(tmp_path):
    f = tmp_path / "empty.xplt"
    f.write_bytes(b"")
    with pytest.raises(ResultsError, match=r"empty\.xplt: empty file"):
        read_xplt(f)


def test_wrong_magic(tmp_path):
    f = tmp_path / "foreign.xplt"
    f.write_bytes(b"solid cube\n  facet normal 0 0 1\n" * 10)
    with pytest.raises(ResultsError, match=r"foreign\.xplt: not an FEBio plot file"):
        read_xplt(f)


def test_old_febio2_plot_file(tmp_path):
    f = tmp_path / "old.xplt"
    f.write_bytes(struct.pack("<I", X.MAGIC) + chunk(0x01000000, chunk(
        0x01010000, chunk(0x01010001, struct.pack("<I", 0x0008)))))
    with pytest.raises(ResultsError, match="version 0x0008 is not supported"):
        read_xplt(f)


def test_missing_file(tmp_path):
    with pytest.raises(ResultsError, match="not found"):
        read_xplt(tmp_path / "nothing.xplt")


# --- synthetic files ---------------------------------------------------------------------


def _cube_model(tmp_path, **kw):
    pts, tets = block_tets(2, 2, 2)
    hexes = np.array([[0, 9, 12, 3, 1, 10, 13, 4]])  # one hex cell of the grid
    quad = np.array([[0, 3, 12, 9]])
    tri = tets[:2, :3]
    domains = [("cart_tets", "tet4", 1, np.arange(1, len(tets) + 1), tets),
               ("hexa", "hex8", 2, np.array([1000]), hexes)]
    variables = [Var("displacement", "node", 3, "node"), Var("stress", "domain", 6),
                 Var("nodal pressure", "domain", 1, "node"),
                 Var("contact pressure", "surface", 1)]
    rng = np.random.default_rng(1)
    s = rng.normal(size=(len(tets), 6))
    hex_nodes = np.unique(hexes)
    states = [State(time=t, data={
        "displacement": np.full((len(pts), 3), t),
        "stress": {0: s * t, 1: np.ones((1, 6)) * t},
        "nodal pressure": {1: np.arange(hex_nodes.size, dtype=float) * t},
        "contact pressure": {0: np.array([t]), 1: np.array([2 * t, 3 * t])}})
        for t in (0.0, 0.5, 1.0)]
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = write_xplt(tmp_path / "cube.xplt", pts, domains, variables, states,
                      surfaces=[("quad_face", quad), ("tri_faces", tri)],
                      node_sets={"base": np.nonzero(pts[:, 2] == 0)[0]}, **kw)
    return path, pts, tets, s


@pytest.mark.parametrize("compression", [0, 1])
def test_synthetic_roundtrip(tmp_path, compression):
    path, pts, tets, s = _cube_model(tmp_path, compression=compression)
    p = read_xplt(path)
    assert p.compression == compression and p.n_states == 3
    assert np.allclose(p.mesh.nodes, pts)
    hexa = p.mesh.domain("hexa")
    assert hexa.cell_type == "hex8" and hexa.cells.shape == (1, 8)
    np.testing.assert_allclose(p.element_data("stress", "cart_tets", 1), s * 0.5, rtol=1e-6)
    q = p.mesh.surface("quad_face")
    assert q.faces.shape == (1, 4) and q.triangles.shape == (2, 3)
    assert p.face_data("contact pressure", "tri_faces", 2).ravel().tolist() == [2.0, 3.0]
    # node-format domain data follows the domain's first-appearance node order
    npd = p.element_data("nodal pressure", "hexa", 2)
    assert npd.shape == (hexa.domain_nodes.size, 1)
    assert list(hexa.domain_nodes) == [0, 9, 12, 3, 1, 10, 13, 4]
    assert np.array_equal(p.mesh.node_sets["base"], np.nonzero(pts[:, 2] == 0)[0])


def test_version_0x30_uses_node_index_as_id(tmp_path):
    path, *_ = _cube_model(tmp_path, version=0x30, node_ids=np.arange(27) + 500)
    p = read_xplt(path)
    assert p.version == 0x30 and p.mesh.node_ids[0] == 1  # ids came with 3.3


def test_unknown_chunks_are_skipped_with_a_warning(tmp_path, caplog):
    extra = chunk(0x0AAA0001, b"\x01\x02\x03\x04")
    path, *_ = _cube_model(tmp_path, extra_mesh=extra, extra_state=chunk(0x0BBB0002, b""),
                           extra_root=chunk(0x0CCC0003, b"abcd"))
    with caplog.at_level(logging.WARNING):
        p = read_xplt(path)
    assert p.n_states == 3
    for cid in ("0x0aaa0001", "0x0bbb0002", "0x0ccc0003"):
        assert cid in caplog.text
    assert caplog.text.count("0x0bbb0002") == 1  # warned once, not once per state


def test_unknown_top_level_chunk_is_skipped(tmp_path, caplog):
    path, *_ = _cube_model(tmp_path)
    with open(path, "ab") as fh:  # e.g. a future section appended after the states
        fh.write(chunk(0x03000000, b"\0" * 12))
    with caplog.at_level(logging.WARNING):
        p = read_xplt(path)
    assert p.n_states == 3 and "0x03000000" in caplog.text
    with open(path, "ab") as fh:
        fh.write(b"garbage!" * 4)
    with pytest.raises(ResultsError, match="unexpected data at offset"):
        read_xplt(path)


def test_wrong_data_size_is_an_error(tmp_path):
    pts, tets = block_tets(1, 1, 1)
    path = write_xplt(tmp_path / "bad.xplt", pts, [("d", "tet4", 1, np.arange(1, 7), tets)],
                      [Var("stress", "domain", 6)],
                      [State(0.0, {"stress": {0: np.zeros((5, 6))}})])
    with pytest.raises(ResultsError, match=r"bad\.xplt: state 0: variable 'stress' on domain"):
        read_xplt(path)
