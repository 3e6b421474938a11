"""The one-call functions `table2`, `compare` and `sweep` as Python calls them: a design named
after a shipped button is that button, designs given as text are read as the command line
reads them, a bad argument is refused by its Python name before any folder is made, a batch
names every design it cannot use, and the tables say what a Ctrl-C left out."""
from __future__ import annotations

import csv
import json

import pytest

from pyneuromech import experiments
from pyneuromech.experiments import Design, compare, designs_of, sweep, table2, table2_seeds
from pyneuromech.protocol import ProtocolError, Settings

ST = Settings(test_presses=2)


def test_a_design_named_after_a_shipped_button_is_that_button():
    for b in ("linear", "tactile", "touch", "midair"):
        assert Design(b).button == b
    assert Design("mx-blue", button_parameters={"x_make": 2e-3}).button == "linear"  # a curve: the linear table
    assert Design("tactile", button="tactile").button == "tactile"
    assert Design("tactile", button="linear", model=(("x_make", 0.0015),)).button == "linear"  # a design of its own
    with pytest.raises(ProtocolError) as e:  # nothing of its own: its row would read as the tactile button
        Design("tactile", button="linear")
    for w in ("Design('tactile', button='linear')", "named after the shipped button tactile", "Design('tactile')"):
        assert w in str(e.value), str(e.value)


def test_designs_as_text_are_read_as_the_command_line_reads_them():
    got = designs_of(["linear", "tactile:x_make=0.0015", Design("touch")], progress=None)
    assert [(d.name, d.button, d.model) for d in got] == [
        ("linear", "linear", ()), ("tactile:x_make=0.0015", "tactile", (("x_make", 0.0015),)), ("touch", "touch", ())]
    assert [d.name for d in designs_of(["linear", "linear"], progress=None)] == ["linear", "linear-2"]
    assert [d.button for d in designs_of("midair", progress=None)] == ["midair"]  # one design, not its letters


def test_compare_of_shipped_buttons_by_name_trains_each_and_shows_its_button(fmu_dir, tmp_path):
    t = compare(["linear", Design("tactile")], trials=1, seed=2, out=tmp_path, settings=ST, progress=None)
    assert {n: r["button"] for n, r in t["designs"].items()} == {"linear": "linear", "tactile": "tactile"}
    md = (tmp_path / "compare.md").read_text()
    assert "| design | button | perceptual error |" in md and "| tactile | tactile |" in md
    rows = list(csv.DictReader((tmp_path / "compare.csv").read_text().splitlines()))
    assert [(r["design"], r["button"], r["trials"], r["presses"], r["interrupted"]) for r in rows] == [
        ("linear", "linear", "1", "2", "0"), ("tactile", "tactile", "1", "2", "0")]


@pytest.mark.parametrize("call, words", [
    (lambda o: table2(trials=0, out=o), ["trials=0", "1..10,000"]),
    (lambda o: table2(seed=-1, out=o), ["seed=-1", "0..4294967295"]),
    (lambda o: table2(jobs=0, out=o), ["jobs=0", "at least 1"]),
    (lambda o: table2(omega=-1, out=o), ["omega=-1", "0..1000"]),
    (lambda o: table2(buttons="tuch", out=o), ["buttons='tuch'", "'tuch' is none", "linear, tactile, touch, midair"]),
    (lambda o: table2(buttons=[], out=o), ["buttons=[]", "a shipped button or a list"]),
    (lambda o: table2_seeds([1, 1], out=o), ["seeds=[1, 1]", "distinct"]),
    (lambda o: compare([], out=o), ["one or more designs"]),
    (lambda o: compare(["linear", "squishy"], out=o), ["'squishy'", "neither a button"]),
    (lambda o: compare(["linear"], trials=2.5, out=o), ["trials=2.5", "whole number"]),
    (lambda o: sweep("touch", "omga", [0], out=o), ["sweep omga=0", "known: omega, window"]),
    (lambda o: sweep("touch", "omega", [0.1, 0.1], out=o), ["distinct values of omega"]),
    (lambda o: sweep("touch", "omega", None, out=o), ["values=None", "a list (or one value)"]),
    (lambda o: sweep("touch", "noise.sigma_v", [0.01], settings=Settings.from_assignments(["noise.sigma_v=0.05"]),
                     out=o), ["sweep noise.sigma_v", "settings= sets noise.sigma_v too"]),
    (lambda o: sweep("touch", "omega", [0], jobs=0, out=o), ["jobs=0"]),
])
def test_a_bad_python_argument_is_refused_by_its_name_before_any_folder(tmp_path, call, words):
    with pytest.raises(ProtocolError) as e:
        call(tmp_path / "o")
    for w in words:
        assert w in str(e.value), (w, str(e.value))
    assert "--" not in str(e.value)  # no command-line flag: Python gave no flag
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("fn", ["table2", "compare", "sweep"])
def test_out_an_existing_file_is_refused_by_name(tmp_path, fn):
    f = tmp_path / "afile"
    f.write_text("x")
    call = {"table2": lambda: table2(trials=1, out=f), "compare": lambda: compare(["linear"], trials=1, out=f),
            "sweep": lambda: sweep("touch", "omega", [0], trials=1, out=f)}[fn]
    with pytest.raises(ProtocolError, match=r"^out='.*afile' is a file, not a folder; give a folder to write to$"):
        call()
    with pytest.raises(ProtocolError, match=r"lies under the file"):
        table2(trials=1, out=f / "sub")


class _Checked(Exception):
    pass


def test_one_button_and_one_value_are_taken_as_one(tmp_path, monkeypatch):
    """``buttons="touch"`` is the touch button (not 't', 'o', ...) and a sweep of one value
    ``0.3`` a sweep of [0.3]: both reach the check of model parameters, the last before training."""
    seen = []

    def spy(button, settings, **kw):
        seen.append((button, settings))
        raise _Checked

    monkeypatch.setattr(experiments, "check_model_parameters", spy)
    monkeypatch.setattr("pyneuromech.paths.ensure_fmus", lambda *a, **k: None)
    with pytest.raises(_Checked):
        table2(trials=1, out=tmp_path / "t", buttons="touch", progress=None)
    assert seen[0][0] == "touch"
    runs = experiments._sweep_values("omega", 0.3, None, 0.33)
    assert [(label, w) for label, _, w in runs] == [("omega=0.3", 0.3)]


def test_sweep_returns_the_values_as_the_settings_hold_them(fmu_dir, tmp_path):
    t = sweep("touch", "omega", [0, "0.33"], trials=1, seed=2, out=tmp_path / "w", settings=ST, progress=None)
    assert t["values"] == [0.0, 0.33] and t["labels"] == ["0", "0.33"]
    assert list(t["rows"]) == ["omega=0", "omega=0.33"]  # the rows keep their labels as given
    assert json.loads((tmp_path / "w" / "sweep.json").read_text())["values"] == ["0", "0.33"]
    rows = list(csv.DictReader((tmp_path / "w" / "sweep.csv").read_text().splitlines()))
    assert [(r["omega"], r["trials"], r["interrupted"]) for r in rows] == [("0", "1", "0"), ("0.33", "1", "0")]
    assert experiments._setting_value("test_presses", ST, 0.33) == 2
    assert experiments._setting_value("noise.sigma_v", ST, 0.33) == ST.noise.sigma_v


def test_a_batch_names_every_design_it_cannot_use(fmu_dir, tmp_path):
    """A folder of two broken button FMUs and two corrupt force curves: the error names all
    four (how many, and each on a line of its own), and nothing trains."""
    folder = tmp_path / "batch"
    folder.mkdir()
    for name in ("BrokenA.fmu", "BrokenB.fmu"):
        (folder / name).write_bytes((fmu_dir / "LinearButton.fmu").read_bytes()[:5000])
    for name in ("bad-a.csv", "bad-b.csv"):
        (folder / name).write_text("displacement,force\n0.0,0.0\n0.5,abc\n")
    with pytest.raises(Exception) as e:
        compare(["linear", str(folder)], trials=1, out=tmp_path / "o", progress=None)
    msg = str(e.value)
    assert msg.startswith("4 designs cannot be compared"), msg
    for name in ("bad-a.csv", "bad-b.csv", "BrokenA.fmu", "BrokenB.fmu"):
        assert sum(name in line for line in msg.splitlines()) == 1, (name, msg)
    assert not (tmp_path / "o").exists()
    with pytest.raises(Exception) as e:  # Design objects too: every button FMU is checked
        compare([Design("A", button_fmu=str(folder / "BrokenA.fmu")), Design("B", button_fmu=str(folder / "BrokenB.fmu"))],
                trials=1, out=tmp_path / "o", progress=None)
    assert str(e.value).startswith("2 designs cannot be compared") and "BrokenB.fmu" in str(e.value)
    with pytest.raises(Exception) as e:  # one alone: its own error, as before
        compare(["linear", str(folder / "BrokenA.fmu")], trials=1, out=tmp_path / "o", progress=None)
    assert "BrokenA.fmu" in str(e.value) and "cannot be compared" not in str(e.value)


def test_the_summary_over_seeds_names_a_seed_cut_short():
    per_seed = {1: {"linear": {"trials": 5}, "tactile": {"trials": 5}},
                2: {"linear": {"trials": 2, "interrupted": True}}}
    cut = experiments.seeds_cut_short(per_seed, ["linear", "tactile"], 5, [1, 2, 3])
    assert cut == {"seeds": {2: ["linear 2 of 5 trials", "tactile not started"]}, "not_run": [3]}
    line = experiments.seeds_cut_short_line(cut)
    assert line == (" Cut short by Ctrl-C: seed 2 (linear 2 of 5 trials, tactile not started; its rows count in the "
                    "means as far as they ran); seed 3 not run; the same command with --resume goes on.")
    tests_only = {1: {"linear": {"trials": 5, "interrupted": True, "tests_interrupted": True}}}
    assert experiments.seeds_cut_short(tests_only, ["linear"], 5, [1]) == {"seeds": {1: ["linear fewer test presses"]}}
    assert experiments.seeds_cut_short_line({}) == ""
