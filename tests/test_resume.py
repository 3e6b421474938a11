"""`--resume`: a run goes on from what its output folder holds, with the result an
uninterrupted run gives, bit for bit; what was made with other inputs is not used."""
from __future__ import annotations

import json

import numpy as np
import pytest

from pyneuromech.protocol import Settings, to_json, train
from pyneuromech.experiments import Design, compare, table2

ST = Settings(test_presses=6)
VOLATILE = ("seconds", "resumed_trials")


def _same(a: dict, b: dict) -> None:
    a = {k: v for k, v in a.items() if k not in VOLATILE and not k.startswith("_")}
    b = {k: v for k, v in b.items() if k not in VOLATILE and not k.startswith("_")}
    assert to_json(a, sort_keys=True) == to_json(b, sort_keys=True)  # as result.json holds them


@pytest.fixture(scope="module")
def fresh(fmu_dir, tmp_path_factory):
    """An uninterrupted 12-trial run (past the 10-point initial design, so hindsight points
    are told), and its result as written."""
    out = tmp_path_factory.mktemp("fresh")
    r = train("tactile", trials=12, seed=4, out=out, settings=ST, progress=None, figures=False)
    return out, json.loads((out / "result.json").read_text()), r


def test_an_interrupted_run_resumed_equals_the_uninterrupted_one(fresh, tmp_path):
    """An interrupt after trial 11 leaves history.json with 11 trials and no finished result:
    resuming tells those 11 again without a press and presses trial 12, and the result is the
    uninterrupted run's."""
    _, want, _ = fresh
    train("tactile", trials=11, seed=4, out=tmp_path, settings=ST, progress=None, figures=False)
    (tmp_path / "result.json").unlink()  # as a second Ctrl-C during the test presses leaves it
    lines = []
    got = train("tactile", trials=12, seed=4, out=tmp_path, settings=ST, progress=lines.append, figures=False,
                resume=True)
    assert got["resumed_trials"] == 11
    assert any("trials 1-11 told again from history.json, no press" in ln for ln in lines)
    assert sum("trial 12/12" in ln for ln in lines) == 1 and not any("trial 11/12" in ln for ln in lines)
    _same(json.loads((tmp_path / "result.json").read_text()), want)


def test_a_larger_budget_extends_a_finished_run(fresh, tmp_path):
    train("tactile", trials=9, seed=4, out=tmp_path, settings=ST, progress=None, figures=False)
    got = train("tactile", trials=12, seed=4, out=tmp_path, settings=ST, progress=None, figures=False, resume=True)
    assert got["resumed_trials"] == 9
    _same(got, fresh[1])


def test_a_finished_run_is_returned_without_a_press(fresh, monkeypatch):
    out, want, first = fresh
    from pyneuromech import protocol

    def no_press(*a, **k):
        raise AssertionError("pressed")

    monkeypatch.setattr(protocol.Presser, "press", no_press)
    lines = []
    got = train("tactile", trials=12, seed=4, out=out, settings=ST, progress=lines.append, figures=False, resume=True)
    assert any("is a finished run with these inputs; not trained again" in ln for ln in lines)
    _same(got, want)
    # the test presses come back from test_trajectories.npz, for the tables' DV and FD figures
    assert len(got["_tests"]) == len(first["_tests"]) == 6
    for a, b in zip(got["_tests"], first["_tests"]):
        np.testing.assert_array_equal(a.trajectory.s_finger, b.trajectory.s_finger)
        assert a.trajectory.x_make == b.trajectory.x_make


@pytest.mark.parametrize("change, key", [(dict(omega=0.2), "settings.omega"), (dict(seed=5), "seed"),
                                         (dict(settings=Settings(test_presses=6, hindsight=False)),
                                          "settings.hindsight")])
def test_what_other_inputs_made_is_not_used(fresh, tmp_path, change, key):
    out, want, _ = fresh
    kw = dict(trials=3, seed=4, settings=ST, figures=False)
    ref = train("tactile", out=tmp_path / "ref", progress=None, **{**kw, **change})
    for f in ("result.json", "history.json", "test_trajectories.npz"):
        (tmp_path / "run").mkdir(exist_ok=True)
        (tmp_path / "run" / f).write_bytes((out / f).read_bytes())
    lines = []
    got = train("tactile", out=tmp_path / "run", progress=lines.append, resume=True, **{**kw, **change})
    assert got["resumed_trials"] == 0
    assert any(f"was made with other inputs ({key})" in ln for ln in lines), lines
    _same(got, ref)
    kept = tmp_path / "run" / "superseded-1"  # the run of the other inputs is set aside whole, not lost
    for f in ("result.json", "history.json", "test_trajectories.npz"):
        assert (kept / f).read_bytes() == (out / f).read_bytes(), f


@pytest.mark.parametrize("text, words", [
    ('{"trials": [1, 2', "history.json cannot be read"),
    ('[1, 2]', "history.json cannot be read (not a JSON object)"),
    (None, "holds no run to resume; training from trial 1"),
    ("bad score", "trial 2 of"),
])
def test_an_unreadable_or_absent_history_is_named_and_not_used(fresh, tmp_path, text, words):
    """What cannot be read is named and set aside (superseded-1/), never deleted; of a history
    whose second trial is damaged, the first is told again."""
    if text == "bad score":  # inputs that match, a trial that does not
        h = json.loads((fresh[0] / "history.json").read_text())
        h["trials"][1]["score"] = "0.5"
        text = json.dumps(h)
    if text is not None:
        (tmp_path / "history.json").write_text(text)
    lines = []
    got = train("tactile", trials=2, seed=4, out=tmp_path, settings=ST, progress=lines.append, figures=False,
                resume=True)
    assert got["resumed_trials"] == (1 if words == "trial 2 of" else 0) and got["trials"] == 2
    assert any(words in ln for ln in lines), lines
    if text is not None:
        assert (tmp_path / "superseded-1" / "history.json").read_text() == text  # kept as it was
        assert any(f"kept in {tmp_path / 'superseded-1'}" in ln for ln in lines), lines


def test_a_comparison_resumed_keeps_its_finished_designs(fmu_dir, tmp_path, monkeypatch):
    """The designs whose result.json holds a finished run with the same inputs are not
    trained again; the comparison's table is the uninterrupted one's."""
    designs = [Design("linear"), Design("touch", button="touch")]
    want = compare(designs, 2, 3, tmp_path / "a", settings=ST, progress=None)["designs"]
    compare(designs[:1], 2, 3, tmp_path / "b", settings=ST, progress=None)  # as if stopped after linear
    import pyneuromech.protocol as protocol

    real = protocol.Presser.press
    pressed = []

    def spy(self, *a, **kw):
        pressed.append(self.kind)
        return real(self, *a, **kw)

    monkeypatch.setattr(protocol.Presser, "press", spy)
    got = compare(designs, 2, 3, tmp_path / "b", settings=ST, progress=None, resume=True)["designs"]
    for n in want:
        _same(got[n], want[n])
    assert "linear" not in pressed and "touch" in pressed
    assert (tmp_path / "b" / "dv_curves.png").stat().st_size > 0


def test_more_test_presses_retest_the_learned_command_without_training_again(fresh, tmp_path):
    """test_presses changes only the test: the 12 trials are told again without a press, the
    same command is tested, and its first 6 test presses are the 6 of the first run (press i
    draws from its own stream)."""
    out, want, _ = fresh
    for f in ("result.json", "history.json", "test_trajectories.npz"):
        (tmp_path / f).write_bytes((out / f).read_bytes())
    got = train("tactile", trials=12, seed=4, out=tmp_path, settings=Settings(test_presses=10), progress=None,
                figures=False, resume=True)
    assert got["resumed_trials"] == 12 and got["presses"] == 10
    assert got["command"] == want["command"]
    np.testing.assert_array_equal(got["pc_o"][:6], want["pc_o"])


def test_a_resumed_run_retests_its_candidates_without_training_again(fresh, tmp_path):
    """best="retest" is a test-only setting too: a finished run resumed with it tells its 12
    trials again without a press and retests the candidates, the first being the command the
    run had tested (the GP mean's choice)."""
    out, want, _ = fresh
    for f in ("result.json", "history.json", "test_trajectories.npz"):
        (tmp_path / f).write_bytes((out / f).read_bytes())
    st = Settings(test_presses=6, best="retest", retest_candidates=2, retest_presses=3)
    got = train("tactile", trials=12, seed=4, out=tmp_path, settings=st, progress=None, figures=False, resume=True)
    assert got["resumed_trials"] == 12 and got["history"] == want["history"]
    names = [k for k in want["command"] if k != "pc_e"]
    assert got["retest"][0]["x"] == [want["command"][k] for k in names]
    assert len(got["retest"]) == 2 and got["estimated_score"] == min(r["score"] for r in got["retest"])


def test_a_ctrl_c_during_the_retest_tests_the_best_candidate_retested_whole(fresh, tmp_path, monkeypatch):
    """A Ctrl-C in the middle of the second candidate's retest presses: that candidate is not
    compared (it was pressed in part), the first one is tested on every test press, and the
    run says it was interrupted; nothing of the trials is lost."""
    import os
    import signal

    from pyneuromech import protocol

    out, want, _ = fresh
    (tmp_path / "history.json").write_bytes((out / "history.json").read_bytes())
    real = protocol.Presser.press
    calls = []

    def press(self, *a, **kw):
        calls.append(1)
        if len(calls) == 5:  # candidate 2's second retest press
            os.kill(os.getpid(), signal.SIGINT)  # as a Ctrl-C lands here
        return real(self, *a, **kw)

    monkeypatch.setattr(protocol.Presser, "press", press)
    st = Settings(test_presses=6, best="retest", retest_candidates=3, retest_presses=3)
    got = train("tactile", trials=12, seed=4, out=tmp_path, settings=st, progress=None, figures=False, resume=True)
    assert got["resumed_trials"] == 12 and got["interrupted"] is True and got["tests_interrupted"] is False
    assert len(got["retest"]) == 1 and got["presses"] == 6
    names = [k for k in want["command"] if k != "pc_e"]
    assert [got["command"][k] for k in names] == got["retest"][0]["x"] == [want["command"][k] for k in names]
    assert len(calls) == 5 + 6
    assert json.loads((tmp_path / "result.json").read_text())["retest"] == got["retest"]


def _copy(src, dst):
    dst.mkdir(exist_ok=True)
    for f in src.iterdir():
        if f.is_file():
            (dst / f.name).write_bytes(f.read_bytes())


@pytest.mark.parametrize("damage, words", [
    ("truncate npz", "test_trajectories.npz cannot be used"),
    ("drop an array", "test_trajectories.npz cannot be used"),
    ("a NaN in a trajectory", "non-finite values in 's_finger' of test press 3"),
    ("npz of fewer presses", "presses are not the ones result.json measured"),
    ("no command", "has no learned command; not used"),
    ("infinite measure", "has no measure 'activation_success'"),
    ("NaN hindsight score", None),
    ("a p-center that is not a record", "has p-centers that are not numbers"),
    ("text for an integrated p-center", "has integrated p-centers that are not numbers"),
    ("a history of nulls", "has a learning history that is not trials with scores"),
    ("a number for the credit", "has a credit that is not text"),
    ("result.json nested too deeply", "result.json cannot be read (its JSON is nested too deeply)"),
])
def test_a_damaged_finished_run_is_named_and_redone_to_the_same_result(fresh, tmp_path, damage, words):
    """Whatever is damaged is named in a line and not used; what is left (the trials of
    history.json) is told again, so the result is still the uninterrupted run's."""
    out, want, _ = fresh
    _copy(out, tmp_path)
    npz, res, hist = (tmp_path / f for f in ("test_trajectories.npz", "result.json", "history.json"))
    r, h = json.loads(res.read_text()), json.loads(hist.read_text())
    if damage == "truncate npz":
        npz.write_bytes(npz.read_bytes()[:500])
    elif damage == "drop an array":
        with np.load(npz) as z:
            arrays = {k: z[k] for k in z.files if k != "v_finger"}
        np.savez_compressed(npz, **arrays)
    elif damage == "a NaN in a trajectory":
        with np.load(npz) as z:
            arrays = {k: z[k] for k in z.files}
        arrays["s_finger"][2, 7] = np.nan
        np.savez_compressed(npz, **arrays)
    elif damage == "npz of fewer presses":
        with np.load(npz) as z:
            arrays = {k: (z[k][:4] if z[k].ndim else z[k]) for k in z.files}
        np.savez_compressed(npz, **arrays)
    elif damage == "no command":
        del r["command"]
    elif damage == "infinite measure":
        r["activation_success"] = float("inf")
    elif damage == "a p-center that is not a record":
        r["p_centers"][0] = None
    elif damage == "text for an integrated p-center":
        r["pc_o"][0] = "x"
    elif damage == "a history of nulls":
        r["history"] = [None] * len(r["history"])
    elif damage == "a number for the credit":
        r["credit"] = 5
    elif damage == "NaN hindsight score":
        res.unlink()
        i = next(i for i, e in enumerate(h["trials"]) if e.get("hindsight_x") is not None)
        h["trials"][i]["hindsight_score"] = float("nan")
    if damage == "result.json nested too deeply":  # deeper than Python's JSON reader can go
        res.write_text("[" * 200_000 + "]" * 200_000)
    elif res.exists():
        res.write_text(json.dumps(r))
    hist.write_text(json.dumps(h))
    lines = []
    got = train("tactile", trials=12, seed=4, out=tmp_path, settings=ST, progress=lines.append, figures=False,
                resume=True)
    if words is None:  # the trials before the damaged one are told again, the rest trained: the same result
        assert got["resumed_trials"] == i
        assert any(f"trial {i + 1} of" in ln and f"the {i} before it are told again" in ln for ln in lines), lines
    else:
        assert got["resumed_trials"] == 12 and any(words in ln for ln in lines), lines
    _same(got, want)


def test_a_finished_run_without_its_figures_gets_them(fresh, tmp_path):
    """Resuming a finished run draws the figures it lacks and nothing else: without
    animations the PNGs only, and a later resume with them adds the GIF; the result is the
    finished one each time (figures and animations are outputs, not inputs)."""
    out, want, _ = fresh
    _copy(out, tmp_path)
    pngs = ("dv.png", "fd.png", "p_centers.png", "convergence.png", "test_press_001.png")
    lines = []
    got = train("tactile", trials=12, seed=4, out=tmp_path, settings=ST, progress=lines.append, resume=True,
                animations=False)
    assert any("drawing the figures the finished run lacks" in ln for ln in lines)
    assert all((tmp_path / f).stat().st_size > 0 for f in pngs)
    assert not (tmp_path / "test_press_001.gif").exists()
    _same(got, want)
    lines = []
    train("tactile", trials=12, seed=4, out=tmp_path, settings=ST, progress=lines.append, resume=True,
          animations=False)
    assert not any("lacks" in ln for ln in lines), lines  # nothing missing that was asked for
    lines = []
    got = train("tactile", trials=12, seed=4, out=tmp_path, settings=ST, progress=lines.append, resume=True)
    assert any("drawing the figures the finished run lacks" in ln for ln in lines)
    assert (tmp_path / "test_press_001.gif").stat().st_size > 0
    _same(got, want)


def _strict(path):
    """Parse like jq, R's jsonlite or JavaScript: a bare NaN or Infinity is not JSON."""
    def refuse(token):
        raise AssertionError(f"{path.name} holds {token}, which is not JSON")
    return json.loads(path.read_text(), parse_constant=refuse)


def test_results_are_standard_json_with_null_for_a_missing_cue(fmu_dir, tmp_path):
    """Mid-air presses never touch a surface, so both mechanoreceptive p-centers are missing:
    result.json holds them as null (not NaN, which other JSON readers refuse), and a resumed
    finished run gives them back as the NaN that train returned."""
    import math

    st = Settings(test_presses=4)
    first = train("midair", trials=2, seed=1, out=tmp_path, settings=st, progress=None, figures=False)
    saved = _strict(tmp_path / "result.json")
    _strict(tmp_path / "history.json")
    assert len(saved["p_centers"]) == 4
    assert all(pc["mech_indent"] is None and pc["mech_retract"] is None for pc in saved["p_centers"])
    assert all(math.isnan(pc["mech_indent"]) for pc in first["p_centers"])
    assert all(math.isfinite(pc["proprio"]) for pc in saved["p_centers"])  # the finger always moves
    lines = []
    again = train("midair", trials=2, seed=1, out=tmp_path, settings=st, progress=lines.append, figures=False,
                  resume=True)
    assert any("is a finished run with these inputs" in ln for ln in lines), lines
    for a, b in zip(again["p_centers"], first["p_centers"]):
        assert a.keys() == b.keys()
        for k in a:
            assert a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])), k
    _same(again, first)


def test_a_ctrl_c_while_the_figures_are_drawn_finishes_them_and_stops_the_table(fmu_dir, tmp_path, monkeypatch):
    """A first Ctrl-C while a button's figures are drawn is taken after them: that button's
    result and figures are whole and in the table, the next button never starts, and the
    table says it was interrupted (exit 130 on the command line)."""
    import os
    import signal

    from pyneuromech import protocol

    draw = protocol._figures

    def interrupted_drawing(outdir, kind, result, tests, *rest):
        os.kill(os.getpid(), signal.SIGINT)  # as a Ctrl-C lands here
        draw(outdir, kind, result, tests, *rest)

    monkeypatch.setattr(protocol, "_figures", interrupted_drawing)
    t = table2(trials=2, seed=1, out=tmp_path, buttons=("linear", "tactile"), settings=ST, progress=None)
    assert t["interrupted"] is True and list(t["buttons"]) == ["linear"]
    assert t["buttons"]["linear"]["interrupted"] is False and t["buttons"]["linear"]["trials"] == 2
    assert all((tmp_path / "linear" / f).is_file() for f in protocol.figure_files())
    assert not (tmp_path / "tactile").exists()
    saved = json.loads((tmp_path / "table2.json").read_text())["buttons"]
    assert list(saved) == ["linear"]


def test_an_interrupt_while_the_trajectories_are_written_leaves_no_half_file(fresh, tmp_path, monkeypatch):
    """A second Ctrl-C (or a full disk) while test_trajectories.npz is written: the error goes
    on, and neither the file nor its .tmp is left behind (a finished file is never half)."""
    from pyneuromech import protocol

    _, _, r = fresh
    real = np.savez_compressed

    def interrupted(fh, **arrays):
        real(fh, **{k: arrays[k] for k in list(arrays)[:2]})  # part of it written
        raise KeyboardInterrupt

    monkeypatch.setattr(protocol.np, "savez_compressed", interrupted)
    with pytest.raises(KeyboardInterrupt):
        protocol._save_trajectories(tmp_path, r["_tests"])
    assert list(tmp_path.iterdir()) == []


def test_the_test_press_table_has_the_results_measures_as_its_means(fresh, tmp_path):
    """test_presses.csv, one row per test press: its columns' means are result.json's
    measures (Table 2's: mean and SD of perceptual error, SD of activation time, success,
    peak force; and peak velocity, contact rate), its start heights and onsets the presses'
    own; a resumed finished run that lacks the file writes the same file again."""
    import csv
    import math

    from pyneuromech.protocol import TEST_PRESS_COLUMNS

    out, want, r = fresh
    text = (out / "test_presses.csv").read_text()
    rows = list(csv.DictReader(text.splitlines()))
    assert len(rows) == want["presses"] == len(r["_tests"])
    assert list(rows[0]) == list(TEST_PRESS_COLUMNS)

    def col(name):
        return np.array([float(x[name]) for x in rows if x[name] != ""])

    err = col("perceptual_error_ms")
    assert err.size == want["presses_with_p_center"]
    assert err.mean() == pytest.approx(want["perceptual_error_ms"], rel=1e-5)
    assert err.std(ddof=1) == pytest.approx(want["perceptual_error_sd_ms"], rel=1e-5)
    assert col("activation_time_ms").std(ddof=1) == pytest.approx(want["activation_time_sd_ms"], rel=1e-5)
    assert col("activated").mean() == pytest.approx(want["activation_success"], abs=1e-12)
    assert col("activated").sum() == col("activation_time_ms").size
    assert col("peak_muscle_force_n").mean() == pytest.approx(want["peak_muscle_force_n"], rel=1e-5)
    assert col("peak_velocity_m_s").mean() == pytest.approx(want["peak_velocity_m_s"], rel=1e-5)
    assert col("contact").mean() == pytest.approx(want["contact_rate"], abs=1e-12)
    for feat, stem in (("TBC", "bump_compress"), ("TBR", "bump_release"), ("G", "ground"), ("make", "activation")):
        v = col(f"{stem}_velocity_m_s")  # result.json's dv_features, press by press
        assert v.size == want["dv_features"][feat]["presses"], feat
        assert v.mean() == pytest.approx(want["dv_features"][feat]["velocity_m_s"], rel=1e-5, abs=1e-9), feat
    assert col("activation_velocity_m_s").size == col("activated").sum()
    signed = col("signed_error_ms")
    assert np.allclose(np.abs(signed), err, rtol=1e-5, atol=1e-6)
    for x, a in zip(rows, r["_tests"]):
        assert float(x["start_height_mm"]) == pytest.approx(a.start_height * 1e3, rel=1e-5)
        assert float(x["onset_ms"]) == pytest.approx(a.onset * 1e3, rel=1e-5)
        pco = a.percept.pc_o
        assert (x["pc_o_ms"] == "") == (not math.isfinite(pco))
    _copy(out, tmp_path)
    (tmp_path / "test_presses.csv").unlink()
    train("tactile", trials=12, seed=4, out=tmp_path, settings=ST, progress=None, figures=False, resume=True)
    assert (tmp_path / "test_presses.csv").read_text() == text


@pytest.mark.parametrize("kind", ["table2", "compare"])
def test_a_case_whose_tests_were_cut_short_leaves_the_tables_without_figures_until_resumed(fmu_dir, tmp_path, kind):
    """A Ctrl-C during a case's test presses means "stop now": the tables and test_presses.csv
    are written at once, no table-level figure is drawn (nor linked: the .md says why), and
    --resume tests the case again and draws them all."""
    import os
    import signal

    def ctrl_c_in_the_tests(msg):
        if msg.startswith("[linear] testing the best command"):
            os.kill(os.getpid(), signal.SIGINT)  # as a Ctrl-C lands here

    stem = {"table2": "table2", "compare": "compare"}[kind]
    figs = {"table2": ["table2.png", "p_center_errors.png", "dv_curves.png", "fd_curves.png"],
            "compare": ["compare.png", "dv_curves.png", "fd_curves.png", "compare.gif"]}[kind]

    def run(progress, resume=False):
        if kind == "table2":
            return table2(trials=2, seed=1, out=tmp_path, buttons=("linear", "tactile"), settings=ST,
                          progress=progress, resume=resume)
        return compare([Design("linear", "linear"), Design("tactile", "tactile")], trials=2, seed=1, out=tmp_path,
                       settings=ST, progress=progress, resume=resume)

    t = run(ctrl_c_in_the_tests)
    rows = t["buttons" if kind == "table2" else "designs"]
    assert t["interrupted"] is True and list(rows) == ["linear"]  # tactile never started
    cut = json.loads((tmp_path / "linear" / "result.json").read_text())
    assert cut["tests_interrupted"] is True and cut["presses"] == 1
    assert not [f for f in figs if (tmp_path / f).exists()]
    md = (tmp_path / f"{stem}.md").read_text()
    assert "Figures: not drawn" in md and not any(f"({f})" in md for f in figs)
    assert (tmp_path / "test_presses.csv").read_text().count("\n") == 2  # a header and the one press
    t = run(None, resume=True)
    rows = t["buttons" if kind == "table2" else "designs"]
    assert t["interrupted"] is False and list(rows) == ["linear", "tactile"]
    assert rows["linear"]["presses"] == ST.test_presses
    assert all((tmp_path / f).is_file() for f in figs)
    md = (tmp_path / f"{stem}.md").read_text()
    assert "not drawn" not in md and all(f"[{f}]({f})" in md for f in figs)


def test_a_setting_of_the_separate_path_alone_does_not_retrain_a_fused_run(fresh, monkeypatch):
    """The fused path never reads h_coupled or muscle_steps: a finished fused run is kept
    when they change; on the separate path they are inputs like any other."""
    from types import SimpleNamespace

    from pyneuromech import protocol

    out, want, _ = fresh

    def no_press(*a, **k):
        raise AssertionError("pressed")

    monkeypatch.setattr(protocol.Presser, "press", no_press)
    other = Settings(test_presses=6, h_coupled=5e-5, muscle_steps=2)
    got = train("tactile", trials=12, seed=4, out=out, settings=other, progress=None, figures=False, resume=True)
    for m in protocol.METRICS:
        assert got[m] == want[m], m
    ins = {p: [protocol._inputs(SimpleNamespace(path=p, fmus=[]), "tactile", 4, False, st, None, None)
               for st in (ST, other)] for p in ("fused", "coupled")}
    assert ins["fused"][0] == ins["fused"][1]
    assert ins["coupled"][0] != ins["coupled"][1]
    assert ins["coupled"][1]["settings"]["muscle_steps"] == 2 and "muscle_steps" not in ins["fused"][1]["settings"]


def test_a_ctrl_c_while_the_test_presses_are_written_loses_none_of_them(fmu_dir, tmp_path, monkeypatch, capsys):
    """A Ctrl-C while test_trajectories.npz is written is taken after result.json, the
    trajectories and test_presses.csv are whole: one line, exit 130, no figures; --resume
    keeps the run (no press) and draws them."""
    import os
    import signal

    from pyneuromech import cli, protocol

    real = np.savez_compressed

    def ctrl_c_while_saving(fh, **arrays):
        os.kill(os.getpid(), signal.SIGINT)  # as a Ctrl-C lands here
        real(fh, **arrays)

    monkeypatch.setattr(protocol.np, "savez_compressed", ctrl_c_while_saving)
    out = tmp_path / "run"
    argv = ["train", "--button", "linear", "--trials", "2", "--out", str(out), "--set", "test_presses=6",
            "--no-animations"]
    assert cli.main(argv) == 130
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "interrupted while the test presses were written" in err[0], err
    res = json.loads((out / "result.json").read_text())
    assert res["interrupted"] is False and res["presses"] == 6
    with np.load(out / "test_trajectories.npz") as z:
        assert z["s_finger"].shape[0] == 6
    assert (out / "test_presses.csv").read_text().count("\n") == 7
    assert not list(out.glob("*.png")) and not list(out.glob("*.tmp"))
    monkeypatch.setattr(protocol.np, "savez_compressed", real)

    def no_press(*a, **k):
        raise AssertionError("pressed")

    monkeypatch.setattr(protocol.Presser, "press", no_press)
    assert cli.main(argv + ["--resume"]) == 0
    assert "not trained again" in capsys.readouterr().out
    assert all((out / f).is_file() for f in protocol.figure_files(animations=False))


def test_a_fresh_run_into_a_folder_of_an_earlier_one_sets_it_aside_whole(fmu_dir, tmp_path):
    """Without --resume, a run into a folder that holds an earlier run moves the earlier run's
    files (result, trajectories, history, figures, the animation a run without animations
    would not redraw) into superseded-1, saying so; a file that is no run's stays where it is."""
    st = Settings(attempts=2, test_presses=2)
    (tmp_path / "notes.txt").write_text("mine")
    first = train("linear", trials=1, seed=1, out=tmp_path, settings=st, progress=None)
    said: list[str] = []
    second = train("linear", trials=1, seed=7, out=tmp_path, settings=st, progress=said.append, animations=False)
    old = tmp_path / "superseded-1"
    assert any("held an earlier run: moved to" in s and str(old) in s for s in said), said
    assert json.loads((old / "result.json").read_text())["seed"] == first["seed"] == 1
    assert json.loads((tmp_path / "result.json").read_text())["seed"] == second["seed"] == 7
    assert (old / "test_press_001.gif").is_file() and not (tmp_path / "test_press_001.gif").exists()
    assert {"history.json", "test_trajectories.npz", "dv.png", "test_presses.csv"} <= {p.name for p in old.iterdir()}
    assert (tmp_path / "notes.txt").read_text() == "mine" and not (old / "notes.txt").exists()


def test_a_fresh_comparison_sets_the_earlier_one_aside_with_its_designs(fmu_dir, tmp_path):
    """A design compared before but not now does not stay beside the new table as if it were
    one of its designs: the earlier comparison, its tables and design folders, goes into
    superseded-1; --resume instead keeps what is there."""
    st = Settings(attempts=2, test_presses=2)
    compare([Design("linear"), Design("tactile")], trials=1, out=tmp_path, settings=st, animations=False,
            progress=None)
    said: list[str] = []
    compare([Design("linear")], trials=1, out=tmp_path, settings=st, animations=False, progress=said.append)
    old = tmp_path / "superseded-1"
    assert any("held an earlier table" in s for s in said), said
    assert (old / "tactile" / "result.json").is_file() and not (tmp_path / "tactile").exists()
    assert list(json.loads((old / "compare.json").read_text())["designs"]) == ["linear", "tactile"]
    assert list(json.loads((tmp_path / "compare.json").read_text())["designs"]) == ["linear"]
    compare([Design("linear")], trials=1, out=tmp_path, settings=st, animations=False, progress=None, resume=True)
    assert not (tmp_path / "superseded-2").exists()


def test_a_fresh_table_moves_only_what_the_earlier_table_names(fmu_dir, tmp_path):
    """Only the earlier table's own files and the case folders its JSON names go aside: another
    run's folder beside it (a train run, a folder of the user's with a CSV of a table's name)
    stays; a folder holding no table at its top is left alone (each case's run sees to its own)."""
    st = Settings(attempts=2, test_presses=2)
    other = tmp_path / "train-linear"
    train("linear", trials=1, out=other, settings=st, progress=None, figures=False)
    mine = tmp_path / "mydata"
    mine.mkdir()
    (mine / "sweep.csv").write_text("x\n1\n")
    compare([Design("linear")], trials=1, out=tmp_path, settings=st, animations=False, progress=None)
    assert not (tmp_path / "superseded-1").exists()  # no earlier table at the top: nothing moved
    compare([Design("tactile")], trials=1, out=tmp_path, settings=st, animations=False, progress=None)
    old = tmp_path / "superseded-1"
    assert sorted(p.name for p in old.iterdir() if p.is_dir()) == ["linear"]
    assert (other / "result.json").is_file() and (mine / "sweep.csv").is_file()
    assert list(json.loads((tmp_path / "compare.json").read_text())["designs"]) == ["tactile"]


def test_a_force_curves_credit_goes_aside_with_its_run(fmu_dir, tmp_path):
    """CREDIT.txt (a run with a measured curve) belongs to that run: a later run without one
    into the same folder moves it aside, and does not leave it claiming the new run."""
    from pyneuromech.protocol import _run_outputs, _supersede_earlier_run

    (tmp_path / "result.json").write_text("{}")
    (tmp_path / "CREDIT.txt").write_text("Force curves: ...")
    (tmp_path / "test_press_002.csv").write_text("t\n")
    assert {"CREDIT.txt", "result.json", "test_press_002.csv"} <= set(_run_outputs(tmp_path))
    _supersede_earlier_run(tmp_path, "linear", lambda s: None)
    assert (tmp_path / "superseded-1" / "CREDIT.txt").is_file() and not (tmp_path / "CREDIT.txt").exists()


@pytest.mark.parametrize("kind", ["table2", "compare", "sweep"])
def test_a_ctrl_c_during_a_later_seed_is_named_in_the_summary_over_seeds(fmu_dir, tmp_path, kind):
    """A Ctrl-C during seed 2's first case: the summary over seeds (table2_seeds, compare_seeds,
    sweep_seeds .md and .json) names seed 2 as cut short, its case as trained in part and the
    next as not started, and seed 2's own CSV gives that row's trials and interruption."""
    import csv
    import os
    import signal

    from pyneuromech.experiments import table2_seeds
    from pyneuromech.seeds import compare_seeds, sweep_seeds

    seed = {"now": None}

    def ctrl_c_in_seed_2(msg):
        if msg.startswith("== seed "):
            seed["now"] = int(msg.split()[2])
        elif seed["now"] == 2 and "[linear] trial 2/3" in msg:
            os.kill(os.getpid(), signal.SIGINT)  # as a Ctrl-C lands here

    kw = dict(trials=3, out=tmp_path, settings=ST, progress=ctrl_c_in_seed_2, animations=False)
    if kind == "table2":
        data, first, second, col = table2_seeds([1, 2], buttons=("linear", "tactile"), **kw), "linear", "tactile", None
    elif kind == "compare":
        data, first, second, col = compare_seeds([Design("linear"), Design("tactile")], [1, 2], **kw), "linear", \
            "tactile", "design"
    else:
        data, first, second, col = sweep_seeds("linear", "omega", ["0", "0.33"], [1, 2], **kw), "0", "0.33", "omega"
    assert data["complete"] is False and data["seeds"] == [1, 2]
    assert data["cut_short"] == {"seeds": {2: [f"{first} 2 of 3 trials", f"{second} not started"]}}
    caption = (tmp_path / f"{kind}_seeds.md").read_text().splitlines()[0]
    assert "over seeds [1, 2]" in caption, caption
    assert (f"Cut short by Ctrl-C: seed 2 ({first} 2 of 3 trials, {second} not started; its rows count in the means "
            f"as far as they ran); the same command with --resume goes on.") in caption, caption
    saved = json.loads((tmp_path / f"{kind}_seeds.json").read_text())
    assert saved["cut_short"] == {"seeds": {"2": [f"{first} 2 of 3 trials", f"{second} not started"]}}
    rows = list(csv.DictReader((tmp_path / "seed-2" / f"{kind}.csv").read_text().splitlines()))
    if kind == "table2":  # a row per measure, a column per button: trials and interrupted are rows too
        by = {r["metric"]: r for r in rows}
        assert by["trials"][first] == "2" and by["interrupted"][first] == "1"
    else:
        assert [(r[col], r["trials"], r["interrupted"]) for r in rows] == [(first, "2", "1")]
    full = list(csv.DictReader((tmp_path / "seed-1" / f"{kind}.csv").read_text().splitlines()))
    assert all(r["interrupted"] == "0" for r in full if kind != "table2") and len(full) >= 2
