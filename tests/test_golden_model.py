"""Golden models: the phantom hip's ``.feb`` is byte for byte what it was when reviewed.

The whole chain (phantom -> cartilage -> meshes -> ``.feb``) runs at a coarse 5 mm edge
length; the SHA-256 of the written model must match the record in ``golden/``. With
``bone_mesh.mode = "full"`` (the bones as segmented) the record guards the full-resolution
path (its meshes are those reviewed before issue 13; the scenario's contact and solver
settings changed with issue 13); the graded record (the default since issue 13, joint size
5 mm and far size 6 mm to stay small) guards the bone adaptation. A change that alters a
model on purpose regenerates the records with ``CARGEN_REGEN_GOLDEN=1 pytest
tests/test_golden_model.py`` and says why in its commit.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import pytest

from cargen_fe.cartilage.params import HipParams
from cargen_fe.config import override
from cargen_fe.io import write_surface
from cargen_fe.phantom import hip_phantom
from cargen_fe.pipeline import PipelineOptions, run_pipeline
from cargen_fe.stages import CartilageOptions

GOLDEN = Path(__file__).parent / "golden"
MODES = {"full": ("phantom5_feb.json", {"bone_mesh.mode": "full"}),
         "graded": ("phantom5_graded_feb.json", {"bone_mesh.joint_size": 5.0,
                                                 "bone_mesh.far_size": 6.0})}


@pytest.mark.parametrize("mode", sorted(MODES))
def test_phantom_model_bytes_unchanged(tmp_path, mode):
    record, values = MODES[mode]
    ph = hip_phantom(5.0)
    femur = write_surface(tmp_path / "femur.ply", ph.femur)
    pelvis = write_surface(tmp_path / "pelvis.ply", ph.pelvis)
    opts = PipelineOptions(cartilage=CartilageOptions(override(HipParams(), values)))
    res = run_pipeline(femur, pelvis, tmp_path / "out", opts, stop_after="feb")
    feb = Path(res.stages["feb"].folder) / "model.feb"
    data = feb.read_bytes()
    got = {"sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data),
           "nodes": res.stages["feb"].summary["nodes"],
           "elements": res.stages["feb"].summary["elements"]}
    if os.environ.get("CARGEN_REGEN_GOLDEN"):
        (GOLDEN / record).write_text(json.dumps(got, indent=2) + "\n", encoding="utf-8")
    want = json.loads((GOLDEN / record).read_text(encoding="utf-8"))
    assert got == want, f"the phantom model ({mode}) changed: {got} != {want}"
