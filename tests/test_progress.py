"""Live solve progress: the reader on FEBio's real outputs, and the CLI's displays."""

from __future__ import annotations

import io
import json
import re

import pytest
from _fake_febio import fake_env, make_fake_febio

from cargen_fe.cli import main
from cargen_fe.cli._progress import SolveDisplay
from cargen_fe.febio.progress import (
    STEP_EVENTS,
    ProgressReader,
    SolveProgress,
    clock_text,
    describe,
    progress_bar,
)


class FakeClock:
    """One second per call."""

    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        self.t += 1.0
        return self.t


def _replay(path, **kw) -> tuple[list[SolveProgress], ProgressReader]:
    reader = ProgressReader(clock=FakeClock(), **kw)
    events = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            e = reader.feed(line)
            if e is not None:
                events.append(e)
    return events, reader


def _steps(text: str) -> list[str]:
    """The text of each converged time step (from its first 'beginning' to 'converged')."""
    return re.findall(r"beginning time step.*?converged at time", text, re.S)


def test_reader_on_a_normal_run(febio_fixtures):
    log = febio_fixtures / "blocks_tied_sliding" / "model_small.log"
    events, reader = _replay(log)
    text = log.read_text()
    done = [e for e in events if e.event == "converged"]
    assert [e.time for e in done] == pytest.approx([0.1 * k for k in range(1, 11)])
    assert [e.step for e in done] == list(range(1, 11))
    assert all(e.final_time == pytest.approx(1.0) for e in done)  # from the control data
    # iterations, reformations and augmentations of each step, counted in the log itself
    for e, block in zip(done, _steps(text), strict=True):
        assert e.iterations == block.count("Nonlinear solution status")
        assert e.reformations == block.count("Reforming stiffness matrix")
        assert e.augmentations == block.count("augmentation #")
    last = events[-1]
    assert last.event == "finished" and last.termination == "normal"
    assert last.total_iterations == text.count("Nonlinear solution status") == 71
    assert last.total_reformations == text.count("Reforming stiffness matrix")
    assert last.equations == 496 and last.fraction == 1.0 and last.remaining == 0.0
    # the estimate of what is left shrinks as the steps go by
    rem = [e.remaining for e in done]
    assert rem[0] > rem[4] > rem[8] > 0 and rem[-1] == 0
    assert reader.state is last


def test_reader_on_an_error_termination(febio_fixtures):
    events, _ = _replay(febio_fixtures / "blocks_error_termination" / "model.log")
    kinds = [e.event for e in events if e.event in STEP_EVENTS]
    assert kinds.count("converged") == 6 and kinds.count("failed") == 6
    assert kinds.count("retry") == 5 and kinds[-1] == "finished"
    retries = [e for e in events if e.event == "retry"]
    assert [e.retries for e in retries] == [1, 2, 3, 4, 5]
    assert all(e.step == 7 for e in retries)
    fails = [e for e in events if e.event == "failed"]
    assert fails[-1].step_time == pytest.approx(0.583211) and fails[-1].retries == 5
    assert fails[-1].iterations == 25 and fails[-1].convergence > 1
    last = events[-1]
    assert last.termination == "error" and last.time == pytest.approx(0.567112)
    assert last.steps_converged == 6 and last.remaining is not None
    assert "stopped (error) at t = 0.567112 of 1 (57%): 6 steps" in describe(last)


def test_reader_any_chunking_gives_the_same_events(febio_fixtures):
    log = febio_fixtures / "blocks_tied_sliding" / "model_small.log"
    text = log.read_text()
    by_line, _ = _replay(log)
    reader = ProgressReader(clock=FakeClock())
    chunked = []
    for i in range(0, len(text), 97):
        chunked += reader.feed_text(text[i:i + 97])
    reader.finish()
    assert [(e.event, e.time, e.step, e.iterations) for e in chunked] == \
        [(e.event, e.time, e.step, e.iterations) for e in by_line]


def test_reader_with_terminal_escapes_and_given_final_time():
    r = ProgressReader(final_time=2.0, clock=FakeClock())
    assert r.feed("\x1b]0;(0%) model.feb - FEBio 4.11.0\x07") is None
    assert r.feed("===== beginning time step 1 : 0.5 =====").event == "step"
    e = r.feed("\x1b]0;(25%) m.feb\x07------- converged at time : 0.5")
    assert e is not None and e.event == "converged" and e.fraction == 0.25
    assert r.tick().event == "tick" and r.state.remaining is not None
    assert r.finish().event == "tick"


def test_plain_texts():
    p = SolveProgress(event="converged", time=0.35, final_time=1.0, step=7, iterations=6,
                      reformations=6, augmentations=1, elapsed=190.0, remaining=340.0)
    assert describe(p) == ("FEBio t = 0.35 of 1 (35%): step 7 converged (6 iterations, "
                           "6 reformations, 1 augmentation); 3:10 elapsed, about 5:40 left")
    bar = progress_bar(p)
    assert bar.startswith("FEBio [#######.............]  35% t 0.35/1 step 7 it 6 ref 6 aug 1")
    assert bar.endswith("3:10 elapsed, ~5:40 left") and len(progress_bar(p, 40)) == 40
    assert clock_text(3725) == "1:02:05" and clock_text(None) == "?"
    assert p.to_dict()["fraction"] == 0.35


def test_displays():
    events, _ = _replay_fixture_text()
    lines, bar, js = io.StringIO(), io.StringIO(), io.StringIO()
    for mode, stream in (("lines", lines), ("bar", bar), ("json", js)):
        d = SolveDisplay(mode, stream, prefix="[solve] " if mode == "lines" else "",
                         interval=0.0)
        for e in events:
            d(e)
        d.close()
    out = lines.getvalue().splitlines()
    assert len(out) == 11 and all(s.startswith("[solve] FEBio ") for s in out)
    assert "step 10 converged" in out[-2] and "finished normally" in out[-1]
    assert "\r" in bar.getvalue() and bar.getvalue().endswith("\n")
    rows = [json.loads(s) for s in js.getvalue().splitlines()]
    assert rows and all(r["progress"] == "solve" for r in rows)
    assert rows[-1]["event"] == "finished" and rows[-1]["fraction"] == 1.0
    with pytest.raises(ValueError):
        SolveDisplay("fancy")


def _replay_fixture_text():
    from conftest import FEBIO_FIXTURES

    log = FEBIO_FIXTURES / "blocks_tied_sliding" / "model_small.log"
    if not log.exists():
        pytest.skip("FEBio fixtures not found")
    return _replay(log)


@pytest.fixture
def model(small_feb):
    return small_feb


def test_solve_json_progress_on_stderr(model, tmp_path, monkeypatch, febio_fixtures, capsys):
    exe = make_fake_febio(tmp_path / "bin")
    fake_env(monkeypatch, febio_fixtures, "normal")
    rc = main(["solve", str(model), "--febio", str(exe), "--json", "--no-pictures"])
    cap = capsys.readouterr()
    assert rc == 0 and json.loads(cap.out)["status"] == "normal"  # stdout: the one summary
    rows = [json.loads(s) for s in cap.err.splitlines() if s.startswith("{")]
    done = [r for r in rows if r["event"] == "converged"]
    assert len(done) == 10 and done[-1]["time"] == 1.0 and done[-1]["final_time"] == 1.0
    assert rows[-1]["event"] == "finished"
