"""Finding and running FEBio, and classifying how a run ended.

The classification is tested on the real FEBio outputs in the fixtures; the process
handling (progress, time limit, stale outputs, missing binary) with a fake ``febio4``.
"""

from __future__ import annotations

import os
import shutil
import time

import numpy as np
import pytest
from _fake_febio import fake_env, make_fake_febio, pid_alive

from cargen_fe.errors import FebioNotFoundError, InputError, SolverError
from cargen_fe.febio import runner
from cargen_fe.febio.runner import (
    ERROR_TERMINATION,
    INCOMPLETE,
    INPUT_ERROR,
    NORMAL,
    TIME_LIMIT,
    classify_run,
    febio_version,
    find_febio,
    run_febio,
)


def _text(path):
    return path.read_text(encoding="utf-8")


# --- classification from files ---------------------------------------------------------


def test_classify_normal(febio_fixtures):
    o = classify_run(_text(febio_fixtures / "blocks_tied_sliding" / "model_small.log"),
                     returncode=0, final_time=1.0)
    assert o.status == NORMAL and o.exit_code == 0 and o.ok
    assert o.time_reached == 1.0 and "normally" in o.message


def test_classify_error_termination(febio_fixtures):
    o = classify_run(_text(febio_fixtures / "blocks_error_termination" / "model.log"),
                     returncode=1, final_time=1.0)
    assert o.status == ERROR_TERMINATION and o.exit_code == 1
    assert o.failed_time == pytest.approx(0.583211)
    assert o.time_reached == pytest.approx(0.567112)
    assert set(o.reasons) >= {"failed_to_converge", "negative_jacobians", "max_reformations",
                              "max_retries"}
    assert o.negative_jacobians == 6
    assert "failed to converge at time 0.583211" in o.message
    assert "ERROR TERMINATION" in o.message and "of 1" in o.message
    d = o.to_dict()
    assert d["status"] == "error_termination" and d["log"]["termination"] == "error"


def test_classify_input_error(febio_fixtures):
    o = classify_run(None, _text(febio_fixtures / "parse_error" / "bad_mat.stdout"),
                     returncode=1)
    assert o.status == INPUT_ERROR and o.exit_code == 2
    assert 'invalid value for attribute "mat"' in o.message


def test_classify_other_endings():
    assert classify_run("...", timed_out=True, time_limit=5).status == TIME_LIMIT
    killed = classify_run("===== beginning time step 1 : 0.1 =====\n", returncode=-9)
    assert killed.status == INCOMPLETE and "SIGKILL" in killed.message
    assert classify_run(None, None, returncode=0).status == INCOMPLETE
    # a normal termination line with a failing exit code is not taken as normal
    assert classify_run(" N O R M A L   T E R M I N A T I O N", returncode=1).status == \
        ERROR_TERMINATION
    with_ids = classify_run("Negative jacobian was detected at element 42 at gauss point 1\n"
                            " 1 negative jacobians detected.\n"
                            "------- failed to converge at time : 0.5\n"
                            " E R R O R   T E R M I N A T I O N\n")
    assert with_ids.negative_jacobian_elements.tolist() == [42]
    assert "elements 42" in with_ids.message


# --- finding FEBio -----------------------------------------------------------------------


@pytest.fixture
def no_febio(monkeypatch, tmp_path):
    monkeypatch.delenv("FEBIO_PATH", raising=False)
    empty = tmp_path / "empty_bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    runner._version_of.cache_clear()


def test_missing_binary(no_febio, tmp_path):
    with pytest.raises(FebioNotFoundError) as err:
        find_febio()
    msg = str(err.value)
    assert "febio.org" in msg and "FEBIO_PATH" in msg and "--febio" in msg
    assert "github.com/febiosoftware/FEBio" in msg
    assert err.value.exit_code == 3
    assert febio_version() is None
    with pytest.raises(FebioNotFoundError, match=r"--febio=.*nope"):
        find_febio(str(tmp_path / "nope"))
    plain = tmp_path / "febio_not_exe"
    plain.write_text("")
    plain.chmod(0o644)
    with pytest.raises(FebioNotFoundError, match="not executable"):
        find_febio(str(plain))


def test_run_without_binary(no_febio, tmp_path, febio_fixtures):
    feb = tmp_path / "m.feb"
    shutil.copy(febio_fixtures / "blocks_tied_sliding" / "model_small.feb", feb)
    with pytest.raises(FebioNotFoundError):
        run_febio(feb)
    with pytest.raises(InputError, match="not found"):
        run_febio(tmp_path / "none.feb")


def test_find_order(no_febio, monkeypatch, tmp_path):
    on_path = make_fake_febio(tmp_path / "bin_a")
    env = make_fake_febio(tmp_path / "bin_b")
    explicit = make_fake_febio(tmp_path / "bin_c")
    monkeypatch.setenv("PATH", str(on_path.parent))
    assert find_febio() == on_path.resolve()
    monkeypatch.setenv("FEBIO_PATH", str(env.parent))  # a folder holding febio4 works too
    assert find_febio() == env.resolve()
    assert find_febio(str(explicit)) == explicit.resolve()
    monkeypatch.setenv("FEBIO_PATH", str(tmp_path / "gone"))
    with pytest.raises(FebioNotFoundError, match="FEBIO_PATH="):
        find_febio()
    assert febio_version(explicit) == "4.11.0"


# --- running (fake FEBio) ------------------------------------------------------------------


@pytest.fixture
def model(small_feb):
    return small_feb


def test_run_normal_with_progress(model, tmp_path, monkeypatch, febio_fixtures):
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "normal")
    seen = []
    res = run_febio(model, febio=str(exe), progress=seen.append)
    assert res.status == NORMAL and res.ok and res.returncode == 0
    assert res.check() is res
    assert res.log_path == model.with_suffix(".log")
    assert res.plot_path == model.with_suffix(".xplt")
    assert res.stdout_path.exists() and "N O R M A L" in res.stdout_path.read_text()
    done = [p for p in seen if p.event == "converged"]
    assert [p.time for p in done] == pytest.approx(list(np.linspace(0.1, 1.0, 10)))
    assert all(p.final_time == pytest.approx(1.0) for p in seen)
    assert [p.step for p in done] == list(range(1, 11))
    assert seen[-1].event == "finished" and seen[-1].termination == "normal"
    assert res.progress is not None and res.progress.steps_converged == 10
    assert res.to_dict()["equations"] == 496 and res.to_dict()["reformations"] == 71
    args = (model.parent / "fake_febio_args.txt").read_text().split()
    assert args[:3] == ["-i", "model_small.feb", "-nosplash"] and "-silent" not in args
    assert "-output_negative_jacobians=20" in args  # 4.11 names the failing elements
    assert res.febio_version == "4.11.0"
    assert res.to_dict()["status"] == "normal"


def test_progress_arrives_while_febio_runs(model, tmp_path, monkeypatch, febio_fixtures):
    """Events come as FEBio prints them (not at its end), with ticks in between, and the
    captured output grows while it runs."""
    monkeypatch.setattr(runner, "TICK_SECONDS", 0.1)
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "slow")  # 0.3 s per time step, 10 steps
    seen: list = []
    sizes: list[int] = []

    def on_event(p):
        seen.append((time.monotonic(), p))
        if p.event == "converged" and p.step == 2:
            sizes.append((model.parent / "model_small.stdout.txt").stat().st_size)

    res = run_febio(model, febio=str(exe), progress=on_event)
    end = time.monotonic()
    assert res.ok
    first = next(t for t, p in seen if p.event == "converged")
    assert end - first > 1.5  # the first step was reported while nine were still to come
    assert sizes and sizes[0] > 1000  # model_small.stdout.txt is written as it goes
    ticks = [p for _, p in seen if p.event == "tick"]
    assert len(ticks) >= 5 and all(p.elapsed > 0 for p in ticks)
    assert ticks[-1].remaining is not None


def test_run_error_termination(model, tmp_path, monkeypatch, febio_fixtures):
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "error")
    res = run_febio(model, febio=str(exe))
    assert res.status == ERROR_TERMINATION and res.returncode == 1
    assert res.plot_path is None
    with pytest.raises(SolverError) as err:
        res.check()
    assert err.value.exit_code == 1
    text = str(err.value)
    assert "failed to converge" in text and "command:" in text and "E R R O R" in text


def test_run_input_error(model, tmp_path, monkeypatch, febio_fixtures):
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "input_error")
    res = run_febio(model, febio=str(exe))
    assert res.status == INPUT_ERROR and res.outcome.exit_code == 2
    assert res.log_path is None and "SolidDomain" in res.message


def test_time_limit_stops_febio(model, tmp_path, monkeypatch, febio_fixtures):
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "sleep")
    t0 = time.perf_counter()
    res = run_febio(model, febio=str(exe), timeout=1.5)
    assert time.perf_counter() - t0 < 30
    assert res.status == TIME_LIMIT and res.outcome.exit_code == 1
    assert res.outcome.time_reached == pytest.approx(0.1)
    assert "time limit of 1.5 s" in res.message
    pid = int((model.parent / "fake_febio_pid.txt").read_text())
    deadline = time.time() + 10
    while pid_alive(pid) and time.time() < deadline:
        time.sleep(0.1)
    assert not pid_alive(pid)


def test_crash_is_incomplete(model, tmp_path, monkeypatch, febio_fixtures):
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "crash")
    res = run_febio(model, febio=str(exe))
    assert res.status == INCOMPLETE and res.returncode < 0 and "SIGABRT" in res.message


def test_stale_results_are_never_reported(model, tmp_path, monkeypatch, febio_fixtures):
    folder = febio_fixtures / "blocks_tied_sliding"
    for name in ("model_small.log", "model_small.xplt", "model_small_stress.txt"):
        shutil.copy(folder / name, model.parent / name)
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "silent")  # writes nothing, exits 1
    res = run_febio(model, febio=str(exe))
    assert res.status == INCOMPLETE
    assert res.log_path is None and res.plot_path is None
    for name in ("model_small.log", "model_small.xplt", "model_small_stress.txt"):
        assert not (model.parent / name).exists()


def test_workdir_gets_a_copy(model, tmp_path, monkeypatch, febio_fixtures):
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "normal")
    out = tmp_path / "elsewhere"
    res = run_febio(model, febio=str(exe), workdir=out)
    assert res.ok and res.workdir == out.resolve()
    assert res.feb == out.resolve() / "model_small.feb"
    assert (out / "model_small.xplt").exists() and not model.with_suffix(".xplt").exists()


# --- real FEBio --------------------------------------------------------------------------


@pytest.mark.needs_febio
def test_solve_small_model_with_febio(model):
    from cargen_fe.febio.logfile import read_logfile
    from cargen_fe.febio.xplt import read_xplt
    from cargen_fe.results.summary import von_mises

    res = run_febio(model, timeout=600)
    assert res.status == NORMAL, res.message
    plot = read_xplt(res.plot_path)
    assert plot.n_states >= 2 and plot.times[-1] == pytest.approx(1.0)
    log = read_logfile(model.parent / "model_small_stress.txt")
    _, eff = log.column("effective stress")
    vm = von_mises(plot.element_data("stress", "femur_cart"))
    np.testing.assert_allclose(vm, eff, rtol=1e-5, atol=1e-9)
    assert os.path.getmtime(res.log_path) >= os.path.getmtime(model)
