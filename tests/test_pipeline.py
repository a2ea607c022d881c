"""The pipeline end to end on the phantom: stages, provenance, skipping, failures, CLI."""

from __future__ import annotations

import json

import pytest
from helpers import phantom

from cargen_fe.cli import main
from cargen_fe.errors import MeshingError, PipelineError
from cargen_fe.io import write_surface
from cargen_fe.pipeline import PipelineOptions, run_pipeline, with_values


def _bone_files(folder, edge):
    ph = phantom(edge)
    return (write_surface(folder / "femur.ply", ph.femur),
            write_surface(folder / "pelvis.ply", ph.pelvis))


@pytest.fixture()
def bones(tmp_path):
    return _bone_files(tmp_path, 2.5)


def test_pipeline_end_to_end_and_resume(tmp_path, bones):
    out = tmp_path / "out"
    res = run_pipeline(bones, out, PipelineOptions())
    assert [s.status for s in res.stages.values()] == ["ran", "ran", "ran", "ran"]
    for folder in ("0_bones", "1_cartilage", "2_mesh", "3_feb"):
        prov = json.loads((out / folder / "provenance.json").read_text())
        assert prov["inputs"] and prov["versions"]["cargen_fe"]
    assert (out / "3_feb" / "model.feb").exists()
    q = res.stages["mesh"].summary["quality"]
    assert all(v["passed"] for v in q.values())
    from cargen_fe.febio.validate import errors_of, validate_feb

    assert not errors_of(validate_feb(out / "3_feb" / "model.feb"))

    again = run_pipeline(bones, out, PipelineOptions())
    assert [s.status for s in again.stages.values()] == ["skipped"] * 4
    assert again.stages["cartilage"].summary == res.stages["cartilage"].summary

    # a changed parameter reruns the cartilage stage and, as its output changed, the rest;
    # the bones stage does not depend on it
    p = with_values(PipelineOptions(), {"femoral.trim_width": 3.0})
    third = run_pipeline(bones, out, p)
    assert third.stages["bones"].status == "skipped"
    assert third.stages["cartilage"].status == "ran"
    assert third.stages["cartilage"].summary != res.stages["cartilage"].summary
    assert third.stages["mesh"].status == "ran"

    forced = run_pipeline(bones, out, PipelineOptions(force=True), stop_after="cartilage")
    assert forced.stages["cartilage"].status == "ran" and "mesh" not in forced.stages

    # a changed bone size reruns the bones stage, and the cartilage on the new bones
    p = with_values(PipelineOptions(), {"bone_mesh.joint_size": 2.0})
    fourth = run_pipeline(bones, out, p, stop_after="cartilage")
    assert [s.status for s in fourth.stages.values()] == ["ran", "ran"]
    assert (fourth.stages["bones"].summary["faces"]["pelvis"]
            < res.stages["bones"].summary["faces"]["pelvis"])


def test_other_code_redoes_a_stage(tmp_path, bones, monkeypatch):
    """A stage made by other cargen_fe code (a development install keeps its version number)
    is made again, not skipped."""
    import cargen_fe.provenance as prov

    out = tmp_path / "out"
    assert run_pipeline(bones, out, PipelineOptions(), stop_after="bones"
                        ).stages["bones"].status == "ran"
    assert run_pipeline(bones, out, PipelineOptions(), stop_after="bones"
                        ).stages["bones"].status == "skipped"
    monkeypatch.setattr(prov, "code_digest", lambda: "0" * 16)
    assert run_pipeline(bones, out, PipelineOptions(), stop_after="bones"
                        ).stages["bones"].status == "ran"
    record = json.loads((out / "0_bones" / "provenance.json").read_text())
    assert record["versions"]["cargen_fe_code"] == "0" * 16


def test_tree_digest_sees_code_not_caches(tmp_path):
    from cargen_fe.provenance import code_digest, tree_digest

    (tmp_path / "pkg" / "sub").mkdir(parents=True)
    (tmp_path / "pkg" / "a.py").write_text("x = 1\n")
    (tmp_path / "pkg" / "sub" / "t.xml").write_text("<a/>")
    d0 = tree_digest([tmp_path / "pkg"])
    (tmp_path / "pkg" / "notes.txt").write_text("not code")
    (tmp_path / "pkg" / "__pycache__").mkdir()
    (tmp_path / "pkg" / "__pycache__" / "a.py").write_text("cached")
    assert tree_digest([tmp_path / "pkg"]) == d0
    (tmp_path / "pkg" / "a.py").write_text("x = 2\n")
    d1 = tree_digest([tmp_path / "pkg"])
    assert d1 != d0
    (tmp_path / "pkg" / "a.py").rename(tmp_path / "pkg" / "b.py")
    assert tree_digest([tmp_path / "pkg"]) not in (d0, d1)
    assert len(code_digest()) == 16 and code_digest() == code_digest()


def test_failure_in_a_middle_stage_keeps_earlier_outputs(tmp_path, bones, monkeypatch):
    out = tmp_path / "out"
    run_pipeline(bones, out, PipelineOptions(), stop_after="cartilage")
    before = {p.name: p.stat().st_mtime_ns for p in (out / "1_cartilage").iterdir()}

    import cargen_fe.pipeline as pl

    def boom(*a, **k):
        raise MeshingError("femur_bone: TetGen crashed (injected)")

    monkeypatch.setattr(pl.stages, "mesh_stage", boom)
    with pytest.raises(PipelineError) as exc:
        run_pipeline(bones, out, PipelineOptions())
    assert exc.value.stage == "mesh" and "injected" in str(exc.value)
    assert "try:" in str(exc.value)
    after = {p.name: p.stat().st_mtime_ns for p in (out / "1_cartilage").iterdir()}
    assert after == before  # skipped, untouched
    assert not (out / "2_mesh" / "provenance.json").exists()

    # through the CLI: one line naming the stage, exit code of the cause (1: a check failed)
    rc = main(["run", str(bones[0]), str(bones[1]), "-o", str(out), "-q"])
    assert rc == 1


def test_cli_run_json_and_exit_codes(tmp_path, bones, capsys):
    out = tmp_path / "out"
    rc = main(["run", str(bones[0]), str(bones[1]), "-o", str(out), "--json"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data["stages"]) == {"bones", "cartilage", "mesh", "feb"}
    assert data["stages"]["feb"]["summary"]["elements"] > 1000
    rc = main(["run", str(tmp_path / "missing.stl"), str(bones[1]), "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "stage 'bones' failed" in err and "missing.stl" in err
    assert main([]) == 2


def test_demo_without_febio(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("FEBIO_PATH", str(tmp_path / "no-febio-here"))
    monkeypatch.setenv("PATH", "/usr/bin:/bin")
    rc = main(["demo", str(tmp_path / "demo"), "--edge", "3.0"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "FEBio not found" in out and "model.feb" in out
    assert (tmp_path / "demo" / "3_feb" / "model.feb").exists()


@pytest.mark.needs_febio
@pytest.mark.slow
def test_demo_solves_with_febio(tmp_path, capsys):
    rc = main(["demo", str(tmp_path / "demo"), "--edge", "3.0", "--json", "--timeout", "3000"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0, data["stages"].get("solve")
    assert data["stages"]["solve"]["summary"]["status"] == "normal"


@pytest.fixture()
def coarse_bones(tmp_path):
    return _bone_files(tmp_path, 5.0)


def _full(**kw) -> PipelineOptions:
    """Bones meshed as segmented: these tests are about the stages' records, and graded
    meshes would refine the coarse phantom tenfold."""
    return with_values(PipelineOptions(**kw), {"bone_mesh.mode": "full"})


def test_run_stage_needs_a_finished_stage_before_it(tmp_path, coarse_bones):
    from cargen_fe.pipeline import run_stage

    out = tmp_path / "out"
    with pytest.raises(PipelineError, match="the bones stage has not finished"):
        run_stage("cartilage", coarse_bones, out, _full())
    assert run_stage("bones", coarse_bones, out, _full()).status == "ran"
    assert run_stage("cartilage", coarse_bones, out, _full()).status == "ran"
    assert run_stage("cartilage", coarse_bones, out, _full()).status == "skipped"
    (out / "1_cartilage" / "provenance.json").unlink()  # as if killed before the record
    with pytest.raises(PipelineError, match="has not finished"):
        run_stage("mesh", coarse_bones, out, _full())
    assert not (out / "2_mesh").exists()
    with pytest.raises(ValueError, match="unknown stage"):
        run_stage("paint", coarse_bones, out, _full())


def test_a_half_written_stage_is_redone(tmp_path, coarse_bones, monkeypatch):
    """A stage cut short (no provenance, a truncated file, temporaries of atomic writes)
    is never trusted: it is redone and the temporaries are cleared."""
    out = tmp_path / "out"
    first = run_pipeline(coarse_bones, out, _full())
    mesh = out / "2_mesh"
    npz = mesh / "femur_bone.npz"
    good = npz.read_bytes()
    (mesh / "provenance.json").unlink()
    npz.write_bytes(good[: len(good) // 2])
    (mesh / ".femur_bone.abcd1234.tmp.vtu").write_bytes(b"half")
    (mesh / "histograms" / ".femur_bone_min_dihedral.abcd_234.tmp.png").write_bytes(b"")
    (mesh / ".staging-x1y2").mkdir()
    again = run_pipeline(coarse_bones, out, _full())
    assert [s.status for s in again.stages.values()] == ["skipped", "skipped", "ran", "skipped"]
    assert npz.read_bytes() == good  # deterministic, so the model stays valid
    assert not [p for p in mesh.rglob(".*")]
    assert again.stages["mesh"].summary["quality"] == first.stages["mesh"].summary["quality"]

    # killed while running (any BaseException): the earlier record is gone, nothing looks done
    import cargen_fe.pipeline as pl

    def killed(*a, **k):
        (mesh / "femur_bone.npz").write_bytes(b"partial")
        raise KeyboardInterrupt

    monkeypatch.setattr(pl.stages, "mesh_stage", killed)
    with pytest.raises(KeyboardInterrupt):
        run_pipeline(coarse_bones, out, _full(force=True))
    assert not (mesh / "provenance.json").exists()
    monkeypatch.undo()
    with pytest.raises(PipelineError, match="has not finished"):
        pl.run_stage("feb", coarse_bones, out, _full())
    assert run_pipeline(coarse_bones, out, _full()).stages["mesh"].status == "ran"
