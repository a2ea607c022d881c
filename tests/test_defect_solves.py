"""Each defect class of the bones made in code through ``cargen-fe run ... --solve`` to a
solved model: FEBio must end in NORMAL TERMINATION.

Coarse phantoms (3 mm triangles) keep each case to about a minute on 2 cores:

* crossing sheets -- a dent pushed through a thin wall (the femur's 2 mm collar standing for
  an iliac wing) with the default graded bones, which repair it before the cartilage;
* pinch point -- the femoral footprint made to touch itself at a vertex (the head's growth
  rule returns it with the pinch), made manifold before the cartilage is built;
* thin wall -- a collar a quarter of its triangles thick, as segmented (``--bone-mesh
  full``): TetGen leaves tets below the gate across it, and a retry fairs them away;
* fold -- the overhanging ledge under the femoral cartilage (``--bone-mesh full``), over
  which the closed cartilage surface folds unless the fold is resolved.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from defect_bones import COLLAR, crossing_sheets, ledge, vertex_pinch

from cargen_fe.cli import main
from cargen_fe.geometry.intersect import self_intersections
from cargen_fe.io import write_surface
from cargen_fe.phantom import hip_phantom

pytestmark = [pytest.mark.slow, pytest.mark.needs_febio]

EDGE = 3.0


def _no_fold(measures):
    assert "folds" not in measures


def _crossing(monkeypatch):
    ph = hip_phantom(EDGE, collar=COLLAR)
    femur = crossing_sheets(ph.femur, [24, 0, -49], 7.0, 4.0)
    assert len(self_intersections(femur, exclude_shared=False)) > 10
    return femur, ph.pelvis, ["--set", f"bone_mesh.joint_size={EDGE:g}"], _no_fold


def _pinch(monkeypatch):
    from cargen_fe.cartilage import sides
    from cargen_fe.geometry.regions import pinch_vertices

    ph = hip_phantom(EDGE)
    grow = sides.SHAPES["head"]["curvature"]
    seen = []

    def pinched_growth(pair, region, info, params):
        grown, source = grow(pair, region, info, params)
        a = np.radians(70.0)
        out, v = vertex_pinch(pair.head, grown, 24.0 * np.array([np.sin(a), 0, np.cos(a)]))
        seen.append(pinch_vertices(pair.head, out).tolist() == [v])
        return out, source & out

    def check(measures):
        _no_fold(measures)
        assert seen and all(seen)  # the footprint the growth gave did pinch

    monkeypatch.setitem(sides.SHAPES["head"], "curvature", pinched_growth)
    return ph.femur, ph.pelvis, ["--bone-mesh", "full"], check


def _thin_wall(monkeypatch):
    ph = hip_phantom(EDGE, collar=(COLLAR[0], COLLAR[1], 0.25 * EDGE))
    return ph.femur, ph.pelvis, ["--bone-mesh", "full"], _no_fold


def _fold(monkeypatch):
    def check(measures):
        rep = measures["folds"]["femoral"]
        assert rep["pairs_before"] > 0 and rep["pairs_left"] == 0

    ph = hip_phantom(EDGE)
    return ledge(ph.femur), ph.pelvis, ["--bone-mesh", "full"], check


CASES = {"crossing sheets": _crossing, "pinch point": _pinch, "thin wall": _thin_wall,
         "fold": _fold}


@pytest.mark.parametrize("case", list(CASES))
def test_a_defect_bone_reaches_normal_termination(case, tmp_path, monkeypatch):
    femur, pelvis, flags, check = CASES[case](monkeypatch)
    f = write_surface(tmp_path / "femur.ply", femur)
    p = write_surface(tmp_path / "pelvis.ply", pelvis)
    out = tmp_path / "out"
    code = main(["run", str(f), str(p), "-o", str(out), "--solve", "-q", *flags])
    log = out / "4_solve" / "model.log"
    assert log.is_file(), f"{case}: no solve"
    assert "N O R M A L   T E R M I N A T I O N" in log.read_text(), case
    assert code == 0
    check(json.loads((out / "1_cartilage" / "measures.json").read_text()))
