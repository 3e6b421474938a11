"""Checks of what a design or a Python call gives before it trains (an audit's findings): the
exercise press of a button FMU with the design's own parameters, what a force-curve run
records and is called, a mistyped --set setting, and the Python API's argument types."""
from __future__ import annotations

from pathlib import Path

import pytest

from pyneuromech import forcecurves as fc
from pyneuromech.protocol import (ProtocolError, Settings, _preflight, design_label, force_curve_record,
                                  simulate_press, train)

ROOT = Path(__file__).resolve().parents[1]
CURVES = ROOT.parent / "shared" / "data" / "force-curves"
needs_data = pytest.mark.skipif(not (CURVES / "cherry-mx-blue.csv").is_file(),
                                reason=f"measured force curves not found at {CURVES}")

#: the smallest training: one trial of one attempt, one test press
TINY = dict(attempts=1, test_presses=1)
#: beyond the toy button's travel (its spring, 400 N/m, takes the ~5 N exercise to about 12 mm)
FAR = 0.05


# -- 1. a button FMU's exercise press has the parameters the training sets --------------------------

def _warnings(lines):
    return [ln for ln in lines if "warning:" in ln]


def test_the_exercise_press_has_the_designs_make_point(toy_fmus):
    """x_make set for the design (or by --set model.x_make) beyond the button's travel: the
    exercise press before training says so, as it does for an FMU whose own x_make is that
    deep; at the FMU's default make point it says nothing."""
    lines: list[str] = []
    _preflight(toy_fmus["button"], lines.append, "linear", Settings())
    assert _warnings(lines) == []
    _preflight(toy_fmus["button"], lines.append, "linear", Settings(model=(("x_make", FAR),)))
    (line,) = _warnings(lines)
    assert "ToyButton.fmu" in line and "x_b reaches only" in line and f"below x_make = {FAR:g}" in line, line
    assert f"x_make={FAR:g}" in line and "\n" not in line  # which parameter the exercise pressed with


def test_training_a_button_fmu_with_a_make_point_out_of_reach_warns(toy_fmus, tmp_path):
    """train --button-fmu F --set model.x_make=...: the warning line comes before the trials."""
    lines: list[str] = []
    r = train("linear", trials=1, button_fmu=toy_fmus["button"], out=tmp_path / "o", figures=False,
              settings=Settings(model=(("x_make", FAR),), **TINY), progress=lines.append)
    (line,) = _warnings(lines)
    assert lines.index(line) < next(i for i, ln in enumerate(lines) if "trial 1/1" in ln)
    assert "x_b reaches only" in line and f"x_make={FAR:g}" in line
    assert r["activation_success"] == 0.0


def test_compare_warns_of_a_designs_make_point_out_of_reach(toy_fmus, tmp_path, capsys):
    """`compare linear F.fmu:x_make=0.05` (the audit's case): the design's line warns."""
    from pyneuromech.cli import main

    args = ["compare", f"{toy_fmus['button']}:x_make={FAR}", "--trials", "1", "--set", "attempts=1",
            "--set", "test_presses=1", "--no-animations", "--out", str(tmp_path / "c")]
    assert main(args) == 0
    (line,) = _warnings(capsys.readouterr().out.splitlines())
    assert line.startswith(f"ToyButton:x_make={FAR}: ") and "x_b reaches only" in line, line


# -- 2. a force-curve run records its curve and is named after it ------------------------------------

def test_the_design_label_names_the_curve_or_the_fmu():
    assert design_label({"button": "linear"}) == "linear"
    assert design_label({"button": "linear", "button_fmu": "/x/Dome.fmu"}) == "Dome.fmu"
    assert design_label({"button": "tactile", "force_curve": {"path": "/d/cherry-mx-blue.csv"}}) == "cherry-mx-blue.csv"
    assert force_curve_record(None) is None
    assert force_curve_record({"make_mm": 2.0, "break_mm": 1.9, "origin": "assumed"}) is None  # no file named


@needs_data
def test_a_force_curve_run_records_its_file_and_make_break(tmp_path):
    """result.json of a run on a measured curve: its documented keys as before (button is the
    table button), plus force_curve with the file, its switch and the make/break used; the
    figures' label is the curve's file name."""
    curve = CURVES / "cherry-mx-blue.csv"
    _, params, points = fc.load_switch(curve, warn=None)
    assert points.file == str(curve.resolve()) and points.switch == "Cherry MX Blue"
    r = train("linear", trials=1, out=tmp_path / "o", figures=False, settings=Settings(**TINY), progress=None,
              button_parameters=params, credit=fc.CREDIT, switch_points=points.as_json())
    assert r["button"] == "linear" and r["credit"] == fc.CREDIT
    for key in ("perceptual_error_ms", "activation_success", "command", "trials", "seed"):
        assert key in r
    assert r["force_curve"] == {"path": str(curve.resolve()), "switch": "Cherry MX Blue", "make_mm": 2.2,
                                "break_mm": 2.1}
    assert design_label(r) == "cherry-mx-blue.csv"
    saved = (tmp_path / "o" / "result.json").read_text()
    assert '"force_curve"' in saved and "cherry-mx-blue.csv" in saved


# -- 4. a mistyped --set setting: did you mean ... -------------------------------------------------

@pytest.mark.parametrize("item, words", [
    ("test_press=50", ["--set 'test_press=50'", "test_press is no protocol setting", "did you mean test_presses"]),
    ("x_make=0.001", ["x_make is no protocol setting", "did you mean model.x_make?"]),
    ("finger.c_f=3", ["did you mean model.finger.c_f?"]),
    ("noise.sigma_x=1", ["did you mean noise.sigma_"]),
    ("Window=2", ["did you mean window?"]),
    ("colour=blue", ["--set 'colour=blue'", "colour is no protocol setting;", "known:"]),  # nothing near: the list
])
def test_an_unknown_setting_suggests_the_nearest(item, words):
    with pytest.raises(ProtocolError) as e:
        Settings.from_assignments([item])
    msg = str(e.value)
    assert "\n" not in msg and all(w in msg for w in words), msg
    if "did you mean" not in msg:
        assert "did you mean" not in " ".join(words)


# -- 5. the Python API's argument types -------------------------------------------------------------

@pytest.mark.parametrize("kw, error, words", [
    (dict(trials=2.5), TypeError, ["train(trials=2.5)", "trials must be a whole number", "float"]),
    (dict(trials=True), TypeError, ["trials must be a whole number", "bool"]),
    (dict(trials=0), ValueError, ["train(trials=0)", "trials must lie in 1..10,000"]),
    (dict(omega="0.3"), TypeError, ["train(omega='0.3')", "omega must be a number", "str"]),
    (dict(settings={"attempts": 1}), TypeError, ["settings must be a protocol.Settings", "dict"]),
    (dict(button_parameters={"x_make": "2"}), TypeError, ["button_parameters", "'x_make'"]),
    (dict(progress="loud"), TypeError, ["train(progress='loud')"]),
    (dict(out=3), TypeError, ["train(out=3)", "folder"]),
])
def test_a_mistyped_train_argument_is_refused_before_anything_is_made(tmp_path, kw, error, words):
    out = kw.pop("out", tmp_path / "o")
    with pytest.raises(error) as e:
        train("linear", out=out, figures=False, progress=None, **kw) if "progress" not in kw else \
            train("linear", out=out, figures=False, **kw)
    assert isinstance(e.value, ProtocolError)  # the command line's one-line refusals catch it too
    msg = str(e.value)
    assert "\n" not in msg and all(w in msg for w in words), msg
    assert not (tmp_path / "o").exists()


def test_train_into_a_file_names_out(tmp_path):
    f = tmp_path / "taken"
    f.write_text("")
    for out, words in ((f, ["a file, not a folder"]), (f / "sub", ["lies under the file", str(f)])):
        with pytest.raises(ProtocolError) as e:
            train("linear", out=out, figures=False, progress=None)
        assert str(e.value).startswith(f"train(out={str(out)!r}): ") and all(w in str(e.value) for w in words)
    assert f.read_text() == ""


def test_a_mistyped_simulate_press_argument_names_it():
    with pytest.raises(TypeError, match=r"simulate_press\(settings=\.\.\.\): settings must be a protocol\.Settings"):
        simulate_press("linear", settings="fast")
    with pytest.raises(TypeError, match=r"simulate_press\(path=1\)"):
        simulate_press("linear", path=1)
