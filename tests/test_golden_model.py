"""Golden model: the phantom hip's ``.feb`` is byte for byte what it was when reviewed.

The whole chain (phantom -> cartilage -> meshes -> ``.feb``) runs at a coarse 5 mm edge
length; the SHA-256 of the written model must match ``golden/phantom5_feb.json``. A change
that alters the model on purpose (new defaults) regenerates it with
``CARGEN_REGEN_GOLDEN=1 pytest tests/test_golden_model.py`` and says why in its commit.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from cargen_fe.io import write_surface
from cargen_fe.phantom import hip_phantom
from cargen_fe.pipeline import run_pipeline

GOLDEN = Path(__file__).parent / "golden" / "phantom5_feb.json"


def test_phantom_model_bytes_unchanged(tmp_path):
    ph = hip_phantom(5.0)
    femur = write_surface(tmp_path / "femur.ply", ph.femur)
    pelvis = write_surface(tmp_path / "pelvis.ply", ph.pelvis)
    res = run_pipeline(femur, pelvis, tmp_path / "out", stop_after="feb")
    feb = Path(res.stages["feb"].folder) / "model.feb"
    data = feb.read_bytes()
    got = {"sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data),
           "nodes": res.stages["feb"].summary["nodes"],
           "elements": res.stages["feb"].summary["elements"]}
    if os.environ.get("CARGEN_REGEN_GOLDEN"):
        GOLDEN.write_text(json.dumps(got, indent=2) + "\n", encoding="utf-8")
    want = json.loads(GOLDEN.read_text(encoding="utf-8"))
    assert got == want, f"the phantom model changed: {got} != {want}"
