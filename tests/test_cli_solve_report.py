"""``cargen-fe solve`` and ``cargen-fe report``: output, JSON, exit codes."""

from __future__ import annotations

import json

import pytest
from _fake_febio import fake_env, make_fake_febio

from cargen_fe.cli import main


def _json(capsys):
    out = capsys.readouterr().out
    return json.loads(out)


def test_report_folder_table(febio_fixtures, tmp_path, capsys):
    rc = main(["report", str(febio_fixtures / "blocks_tied_sliding"), "-o", str(tmp_path),
               "--no-pictures"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "run: normal" in out and "von Mises stress (MPa)" in out and "femur_cart_top" in out
    assert (tmp_path / "model_small_summary.json").exists()
    assert (tmp_path / "model_small_summary.csv").exists()


def test_report_json_with_pictures(febio_fixtures, tmp_path, capsys):
    rc = main(["report", str(febio_fixtures / "blocks_compressed_plot" / "model_comp.xplt"),
               "-o", str(tmp_path), "--json", "--renderer", "matplotlib"])
    d = _json(capsys)
    assert rc == 0 and d["status"] == "normal" and d["n_states"] == 11
    assert d["final"]["domains"][1]["domain"] == "femur_cart"
    pics = d["outputs"]["pictures"]
    assert any("vonmises_femur_cart" in p for p in pics)
    assert any("pressure_femur_cart_top" in p for p in pics)
    on_disk = json.loads((tmp_path / "model_comp_summary.json").read_text())
    assert on_disk["final"] == d["final"]


def test_report_error_termination(febio_fixtures, tmp_path, capsys):
    rc = main(["report", str(febio_fixtures / "blocks_error_termination"), "-o",
               str(tmp_path), "--json"])
    d = _json(capsys)
    assert rc == 1 and d["status"] == "error_termination" and d["states"] == []
    assert "failed_to_converge" in d["run"]["reasons"]


def test_report_input_error(febio_fixtures, tmp_path, capsys):
    rc = main(["report", str(febio_fixtures / "parse_error"), "-o", str(tmp_path), "--json"])
    d = _json(capsys)
    assert rc == 2 and d["status"] == "input_error"


def test_report_bad_paths(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nothing")]) == 2
    assert "no such file or folder" in capsys.readouterr().err
    junk = tmp_path / "junk.xplt"
    junk.write_bytes(b"\x00" * 64)
    assert main(["report", str(junk), "-o", str(tmp_path)]) == 2
    assert "junk.xplt: not an FEBio plot file" in capsys.readouterr().err


def test_report_quiet(febio_fixtures, tmp_path, capsys):
    rc = main(["report", str(febio_fixtures / "blocks_tied_sliding"), "-o", str(tmp_path),
               "--quiet", "--no-pictures"])
    assert rc == 0 and capsys.readouterr().out == ""


@pytest.fixture
def model(small_feb):
    return small_feb


def test_solve_with_fake_febio(model, tmp_path, monkeypatch, febio_fixtures, capsys):
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "normal")
    rc = main(["solve", str(model), "--febio", str(exe), "--no-pictures"])
    cap = capsys.readouterr()
    assert rc == 0
    assert "FEBio t = 0.1 of 1 (10%): step 1 converged (10 iterations" in cap.err
    assert "FEBio t = 1 of 1 (100%): step 10 converged" in cap.err
    assert "finished normally" in cap.err
    assert "von Mises stress (MPa)" in cap.out
    assert (model.parent / "model_small_summary.json").exists()


def test_solve_json_outdir(model, tmp_path, monkeypatch, febio_fixtures, capsys):
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "normal")
    out = tmp_path / "out"
    rc = main(["solve", str(model), "--febio", str(exe), "-o", str(out), "--json",
               "--no-pictures"])
    d = _json(capsys)
    assert rc == 0 and d["status"] == "normal"
    assert d["run"]["workdir"] == str(out.resolve())
    assert (out / "model_small.xplt").exists() and (out / "model_small_summary.csv").exists()


def test_solve_exit_codes(model, tmp_path, monkeypatch, febio_fixtures, capsys):
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "error")
    assert main(["solve", str(model), "--febio", str(exe), "--json", "--no-pictures"]) == 1
    assert _json(capsys)["status"] == "error_termination"
    fake_env(monkeypatch, febio_fixtures, "input_error")
    assert main(["solve", str(model), "--febio", str(exe), "--json", "--no-pictures"]) == 2
    assert _json(capsys)["status"] == "input_error"
    fake_env(monkeypatch, febio_fixtures, "sleep")
    assert main(["solve", str(model), "--febio", str(exe), "--timeout", "1", "--json",
                 "--no-pictures"]) == 1
    d = _json(capsys)
    assert d["status"] == "time_limit" and d["run"]["time_reached"] == pytest.approx(0.1)


def test_solve_without_febio(model, tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("FEBIO_PATH", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["solve", str(model)]) == 3
    err = capsys.readouterr().err
    assert "FEBio not found" in err and "febio.org" in err and "FEBIO_PATH" in err
    assert main(["solve", str(model), "--febio", str(tmp_path / "nope"), "--json"]) == 3
    d = _json(capsys)
    assert d["status"] == "febio_not_found" and d["exit_code"] == 3


def test_solve_bad_input(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "none.feb")]) == 2
    assert "not found" in capsys.readouterr().err


@pytest.mark.needs_febio
def test_solve_with_febio(model, capsys):
    rc = main(["solve", str(model), "--json", "--timeout", "600"])
    d = _json(capsys)
    assert rc == 0 and d["status"] == "normal" and d["n_states"] >= 2
    top = next(s for s in d["final"]["surfaces"] if s["surface"] == "femur_cart_top")
    assert top["contact_area"]["value"] > 0
