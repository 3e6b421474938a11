"""The command line as a user meets it: the real CLI in a subprocess.

Every bad input (argument, FMU file, data file, a simulation that fails, an interrupt) must
give a non-zero exit and exactly one line on stderr, ``pyneuromech: error: ...`` naming the
problem, never a traceback; and an interrupted training run keeps everything computed.
"""
from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pyneuromech import cli as cli_module

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def env(fmu_dir):
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT)
    e["PYNEUROMECH_FMU_DIR"] = str(fmu_dir)
    e["PYNEUROMECH_NO_BUILD"] = "1"  # the fixture has built them: never rebuild inside a test
    e.pop("MPLBACKEND", None)
    return e


def cli(env, *args, cwd, timeout=180) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pyneuromech.cli", *map(str, args)], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=timeout)


def one_line_error(r: subprocess.CompletedProcess, *words: str, code: int = 2) -> str:
    """Assert the exit code and a single ``pyneuromech: error:`` line on stderr holding ``words``."""
    assert "Traceback" not in r.stderr, r.stderr
    assert r.returncode == code, (r.returncode, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    line = lines[0]
    assert line.startswith("pyneuromech: error:"), line
    for w in words:
        assert w.lower() in line.lower(), (w, line)
    return line


def _sigint_default():  # a child started from a shell's background job may inherit SIGINT ignored
    signal.signal(signal.SIGINT, signal.SIG_DFL)


# -- bad arguments ----------------------------------------------------------------------------

@pytest.mark.parametrize("args, words", [
    (["press", "--command", "0.1,abc"], ["--command", "0.1,abc", "MU,TAU,SIGMA"]),
    (["press", "--command", "0.1,0.2"], ["--command", "2 numbers", "MU,TAU,SIGMA"]),
    (["press", "--command", "0.9,0.5,0.1"], ["--command", "MU = 0.9", "outside", "0..0.3"]),
    (["press", "--command", "0.1,0.3,-0.1"], ["--command", "SIGMA = -0.1", "outside"]),
    (["press", "--command", "nan,0.3,0.1"], ["--command", "MU = nan", "outside"]),
    (["press", "--command", "-0.1,0.3,0.1"], ["--command", "MU = -0.1 s", "outside"]),  # not "expected one argument"
    (["train", "--trials", "0"], ["--trials", "in 1..10000", "got 0"]),
    (["train", "--trials", "10001"], ["--trials", "in 1..10000", "cube", "got 10001"]),
    (["train", "--trials", "many"], ["--trials", "'many' is not a whole number"]),
    (["train", "--omega", "-1"], ["--omega", ">= 0", "got -1"]),
    (["train", "--omega", "nan"], ["--omega", "finite", "got nan"]),
    (["press", "--seed", "-1"], ["--seed", "0..4294967295"]),
    (["train", "--seed", "4294967296"], ["--seed", "0..4294967295", "got 4294967296"]),
    (["table2", "--seeds", "1,4294967296"], ["--seeds", "0..4294967295"]),
    (["table2", "--seeds", "1,,2"], ["--seeds", "'1,,2'", "empty entry"]),
    (["press", "--button-fmu", ""], ["--button-fmu", "empty path"]),
    (["table2", "--trials", "1", "--set", "model.x_make=0.0021"], ["midair:", "x_break < x_make"]),
    (["sweep", "model.x_make=0.002,0.003", "--set", "model.x_make=0.001"], ["sweep model.x_make", "not both"]),
    (["sweep", "omega=0,0.33", "--omega", "0.5"], ["sweep omega", "--omega gives it too", "not both"]),
    (["sweep", "test_presses=2,3", "--set", "test_presses=5"], ["sweep test_presses", "not both"]),
    (["sweep", "test_presses=2,3", "--set", "test_presses=100"], ["sweep test_presses", "not both"]),  # the default
    (["sweep", "interpolate_inputs=true,false", "--set", "interpolate_inputs=true", "--seeds", "1,2"],
     ["sweep interpolate_inputs", "not both"]),
    (["train", "--set", "test_presses=5", "--set", "test_presses=7"], ["--set test_presses is given twice"]),
    (["table2", "--buttons", "linear,,touch"], ["--buttons", "empty entry"]),
    (["train", "--trials", "1", "--set", "model.x_make=0.05"], ["model.x_make = 50 mm", "beyond the switch's travel",
                                                                "button.x_bottom = 4 mm"]),
    (["compare", "linear", "linear:nope=1"], ["design linear:nope=1", "no parameter 'nope'"]),
    (["compare", "linear", "linear:x_make=abc"], ["design linear:x_make=abc: give model.NAME=NUMBER"]),
    (["compare", "linear", "linear:x_make"], ["design linear:x_make", "'x_make' is no NAME=VALUE"]),
    (["table2", "--seeds", "1,2,1"], ["--seeds", "distinct seeds"]),
    (["compare", "linear", "tactile", "--seeds", "3,3"], ["--seeds", "distinct seeds"]),
    (["compare", "linear", "--seed", "5", "--seeds", "1,2"], ["--seed and --seeds", "one of them"]),
    (["table2", "--seeds", "-1,2"], ["--seeds", "0..4294967295"]),
    (["sweep", "omega=0,0.33", "--seeds", "1,x"], ["--seeds", "'x'"]),
    (["train", "--omega", "1e308"], ["--omega", "0..1000", "0.33"]),
    (["train", "--set", "window=1e9"], ["Settings.window = 1e+09 s", "samples per press", "shorter"]),
    (["train", "--set", "dt_neural=1e-12"], ["dt_neural = 1e-12", "samples per press"]),
    (["train", "--set", "device.scan_rate=1e12"], ["device.scan_rate = 1e+12", "samples per press"]),
    (["train", "--set", "attempts=99999999999"], ["Settings.attempts", "1..1,000,000"]),
    (["train", "--set", "f_ref=1e-300"], ["Settings.f_ref", "below 0.001 N"]),
    (["train", "--set", "noise.mean_a=1e308"], ["Settings.noise.mean_a", "longer than the 1 s press window"]),
    (["press", "--set", "sigma_n=1e6"], ["Settings.sigma_n = 1e+06", "above 1", "σ_n is 0.05"]),
    (["train", "--set", "start_sd_on_cap=1e300"], ["Settings.start_sd_on_cap = 1e+300 m", "above 0.1 m", "in m"]),
    (["press", "--button", "touch", "--set", "mean_start_hover=30"], ["Settings.mean_start_hover = 30 m",
                                                                       "beyond the finger's reach"]),
    (["press", "--set", "window=0.05"], ["Settings.window = 0.05 s", "latest onset plus the longest pulse",
                                         "0.6 s"]),
    (["press", "--set", "model.x_make=-0.5", "--set", "model.x_break=-1"], ["model.x_make = -0.5",
                                                                             "active before any press"]),
    (["table2", "--trials", "1", "--set", "model.x_break=-1"], ["model.x_break = -1", "never release"]),
    (["press", "--pc-e", "inf"], ["--pc-e", "finite"]),
    (["press", "--pc-e", "-5"], ["--pc-e -5.0", "0..1 s"]),
    (["press", "--pc-e", "1e9"], ["--pc-e 1000000000.0", "press window"]),
    (["train", "--out", ""], ["--out", "empty folder name"]),
    (["press", "--force-curve", ""], ["--force-curve", "an empty path", ".csv"]),
    (["train", "--force-curve", "x.csv", "--datasheets", ""], ["--datasheets", "an empty path"]),
    (["compare", "linear", ""], ["DESIGN", "an empty design"]),
    (["press", "--button", "foo"], ["--button", "invalid choice: 'foo'", "linear", "tactile"]),
    ([], ["required", "COMMAND", "--help"]),
])
def test_bad_arguments_give_one_usage_line(env, tmp_path, args, words):
    r = cli(env, *args, cwd=tmp_path)
    one_line_error(r, *words, code=2)
    assert r.stdout == ""
    assert not list(tmp_path.iterdir())  # rejected before anything ran


def test_building_a_package_names_its_models(env, tmp_path):
    r = cli(env, "build-fmus", "--only", "NeuroMechanic.Components", "--out", "fmus", cwd=tmp_path)
    one_line_error(r, "NeuroMechanic.Components is a package, not a model", "NeuroMechanic.Components.Finger")


def test_an_output_folder_that_is_a_dangling_link_is_one_line(env, tmp_path):
    (tmp_path / "gone").symlink_to(tmp_path / "nowhere")
    r = cli(env, "train", "--trials", 1, "--out", "gone/run", cwd=tmp_path)
    one_line_error(r, "--out", "is a symbolic link to", "does not exist", "remove the link", code=2)
    assert "trial 1" not in r.stdout and not (tmp_path / "nowhere").exists()


def test_an_output_folder_that_is_a_file_is_one_line(env, tmp_path):
    (tmp_path / "afile").write_text("")
    r = cli(env, "compare", "linear", "--trials", 1, "--out", "afile", cwd=tmp_path)
    one_line_error(r, "--out", "'afile' is a file, not a folder", code=2)
    r = cli(env, "train", "--trials", 1, "--out", "afile/run", cwd=tmp_path)  # found before training
    one_line_error(r, "--out", "'afile/run' lies under the file", code=2)
    assert "trial 1" not in r.stdout


def test_a_press_that_fails_makes_no_output_folder(env, tmp_path):
    r = cli(env, "press", "--set", "model.finger.c_f=-3", "--out", "o", cwd=tmp_path)
    one_line_error(r, "model.finger.c_f=-3", "below its minimum 0")
    assert not (tmp_path / "o").exists()


def test_the_command_lines_bounds_are_the_protocols():
    """The CLI parses --seed and --trials without importing the protocol (it starts fast), so
    it spells the bounds out: they must be protocol.MAX_SEED and MAX_TRIALS."""
    import argparse

    from pyneuromech import protocol

    for parse, hi in ((cli_module._seed, protocol.MAX_SEED), (cli_module._trials, protocol.MAX_TRIALS)):
        assert parse(str(hi)) == hi
        with pytest.raises(argparse.ArgumentTypeError):
            parse(str(hi + 1))


# -- bad files --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def bad_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad_files")
    (d / "text.fmu").write_text("this is not an FMU\n")
    with zipfile.ZipFile(d / "nomd.fmu", "w") as zf:
        zf.writestr("readme.txt", "no model description here")
    (d / "corrupt.csv").write_text("force,displacement\n" + "".join(f"{i},{i * 0.01}\n" for i in range(30))
                                   + "12.5,abc\n")
    return d


def test_button_fmu_that_does_not_exist(env, tmp_path):
    one_line_error(cli(env, "press", "--button-fmu", "missing.fmu", "--out", "o", cwd=tmp_path),
                   "missing.fmu", "no such FMU file")


def test_button_fmu_that_is_a_text_file(env, tmp_path, bad_files):
    one_line_error(cli(env, "press", "--button-fmu", bad_files / "text.fmu", "--out", "o", cwd=tmp_path),
                   "text.fmu", "not a zip archive", "FMI 2.0")


def test_button_fmu_zip_without_model_description(env, tmp_path, bad_files):
    one_line_error(cli(env, "train", "--button-fmu", bad_files / "nomd.fmu", "--trials", 2, "--out", "o",
                       cwd=tmp_path), "nomd.fmu", "no modelDescription.xml", "re-export")


def test_button_fmu_that_is_not_a_button(env, tmp_path, fmu_dir):
    line = one_line_error(cli(env, "press", "--button-fmu", fmu_dir / "Finger.fmu", "--out", "o", cwd=tmp_path),
                          "Finger.fmu", "does not meet the button contract")
    for lacking in ("lacks the output x_b and the parameters x_make, x_break", "'s_cap' has causality 'input'"):
        assert lacking in line


def test_force_curve_with_a_non_numeric_cell(env, tmp_path, bad_files):
    one_line_error(cli(env, "press", "--force-curve", bad_files / "corrupt.csv", "--out", "o", cwd=tmp_path),
                   "corrupt.csv", "line 32", "'abc'", "corrupt")


def test_force_curve_that_does_not_exist(env, tmp_path):
    one_line_error(cli(env, "train", "--force-curve", "nothere.csv", "--trials", 2, "--out", "o", cwd=tmp_path),
                   "nothere.csv", "cannot read", "check the path")
    assert not (tmp_path / "o").exists()


def test_unwritable_output_folder(env, tmp_path):
    (tmp_path / "file").write_text("x")
    one_line_error(cli(env, "press", "--out", tmp_path / "file" / "sub", cwd=tmp_path),
                   "file/sub", "not a directory", "--out")


@pytest.mark.parametrize("design, words", [
    ("squishy", ["'squishy'", "neither a button", "force-curve .csv", "button .fmu"]),
    ("missing.fmu", ["missing.fmu", "no such button FMU"]),
])
def test_compare_with_a_design_it_cannot_read(env, tmp_path, design, words):
    one_line_error(cli(env, "compare", "linear", design, "--trials", 2, "--out", "o", cwd=tmp_path), *words)
    assert not (tmp_path / "o" / "compare.json").exists()  # nothing trained before the designs are read


@pytest.mark.parametrize("bad", ["truncated", "finger"])
def test_compare_checks_every_button_fmu_before_training_any(env, tmp_path, fmu_dir, bad):
    """A broken or non-conforming .fmu among the designs stops `compare` before the designs
    named before it are trained (it used to train them first, minutes at the default budget)."""
    if bad == "truncated":
        fmu = tmp_path / "Broken.fmu"
        fmu.write_bytes((fmu_dir / "LinearButton.fmu").read_bytes()[:5000])
        words = ["Broken.fmu"]
    else:
        fmu = tmp_path / "Finger.fmu"
        fmu.write_bytes((fmu_dir / "Finger.fmu").read_bytes())
        words = ["Finger.fmu", "check-button"]
    r = cli(env, "compare", "linear", fmu, "--trials", 2, "--out", "o", cwd=tmp_path)
    one_line_error(r, *words)
    assert not (tmp_path / "o" / "linear").exists()


@pytest.mark.skipif(not (ROOT.parent / "shared" / "data" / "force-curves").is_dir(),
                    reason="the measured force curves (../shared/data/force-curves) are absent")
def test_compare_a_folder_of_force_curves_skips_its_other_csvs(env, tmp_path):
    import shutil

    src = ROOT.parent / "shared" / "data" / "force-curves"
    folder = tmp_path / "curves"  # a scratch copy of two of them, with a manifest beside them
    folder.mkdir()
    for name in ("cherry-mx-red.csv", "cherry-mx-brown.csv", "MANIFEST.csv"):
        shutil.copy(src / name, folder / name)
    r = cli(env, "compare", folder, "--trials", 2, "--set", "test_presses=5", "--out", "o", cwd=tmp_path)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert "MANIFEST.csv: skipped, not a force curve" in r.stdout
    data = json.loads((tmp_path / "o" / "compare.json").read_text())
    assert list(data["designs"]) == ["cherry-mx-brown", "cherry-mx-red"]
    # each curve's button makes at its switch's published pre-travel, which the table names
    assert "cherry-mx-red: make 2 mm, break 1.9 mm (datasheet)" in r.stdout
    points = data["switch_points"]["cherry-mx-brown"]
    assert (points["make_mm"], points["break_mm"], points["origin"]) == (2.0, 1.9, "published")
    assert "MX1A-Gxxx" in points["source"] and "MX1A-Gxxx" in (tmp_path / "o" / "compare.md").read_text()
    assert data["designs"]["cherry-mx-red"]["inputs"]["button_parameters"]["x_make"] == 0.002
    r = cli(env, "compare", folder / "cherry-mx-red.csv", "--make", "1.5", "--trials", 1, "--set", "test_presses=2",
            "--no-animations", "--out", "o3", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "cherry-mx-red: make 1.5 mm, break 1.4 mm (as given)" in r.stdout
    assert json.loads((tmp_path / "o3" / "compare.json").read_text())["switch_points"]["cherry-mx-red"]["origin"] == "given"
    own = tmp_path / "ours.csv"  # an engineer's own make points come before the shipped table's
    own.write_text("switch,make_mm,source\nCherry MX Red,1.6,our tester, lot 12\n".replace("our tester, lot 12",
                                                                                          '"our tester, lot 12"'))
    r = cli(env, "compare", folder / "cherry-mx-red.csv", "--datasheets", own, "--trials", 1, "--set",
            "test_presses=2", "--no-animations", "--out", "o4", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "cherry-mx-red: make 1.6 mm, break 1.5 mm (datasheet)" in r.stdout
    assert "our tester, lot 12" in (tmp_path / "o4" / "compare.md").read_text()
    saved = json.loads((tmp_path / "o4" / "cherry-mx-red" / "result.json").read_text())  # the design's own record
    assert saved["switch_points"]["make_mm"] == 1.6 and saved["switch_points"]["source"] == "our tester, lot 12"
    own.write_text("switch,make_mm\nCherry MX Red,deep\n")
    one_line_error(cli(env, "compare", folder / "cherry-mx-red.csv", "--datasheets", own, "--out", "o5",
                       cwd=tmp_path), "ours.csv", "line 2", "not a number")
    assert not (tmp_path / "o5").exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    one_line_error(cli(env, "compare", empty, "--trials", 2, "--out", "o2", cwd=tmp_path),
                   "empty", "no force-curve CSV", "no button .fmu")


def test_compare_a_folder_of_button_fmus(env, tmp_path, fmu_dir):
    """A folder stands for its button FMUs too (an input-device engineer's batch): two copies
    of the shipped touch surface train as two designs, and, same FMU and seed, give the same row."""
    folder = tmp_path / "buttons"
    folder.mkdir()
    for name in ("GlassA.fmu", "GlassB.fmu"):
        shutil.copy(fmu_dir / "TouchButton.fmu", folder / name)
    (folder / "notes.txt").write_text("not a design")
    r = cli(env, "compare", folder, "--kind", "touch", "--trials", 1, "--set", "test_presses=3", "--set",
            "h_coupled=0.001", "--out", "o", cwd=tmp_path)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    designs = json.loads((tmp_path / "o" / "compare.json").read_text())["designs"]
    assert list(designs) == ["GlassA", "GlassB"]
    a, b = designs["GlassA"], designs["GlassB"]
    for k in ("perceptual_error_ms", "activation_success", "peak_muscle_force_n", "command"):
        assert a[k] == b[k], k


def test_compare_tells_a_press_fmu_from_a_button_fmu(env, tmp_path, fmu_dir):
    """A press model of one's own (build-press) is a design too: an FMU that meets the press
    contract trains on the fused path, one that meets the button contract on the coupled one.
    A copy of the shipped tactile press FMU gives the shipped tactile row, bit for bit."""
    folder = tmp_path / "mine"
    folder.mkdir()
    shutil.copy(fmu_dir / "TactilePress.fmu", folder / "MyPress.fmu")
    shutil.copy(fmu_dir / "TactileButton.fmu", folder / "MyCap.fmu")
    r = cli(env, "compare", "tactile", folder, "--kind", "tactile", "--trials", 2, "--set", "test_presses=3",
            "--set", "h_coupled=0.001", "--out", "o", cwd=tmp_path)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    designs = json.loads((tmp_path / "o" / "compare.json").read_text())["designs"]
    assert list(designs) == ["tactile", "MyCap", "MyPress"]
    assert designs["MyPress"]["path"] == "fused" and designs["MyCap"]["path"] == "coupled"
    assert designs["MyPress"]["press_fmu"].endswith("MyPress.fmu")
    for k in ("perceptual_error_ms", "perceptual_error_sd_ms", "activation_success", "peak_muscle_force_n",
              "test_score", "command"):
        assert designs["MyPress"][k] == designs["tactile"][k], k


@pytest.mark.parametrize("jobs", [1, 2])
def test_compare_keeps_the_designs_finished_when_one_fails_in_training(env, tmp_path, fmu_dir, jobs):
    """A button FMU that passes its check but breaks down in training (NaN outputs from its
    fmi2GetReal call 47 000 on: the two exercise presses take 22 000, a trial's presses 10 000):
    one error line that names it and the designs the table holds; every design that finished,
    in a worker next to it too, is in compare.json."""
    from toy_fmus import nan_output_copy

    fmu = nan_output_copy(fmu_dir / "LinearButton.fmu", tmp_path / "Late.fmu", after_calls=47_000)
    designs = ["linear", fmu] if jobs == 1 else [fmu, "linear", "tactile"]
    r = cli(env, "compare", *designs, "--trials", 5, "--jobs", jobs, "--set", "test_presses=3", "--out", "o",
            cwd=tmp_path)
    line = one_line_error(r, "Late.fmu", "its output s_cap became nan", "the table holds the cases finished before")
    table = json.loads((tmp_path / "o" / "compare.json").read_text())["designs"]
    assert "linear" in table and "Late" not in table
    assert line.endswith(f"finished before: {', '.join(table)})")
    for name in ("linear", "tactile"):  # a design whose result.json exists is in the table
        assert (tmp_path / "o" / name / "result.json").exists() == (name in table), name


def test_a_button_fmu_whose_reset_fails_trains_with_a_warning(env, tmp_path, fmu_dir):
    """fmi2Reset returns fmi2Error: check-button lists it (exit 1), train warns once and
    trains on fresh instances, with the shipped button's result bit for bit."""
    from toy_fmus import reset_failing_copy

    fmu = reset_failing_copy(fmu_dir / "LinearButton.fmu", tmp_path / "NoReset.fmu")
    r = cli(env, "check-button", fmu, cwd=tmp_path)
    assert "fmi2Reset fails" in r.stdout
    one_line_error(r, "does not meet the button contract: 1 problem", code=1)
    kw = ("--trials", 2, "--set", "attempts=3", "--set", "test_presses=4")
    t = cli(env, "train", "--button-fmu", fmu, *kw, "--out", "a", cwd=tmp_path)
    assert t.returncode == 0, t.stderr
    warned = [line for line in t.stdout.splitlines() if "warning" in line]
    assert len(warned) == 1 and "fmi2Reset fails" in warned[0], t.stdout
    s = cli(env, "train", "--path", "coupled", *kw, "--out", "b", cwd=tmp_path)
    assert s.returncode == 0, s.stderr
    a, b = (json.loads((tmp_path / d / "result.json").read_text()) for d in "ab")
    assert a["pc_o"] == b["pc_o"] and a["peak_muscle_force_n"] == b["peak_muscle_force_n"]


def test_sweep_of_a_button_fmu_gives_the_rows_train_gives(env, tmp_path, fmu_dir):
    """`sweep --button-fmu`: a setting swept on a third-party button (coupled path); a row is
    what `train --button-fmu` gives that value, bit for bit."""
    fmu = tmp_path / "Glass.fmu"
    shutil.copy(fmu_dir / "TouchButton.fmu", fmu)
    common = ["--button", "touch", "--button-fmu", fmu, "--trials", 2, "--set", "test_presses=3",
              "--set", "h_coupled=0.001"]
    r = cli(env, "sweep", "omega=0.1,0.33", *common, "--out", "sw", cwd=tmp_path)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    data = json.loads((tmp_path / "sw" / "sweep.json").read_text())
    assert data["button"] == "Glass" and data["values"] == ["0.1", "0.33"]
    r = cli(env, "train", *common, "--omega", "0.33", "--out", "tr", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    one = json.loads((tmp_path / "tr" / "result.json").read_text())
    row = json.loads((tmp_path / "sw" / "omega=0.33" / "result.json").read_text())
    assert row["path"] == one["path"] == "coupled"
    for k in ("command", "perceptual_error_ms", "activation_success", "peak_muscle_force_n", "test_score"):
        assert row[k] == one[k], k
    one_line_error(cli(env, "sweep", "omega=0.1", "--button-fmu", "nothere.fmu", "--out", "x", cwd=tmp_path),
                   "nothere.fmu", "no such button FMU")


def test_compare_with_a_corrupt_force_curve(env, tmp_path, bad_files):
    one_line_error(cli(env, "compare", "linear", bad_files / "corrupt.csv", "--trials", 2, "--out", "o",
                       cwd=tmp_path), "corrupt.csv")


@pytest.mark.skipif(not (ROOT.parent / "shared" / "data" / "force-curves").is_dir(),
                    reason="the measured force curves (../shared/data/force-curves) are absent")
def test_sweep_writes_its_table_and_figures(env, tmp_path):
    r = cli(env, "sweep", "omega=0,0.33", "--button", "linear", "--trials", 2, "--set", "test_presses=3",
            "--out", "o", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "| omega | perceptual error |" in r.stdout and str((tmp_path / "o").resolve()) in r.stdout
    data = json.loads((tmp_path / "o" / "sweep.json").read_text())
    assert data["setting"] == "omega" and data["values"] == ["0", "0.33"] and data["button"] == "linear"
    assert [row["settings"]["omega"] for row in data["rows"].values()] == [0.0, 0.33]
    assert all(row["presses"] == 3 for row in data["rows"].values())
    assert (tmp_path / "o" / "sweep.png").stat().st_size > 1000


@pytest.mark.parametrize("spec, words", [
    ("omega", ["'omega'", "NAME=V1,V2"]),
    ("omega=0,,1", ["NAME=V1,V2"]),
    ("omega=1,-1", ["omega='-1'", "0..1000"]),
    ("noise.sigma_x=1,2", ["noise.sigma_x=1", "known:"]),
])
def test_a_bad_sweep_is_one_line(env, tmp_path, spec, words):
    one_line_error(cli(env, "sweep", spec, "--trials", 2, "--out", "o", cwd=tmp_path), *words)
    assert not (tmp_path / "o").exists()


def test_compare_in_worker_processes_and_without_animations_gives_the_same_table(env, tmp_path):
    """--jobs and --no-animations are outputs only: the second run (2 workers, no GIFs)
    gives the first one's table, with every PNG figure and no GIF anywhere, and its table
    links no animation."""
    curve = ROOT.parent / "shared" / "data" / "force-curves" / "cherry-mx-red.csv"
    tables = []
    for jobs, extra in ((1, ()), (2, ("--no-animations",))):
        r = cli(env, "compare", "linear", curve, "--trials", 2, "--jobs", jobs, "--out", f"j{jobs}", *extra,
                cwd=tmp_path)
        assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
        assert "cherry-mx-red: [linear] trial 2/2" in r.stdout  # each design's progress carries its name
        tables.append(json.loads((tmp_path / f"j{jobs}" / "compare.json").read_text())["designs"])
    assert set(tables[0]) == {"linear", "cherry-mx-red"}
    for name in tables[0]:
        a, b = tables[0][name], tables[1][name]
        assert {k: a[k] for k in a if k != "seconds"} == {k: b[k] for k in b if k != "seconds"}, name
    with_gifs, without = tmp_path / "j1", tmp_path / "j2"
    assert sorted(p.relative_to(with_gifs).as_posix() for p in with_gifs.rglob("*.gif")) == [
        "cherry-mx-red/test_press_001.gif", "compare.gif", "linear/test_press_001.gif"]
    assert not list(without.rglob("*.gif"))
    pngs = sorted(p.relative_to(with_gifs) for p in with_gifs.rglob("*.png"))
    assert len(pngs) >= 13 and pngs == sorted(p.relative_to(without) for p in without.rglob("*.png"))
    assert "compare.gif" in (with_gifs / "compare.md").read_text()
    assert ".gif" not in (without / "compare.md").read_text() and ".gif" not in r.stdout


@pytest.mark.parametrize("setting, words", [
    ("midair_plane=floating", ["Settings.midair_plane", "'floating'", "fixed, start"]),
    ("omega=0.1", ["--set 'omega=0.1'", "use --omega"]),
    ("test_presses=many", ["test_presses takes a whole number"]),
    ("noise.sigma_a=nan", ["sigma_a takes a finite number"]),
    ("noise.sigma_a=-1", ["SensoryNoise.sigma_a", ">= 0"]),
    ("colour=blue", ["--set 'colour=blue'", "known:", "midair_plane", "noise.sigma_a", "model.<parameter>"]),
    ("model.finger.cf=3", ["model.finger.cf", "no parameter", "finger.c_f", "pyneuromech parameters --button linear"]),
    ("model.finger.c_f=soft", ["model.NAME=NUMBER"]),
    ("model.s_start=0.01", ["model.s_start", "set by the protocol"]),
    ("model.finger.rho=-985", ["model.finger.rho=-985", "below its minimum 10"]),  # the declared range
    ("model.button.m_cap=0", ["model.button.m_cap=0", "below its minimum 1e-05"]),  # no mass: NaN at the first step
    ("model.button.m_cap=true", ["model.button.m_cap=true", "true/false is for a Boolean", "Real"]),
    ("model.agonist.v_m=0", ["model.agonist.v_m=0", "below its minimum 0.01"]),  # would train a muscle that never moves
    ("model.x_make=nan", ["model.x_make=nan", "finite number"]),
    ("model.button.f_press=1", ["button.f_press is an array of 24 elements", "model.button.f_press[i]=VALUE"]),
    ("model.button.x_tab[3]=0.0001", ["x_tab", "increase strictly from 0"]),
    ("model.button.f_release[3]=5", ["f_release[3] = 5 N lies above f_press[3]"]),
])
def test_a_bad_setting_is_one_line(env, tmp_path, setting, words):
    one_line_error(cli(env, "train", "--trials", 2, "--set", setting, "--out", "o", cwd=tmp_path), *words)
    assert not (tmp_path / "o").exists()


def test_parameters_lists_what_set_model_takes_and_a_press_takes_it(env, tmp_path):
    """`pyneuromech parameters` lists the press model's parameters with value, unit and
    description (an array on one row); `press --set model.x_make=...` activates later."""
    r = cli(env, "parameters", "--button", "tactile", cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    rows = {line.split()[0]: line for line in r.stdout.splitlines()[1:] if line.startswith("  ")}
    assert "1.5" in rows["finger.c_f"] and "N.s/m" in rows["finger.c_f"] and "Pulp damping" in rows["finger.c_f"]
    assert "0.0022" in rows["x_make"] and "button.f_press[1..24]" in rows and "button.f_press[1]" not in rows
    some = cli(env, "parameters", "--button", "tactile", "--grep", "f_press[1", cwd=tmp_path).stdout
    assert "button.f_press[1] " in some and "button.f_press[10..19]" in some  # the elements shown, by index
    coupled = cli(env, "parameters", "--button", "tactile", "--path", "coupled", cwd=tmp_path)
    assert {line.split()[0] for line in coupled.stdout.splitlines()[1:] if line.startswith("  ")} == set(rows)
    times = []
    for make in ("0.0015", "0.003"):
        p = cli(env, "press", "--button", "tactile", "--command", "0.1,0.4,0.15", "--set", f"model.x_make={make}",
                "--set", "model.x_break=0.001", "--out", make, cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        times.append(float(p.stdout.split("activated at ")[1].split(" ms")[0]))
    assert times[1] > times[0] + 2.0, times


def test_settings_reach_the_run_and_are_recorded(env, tmp_path):
    r = cli(env, "train", "--button", "midair", "--trials", 2, "--set", "test_presses=7", "--set",
            "midair_plane=start", "--set", "noise.sigma_v=0.03", "--out", "o", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "o" / "result.json").read_text())
    assert res["presses"] == 7 and len(res["pc_o"]) == 7
    assert res["settings"]["midair_plane"] == "start" and res["settings"]["noise"]["sigma_v"] == 0.03
    assert res["settings"]["noise"]["sigma_a"] == 5e-4 and res["settings"]["attempts"] == 10  # the rest default


# -- build-button -------------------------------------------------------------------------------

MY_BUTTONS = ROOT / "tests" / "data" / "MyButtons.mo"


def test_build_button_builds_a_users_modelica_button_and_checks_it(env, tmp_path):
    r = cli(env, "build-button", MY_BUTTONS, "--class", "MyButtons.DomeButton", "--out", "fmus", cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    fmu = tmp_path / "fmus" / "DomeButton.fmu"
    assert fmu.is_file()
    assert "activates at" in r.stdout and "meets the button contract" in r.stdout
    t = cli(env, "train", "--button-fmu", fmu, "--trials", 2, "--set", "attempts=2", "--set", "test_presses=3",
            "--set", "model.k=400", "--out", "o", cwd=tmp_path)
    assert t.returncode == 0, t.stderr
    assert json.loads((tmp_path / "o" / "result.json").read_text())["settings"]["model"] == {"k": 400.0}


def test_build_press_builds_a_users_press_model_and_presses_it(env, tmp_path):
    r = cli(env, "build-press", ROOT / "tests" / "data" / "MyPress.mo", "--out", "fmus", cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert "a press model; one linear press" in r.stdout and "activates at" in r.stdout
    p = cli(env, "press", "--press-fmu", tmp_path / "fmus" / "MyLinearPress.fmu", "--out", "p", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    one_line_error(cli(env, "press", "--press-fmu", tmp_path / "fmus" / "MyLinearPress.fmu", "--path", "coupled",
                       cwd=tmp_path), "a press FMU is the whole model on the fused path")


def test_build_button_of_a_model_that_breaks_the_contract_lists_why(env, tmp_path):
    src = MY_BUTTONS.read_text().replace('parameter Real x_break(unit="m") = 0.001 "Release when x_b <= x_break";', "")
    (tmp_path / "NoBreak.mo").write_text(src)
    r = cli(env, "build-button", "NoBreak.mo", "--class", "MyButtons.DomeButton", cwd=tmp_path)
    assert (tmp_path / "DomeButton.fmu").is_file()
    assert "x_break" in r.stdout
    one_line_error(r, "does not meet the button contract", code=1)


@pytest.mark.parametrize("args, words", [
    (["missing.mo"], ["missing.mo", "no such Modelica file"]),
    (["notes.txt"], ["notes.txt", "not a Modelica file"]),
    ([str(MY_BUTTONS)], ["4 models", "MyButtons.DomeButton", "MyButtons.ContactDome", "MyButtons.SameLinear",
                        "MyButtons.CountingDome", "--class"]),
    ([str(MY_BUTTONS), "--class", "MyButtons.Nope"], ["--class MyButtons.Nope", "not defined", "DomeButton"]),
    (["Evented.mo"], ["Evented.mo:5", "when"]),
    ([str(MY_BUTTONS), "--class", "MyButtons"], ["--class MyButtons", "a package, not a model"]),
    (["."], [": a folder", ".mo file"]),
    (["Small.mo:der(f)"], ["der() of a variable fixed by an algebraic equation", "f"]),
    (["Small.mo:w"], ["structurally singular", "['w']"]),
    (["Small.mo:novalue"], ["parameter k has no value", "= VALUE"]),
])
def test_build_button_with_bad_input_is_one_line(env, tmp_path, args, words):
    (tmp_path / "notes.txt").write_text("not Modelica\n")
    (tmp_path / "Evented.mo").write_text(
        'model Evented "A button with an event"\n  Real x(start=0, fixed=true) "State";\n'
        'equation\n  der(x) = 1;\n  when x > 1 then\n    terminate("done");\n  end when;\nend Evented;\n')
    if args[0].startswith("Small.mo:"):  # a small model broken one way
        how = args[0].split(":", 1)[1]
        extra = {"der(f)": ("  Real g;\n", "  g = der(f);\n"), "w": ("  Real w;\n  Real z;\n", "  z = 1;\n  2*z = 2;\n"),
                 "novalue": ("", "")}[how]
        k = "  parameter Real k(unit=\"N/m\");\n" if how == "novalue" else "  parameter Real k(unit=\"N/m\") = 100;\n"
        (tmp_path / "Small.mo").write_text(
            'model Small "A spring"\n' + k + '  Real x(start=0, fixed=true);\n  Real v(start=0, fixed=true);\n'
            '  Real f;\n' + extra[0] + 'equation\n  der(x) = v;\n  f = k*x;\n  0.001*der(v) = -f;\n' + extra[1]
            + 'end Small;\n')
        args = ["Small.mo"]
    one_line_error(cli(env, "build-button", *args, cwd=tmp_path), *words)


# -- check-button -------------------------------------------------------------------------------

def test_check_button_accepts_a_shipped_button(env, tmp_path, fmu_dir):
    r = cli(env, "check-button", fmu_dir / "LinearButton.fmu", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert "meets the button contract" in r.stdout
    pressed = [ln for ln in r.stdout.splitlines() if "pressed by the shipped finger" in ln]
    assert len(pressed) == 1 and "activates at" in pressed[0] and "releases at" in pressed[0]
    assert "cap travel 4.0" in pressed[0]  # bottomed out at the switch's 4 mm
    r = cli(env, "check-button", "--no-press", fmu_dir / "LinearButton.fmu", cwd=tmp_path)
    assert r.returncode == 0 and "pressed by" not in r.stdout and "meets the button contract" in r.stdout


def test_check_button_lists_each_problem_of_a_non_button(env, tmp_path, fmu_dir):
    fmu = fmu_dir / "Finger.fmu"
    r = cli(env, "check-button", fmu, cwd=tmp_path)
    line = one_line_error(r, "Finger.fmu", "does not meet the button contract", "7 problems", code=1)
    assert line
    problems = r.stdout.splitlines()
    assert len(problems) == 7, r.stdout
    assert all(p.startswith(f"{fmu}: ") and p.count(f"{fmu}:") == 1 for p in problems)
    text = "\n".join(problems)
    for name in ("x_b", "x_make", "x_break", "f_contact", "s_finger", "s_cap", "v_cap"):
        assert f"'{name}'" in text


def test_make_points_without_a_force_curve_design_are_one_line(env, tmp_path):
    one_line_error(cli(env, "compare", "linear", "tactile", "--make", "1.5", "--out", "o", cwd=tmp_path),
                   "--make/--break/--datasheets", "none is compared", "force-curve .csv")
    assert not (tmp_path / "o").exists()


def test_a_press_model_given_as_a_button_is_told_where_it_goes(env, tmp_path, fmu_dir):
    """A whole press model (it meets the press contract) is not a button: check-button and
    --button-fmu say to give it with --press-fmu; a plain non-button (the finger) is not told so."""
    fmu = fmu_dir / "LinearPress.fmu"
    one_line_error(cli(env, "check-button", fmu, cwd=tmp_path), "LinearPress.fmu", "a whole press model",
                   "--press-fmu", code=1)
    one_line_error(cli(env, "press", "--button-fmu", fmu, "--out", "o", cwd=tmp_path), "a whole press model",
                   "--press-fmu")
    assert "press model" not in cli(env, "check-button", fmu_dir / "Finger.fmu", cwd=tmp_path).stderr


def test_check_button_on_an_unreadable_file(env, tmp_path, bad_files):
    one_line_error(cli(env, "check-button", bad_files / "text.fmu", cwd=tmp_path), "text.fmu", "not a zip")
    one_line_error(cli(env, "check-button", "nothere.fmu", cwd=tmp_path), "nothere.fmu", "no such FMU file")


# -- press ----------------------------------------------------------------------------------------

def test_press_writes_the_trajectory_and_the_plot(env, tmp_path):
    out = tmp_path / "press"
    r = cli(env, "press", "--button", "tactile", "--out", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    csv_path, png, gif = out / "press_tactile.csv", out / "press_tactile.png", out / "press_tactile.gif"
    assert str(csv_path) in r.stdout and str(png) in r.stdout and str(gif) in r.stdout
    assert png.stat().st_size > 1000 and gif.read_bytes()[:6] == b"GIF89a"
    with csv_path.open() as fh:
        assert fh.readline().startswith("# x_make=")
        rows = list(csv.reader(fh))
    header, data = rows[0], rows[1:]
    for col in ("t", "s_finger", "v_finger", "delta", "f_contact", "x_b", "f_ag", "f_an", "a_ag", "a_an",
                "s_cap", "v_cap"):
        assert col in header
    assert len(data) > 500
    assert all(len(row) == len(header) for row in data)


def test_press_prints_its_perceptual_error_against_the_pc_e_it_used(env, tmp_path):
    """press says the error Eq. 3 takes, |pc_e − pc_o|, and of which pc_e (μ + 0.1 s unless
    --pc-e); the same press with --pc-e at its own pc_o has no error left."""
    line = re.compile(r"perceptual error ([\d.]+) ms \(pc_o ([\d.]+) ms, pc_e ([\d.]+) ms(: the commanded μ)?")
    r = cli(env, "press", "--button", "linear", "--command", "0.1,0.35,0.12", "--no-animations",
            "--out", tmp_path / "a", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    err, pc_o, pc_e, default = line.search(r.stdout).groups()
    assert default and float(pc_e) == pytest.approx(200.0)
    assert float(err) == pytest.approx(abs(float(pc_o) - float(pc_e)), abs=0.11)
    r = cli(env, "press", "--button", "linear", "--command", "0.1,0.35,0.12", "--no-animations",
            "--pc-e", f"{float(pc_o) / 1e3:.6f}", "--out", tmp_path / "b", cwd=tmp_path)
    err2, pc_o2, _, default2 = line.search(r.stdout).groups()
    assert default2 is None and pc_o2 == pc_o and float(err2) < 0.1


# -- a simulation that fails --------------------------------------------------------------------

@pytest.fixture(scope="module")
def nan_button(toy_fmus):
    """tests/toy_fmus.py's nan_button_ir: it meets the contract, and its state becomes NaN once
    the cap is pressed down 0.5 mm."""
    return toy_fmus["nan_button"]


def test_a_simulation_that_produces_nan_names_the_fmu_and_the_state(env, tmp_path, nan_button):
    r = cli(env, "check-button", "--no-press", nan_button, cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr  # its declarations conform: the failure is at run time
    r = cli(env, "check-button", nan_button, cwd=tmp_path)  # which the exercise press reaches
    one_line_error(r, "NanButton.fmu", "does not meet the button contract", "1 problem", code=1)
    (problem,) = [ln for ln in r.stdout.splitlines() if "pressing it failed" in ln]
    assert "fmi2DoStep" in problem and "nan" in problem.lower()
    r = cli(env, "press", "--button-fmu", nan_button, "--command", "0.1,0.5,0.15", "--out", "o", cwd=tmp_path)
    one_line_error(r, "NanButton.fmu", "fmi2DoStep", '"cap.', "nan")
    assert not (tmp_path / "o" / "press_linear.csv").exists()


def test_a_segfault_inside_the_button_fmu_is_one_line_and_exit_3(env, tmp_path, fmu_dir):
    from toy_fmus import crashing_copy

    crash = crashing_copy(fmu_dir / "LinearButton.fmu", tmp_path / "Crashing.fmu", after_steps=1000)
    r = cli(env, "press", "--button-fmu", crash, "--out", "o", cwd=tmp_path)
    one_line_error(r, "crashed (SIGSEGV)", "native code", "kept in o", f"check-button {crash}'", code=3)


def test_check_button_presses_a_heavy_button_harder_on_request(env, tmp_path, toy_fmus):
    """A toy button on 4000 N/m needs 8 N to make at 2 mm: the default exercise (~5 N) does
    not make it and says so, pointing at --push; --push 1 (~10 N) does."""
    r = cli(env, "check-button", toy_fmus["heavy"], cwd=tmp_path)
    one_line_error(r, "Heavy.fmu", "1 problem", code=1)
    (problem,) = [ln for ln in r.stdout.splitlines() if "x_b reaches only" in ln]
    assert "--push" in problem
    r = cli(env, "check-button", "--push", "1", toy_fmus["heavy"], cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "activates at" in r.stdout and "meets the button contract" in r.stdout
    one_line_error(cli(env, "check-button", "--push", "1.5", toy_fmus["heavy"], cwd=tmp_path), "'1.5'", "at most 1")


def test_train_refuses_a_button_fmu_whose_cap_rises(env, tmp_path, toy_fmus):
    r = cli(env, "train", "--button-fmu", toy_fmus["rises"], "--trials", 2, "--out", "o", cwd=tmp_path)
    one_line_error(r, "CapRises.fmu", "s_cap rises", "check-button")
    assert not (tmp_path / "o" / "history.json").exists()


def test_check_button_catches_a_late_segfault_in_its_exercise_press(env, tmp_path, fmu_dir):
    """The model description and binary check never steps the FMU; the exercise press steps
    it 10 000 times, so a crash after 5 000 steps ends the check with exit 3 in one line."""
    from toy_fmus import crashing_copy

    crash = crashing_copy(fmu_dir / "LinearButton.fmu", tmp_path / "Crashing.fmu", after_steps=5000)
    assert cli(env, "check-button", "--no-press", crash, cwd=tmp_path).returncode == 0
    r = cli(env, "check-button", crash, cwd=tmp_path)
    one_line_error(r, "crashed (SIGSEGV)", "while being checked", code=3)


def test_a_segfault_in_trial_2_keeps_trial_1(env, tmp_path, fmu_dir):
    from toy_fmus import crashing_copy

    # the coupled path steps the button FMU 10 000 times a press, 100 000 times a trial
    crash = crashing_copy(fmu_dir / "LinearButton.fmu", tmp_path / "Crashing.fmu", after_steps=150_000)
    r = cli(env, "train", "--button-fmu", crash, "--trials", "5", "--out", "t", cwd=tmp_path)
    one_line_error(r, "crashed (SIGSEGV)", "kept in t", code=3)
    assert "trial 1/5" in r.stdout and "trial 2/5" not in r.stdout
    hist = json.loads((tmp_path / "t" / "history.json").read_text())["trials"]
    assert [h["trial"] for h in hist] == [1] and math.isfinite(hist[0]["score"])


def test_no_fmu_extraction_is_left_in_the_temp_folder(env, tmp_path, fmu_dir):
    """Every process that opens an FMU unzips it into a temporary folder. None may stay once a
    command ends: not after --jobs workers (they exit without atexit), not after a segfault
    (no cleanup runs in the process that died: the supervisor removes its child's folder)."""
    from toy_fmus import crashing_copy

    crash = crashing_copy(fmu_dir / "LinearButton.fmu", tmp_path / "Crashing.fmu", after_steps=1000)
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    e = {**env, "TMPDIR": str(scratch)}
    # the detector works: unsupervised, the process that crashed leaves its extraction behind
    r = cli({**e, "PYNEUROMECH_SUPERVISED": "1"}, "press", "--button-fmu", crash, "--out", "o", cwd=tmp_path)
    assert r.returncode < 0 and list(scratch.glob("*/*/modelDescription.xml")), (r.returncode, r.stderr)
    for d in scratch.iterdir():
        shutil.rmtree(d)
    r = cli(e, "press", "--button-fmu", crash, "--out", "o", cwd=tmp_path)
    assert r.returncode == 3, r.stderr
    assert not list(scratch.iterdir())
    for supervised in ({}, {"PYNEUROMECH_SUPERVISED": "1"}):  # the CLI, and the bare main() as from Python
        r = cli({**e, **supervised}, "table2", "--trials", 1, "--jobs", 2, "--set", "test_presses=2",
                "--out", "t", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert (tmp_path / "t" / "table2.json").is_file()
        assert not list(scratch.iterdir())


# -- train ----------------------------------------------------------------------------------------

def test_train_shows_progress_and_writes_results_and_figures(env, tmp_path):
    out = tmp_path / "train"
    r = cli(env, "train", "--button", "linear", "--trials", 12, "--out", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    for k in range(1, 13):
        assert f"trial {k}/12" in r.stdout
    assert "testing the best command" in r.stdout
    assert str((out / "result.json").resolve()) in r.stdout
    assert str(out.resolve()) in r.stdout
    for name in ("result.json", "history.json", "test_trajectories.npz", "dv.png", "fd.png", "p_centers.png",
                 "convergence.png", "test_press_001.gif"):
        assert (out / name).stat().st_size > 0, name
    res = json.loads((out / "result.json").read_text())
    for key in ("perceptual_error_ms", "perceptual_error_sd_ms", "activation_time_sd_ms", "activation_success",
                "peak_muscle_force_n", "command", "trials", "seed"):
        assert key in res, key
    assert 0.0 <= res["activation_success"] <= 1.0
    assert res["peak_muscle_force_n"] > 0
    assert {"mu", "tau", "sigma", "pc_e"} <= set(res["command"])
    assert res["trials"] == 12 and res["seed"] == 1 and res["interrupted"] is False
    import numpy  # what the seed's numbers hang on besides the inputs (the kernels: test_optimizer.py)
    assert res["environment"]["numpy"] == numpy.__version__ and res["environment"]["openblas_kernels"]
    assert "OpenBLAS runs" not in r.stdout  # the CLI imports pyneuromech before numpy
    hist = json.loads((out / "history.json").read_text())["trials"]
    assert [h["trial"] for h in hist] == list(range(1, 13))


def _start_until(env, tmp_path, args, histories, trials):
    """Start `pyneuromech ARGS` (stdout to tmp_path/stdout.txt) and wait until every
    history.json in ``histories`` holds ``trials`` trials; (process, log file)."""
    log = open(tmp_path / "stdout.txt", "w")  # a file, not a pipe: the child can never block on it
    proc = subprocess.Popen([sys.executable, "-m", "pyneuromech.cli", *map(str, args)], env=env, cwd=tmp_path,
                            stdout=log, stderr=subprocess.PIPE, text=True, preexec_fn=_sigint_default)
    deadline = time.monotonic() + 120
    while True:
        assert proc.poll() is None, proc.stderr.read()
        try:
            if min(len(json.loads(Path(h).read_text())["trials"]) for h in histories) >= trials:
                break
        except (OSError, ValueError, KeyError):
            pass
        assert time.monotonic() < deadline, f"{args[0]} never reached {trials} trials in {histories}"
        time.sleep(0.05)
    return proc, log


def _start_training(env, tmp_path, out):
    proc, log = _start_until(env, tmp_path, ["train", "--button", "linear", "--trials", 200, "--out", out],
                             [out / "history.json"], 3)
    # progress reaches a file as it happens (line-buffered), not when the run ends
    assert "trial 3/200" in (tmp_path / "stdout.txt").read_text()
    return proc, log


def _finish(proc, log, timeout=60):
    try:
        _, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail(f"the interrupted run did not exit within {timeout} s")
    finally:
        log.close()
    return proc.returncode, err


def test_interrupt_tests_the_best_command_so_far_and_loses_nothing(env, tmp_path):
    out = tmp_path / "train"
    proc, log = _start_training(env, tmp_path, out)
    proc.send_signal(signal.SIGINT)
    code, err = _finish(proc, log)
    assert code == 130, err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("pyneuromech: interrupted after"), err
    assert "result.json" in lines[0]
    res = json.loads((out / "result.json").read_text())
    assert res["interrupted"] is True
    assert res["trials"] >= 3
    hist = json.loads((out / "history.json").read_text())["trials"]
    assert [h["trial"] for h in hist] == list(range(1, res["trials"] + 1))  # every trial recorded
    assert [h["score"] for h in hist] == [h["score"] for h in res["history"]]
    for name in ("test_trajectories.npz", "convergence.png"):
        assert (out / name).is_file()
    stdout = (tmp_path / "stdout.txt").read_text()
    assert f"trial {res['trials']}/200" in stdout and "interrupted after" in stdout


def test_two_quick_interrupts_stop_at_once_keep_the_history_and_resume_goes_on(env, tmp_path):
    """Two quick Ctrl-C leave history.json (and no finished result.json); the same command with
    --resume (and a budget two trials past the ones kept) tells the kept trials again without
    pressing and trains the rest: its result is a fresh run's of that budget, bit for bit."""
    out = tmp_path / "train"
    proc, log = _start_training(env, tmp_path, out)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    code, err = _finish(proc, log, timeout=30)
    assert code == 130, err
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("pyneuromech: interrupted"), err
    hist = json.loads((out / "history.json").read_text())["trials"]  # still valid JSON
    assert len(hist) >= 3
    assert [h["trial"] for h in hist] == list(range(1, len(hist) + 1))
    # the second Ctrl-C stops at once; if the first one's trial ended within the 0.1 s between
    # them, it lands in the test presses instead, which stop with what they measured
    if (out / "result.json").is_file():
        assert "testing of the best command so far stopped after" in lines[0] and "result.json" in lines[0], err
        assert "without figures" in lines[0], err
        assert json.loads((out / "result.json").read_text())["tests_interrupted"] is True
        assert (out / "test_trajectories.npz").is_file() and not list(out.glob("*.png")) + list(out.glob("*.gif"))
    else:
        assert str(out / "history.json") in lines[0], err
    assert "--resume" in lines[0]
    kept = len(hist)
    n = kept + 2
    r = cli(env, "train", "--button", "linear", "--trials", n, "--out", out, "--resume", "--set", "test_presses=5",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"trials 1-{kept} told again from history.json, no press" in r.stdout
    assert f"trial {kept}/{n}:" not in r.stdout and f"trial {n}/{n}:" in r.stdout
    f = cli(env, "train", "--button", "linear", "--trials", n, "--out", tmp_path / "fresh", "--set",
            "test_presses=5", cwd=tmp_path)
    assert f.returncode == 0, f.stderr
    a, b = (json.loads((d / "result.json").read_text()) for d in (out, tmp_path / "fresh"))
    assert a["resumed_trials"] == kept and b["resumed_trials"] == 0
    for k in ("seconds", "resumed_trials"):
        a.pop(k), b.pop(k)
    assert a == b


def test_an_interrupt_while_a_command_starts_is_one_line(env, tmp_path):
    """A Ctrl-C 0.2-0.6 s after the start lands while the child imports and sets up training:
    one line and exit 130 every time. (CPython ended such a child by SIGINT after it had caught
    the KeyboardInterrupt and said so, and the supervisor then added a second line.)"""
    for i, delay in enumerate(np.arange(0.2, 0.61, 0.05)):
        proc = subprocess.Popen([sys.executable, "-m", "pyneuromech.cli", "train", "--trials", "2", "--out",
                                 f"o{i}"], env=env, cwd=tmp_path, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True, preexec_fn=_sigint_default)
        time.sleep(delay)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        if proc.returncode == 0:  # it finished first: nothing to interrupt
            continue
        assert proc.returncode == 130 and "Traceback" not in err, (delay, proc.returncode, err)
        assert len(err.splitlines()) == 1 and err.startswith("pyneuromech: interrupted"), (delay, err)


def test_an_interrupt_that_a_c_extension_turns_into_an_import_error_is_one_line(monkeypatch, capsys):
    """A Ctrl-C inside a C extension's initialisation comes out of the import as an ImportError
    (numpy's "PyCapsule_Import could not import module datetime", seen under load by the test
    above): with the child's SIGINT handler it is an interrupt, one line and exit 130; an
    ImportError with no Ctrl-C before it is still raised."""
    def importing_numpy(args):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:  # what numpy's C code does with it
            raise ImportError("PyCapsule_Import could not import module \"datetime\"") from None
        return 0

    def broken_install(args):
        raise ImportError("No module named 'fmpy'")

    old = signal.signal(signal.SIGINT, cli_module._sigint)
    monkeypatch.setattr(cli_module, "_SIGINT_SEEN", False)
    try:
        monkeypatch.setattr(cli_module, "cmd_parameters", broken_install)
        with pytest.raises(ImportError, match="fmpy"):
            cli_module.main(["parameters"])
        monkeypatch.setattr(cli_module, "cmd_parameters", importing_numpy)
        assert cli_module.main(["parameters"]) == cli_module.EXIT_INTERRUPT
    finally:
        signal.signal(signal.SIGINT, old)
    err = capsys.readouterr().err
    assert err.splitlines() == ["pyneuromech: interrupted; results written so far are kept"]


def test_a_third_interrupt_kills_a_simulation_hung_in_native_code(env, tmp_path, fmu_dir):
    """A button FMU that hangs in fmi2DoStep (from its 115 000th call: the exercise press and
    trial 1 are done) cannot take a signal: two Ctrl-C do not stop it; the supervisor says so
    after a few seconds, and a third Ctrl-C kills it; trial 1's history stays."""
    from toy_fmus import hanging_copy

    fmu = hanging_copy(fmu_dir / "LinearButton.fmu", tmp_path / "Hangs.fmu", after_steps=115_000)
    out = tmp_path / "train"
    proc, log = _start_until(env, tmp_path, ["train", "--button-fmu", fmu, "--trials", 5, "--out", out],
                             [out / "history.json"], 1)
    time.sleep(1.0)  # well into trial 2, the hang
    proc.send_signal(signal.SIGINT)
    time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    time.sleep(cli_module.HINT_AFTER + 2.0)
    assert proc.poll() is None  # the hung child has not obeyed
    proc.send_signal(signal.SIGINT)
    code, err = _finish(proc, log, timeout=30)
    assert code == 130 and "Traceback" not in err, err
    lines = err.splitlines()
    assert len(lines) == 2, err
    assert lines[0].startswith("pyneuromech: still running") and "once more to kill it" in lines[0]
    assert lines[1] == "pyneuromech: killed at the third Ctrl-C; results written so far are kept"
    assert len(json.loads((out / "history.json").read_text())["trials"]) == 1


def test_interrupt_of_a_parallel_table_stops_every_button_and_keeps_the_table(env, tmp_path):
    """Ctrl-C once during `table2 --jobs 2`: the supervisor forwards it to the child's whole
    process group, so the two running buttons finish their trial and test; the two still
    queued learn of it from the stop event and do not start (as with --jobs 1), and the
    table's caption says which buttons were cut short."""
    out = tmp_path / "t2"
    proc, log = _start_until(env, tmp_path, ["table2", "--jobs", 2, "--trials", 200, "--out", out],
                             [out / b / "history.json" for b in ("linear", "tactile")], 2)
    proc.send_signal(signal.SIGINT)
    code, err = _finish(proc, log, timeout=120)
    assert code == 130, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    table = json.loads((out / "table2.json").read_text())["buttons"]
    assert set(table) == {"linear", "tactile"} and not (out / "touch" / "history.json").exists()
    assert all(r["interrupted"] and r["trials"] < 200 for r in table.values())
    assert "holds the buttons finished (none) and those cut short (linear, tactile)" in err, err
    caption = (out / "table2.md").read_text().splitlines()[0]
    assert "Cut short by Ctrl-C: linear" in caption and "tactile" in caption and "of 200 trials" in caption


def test_interrupt_of_a_sweep_keeps_the_values_done(env, tmp_path):
    """Ctrl-C during the first value of a serial sweep: that value is tested with its best
    command so far and written to sweep.json with its figures; the next value never starts."""
    out = tmp_path / "sw"
    proc, log = _start_until(env, tmp_path, ["sweep", "omega=0,0.33", "--button", "linear", "--trials", 200,
                                             "--out", out], [out / "omega=0" / "history.json"], 2)
    proc.send_signal(signal.SIGINT)
    code, err = _finish(proc, log, timeout=120)
    assert code == 130, err
    assert "Traceback" not in err and len(err.splitlines()) == 1 and "sweep.json" in err, err
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert list(rows) == ["omega=0"] and rows["omega=0"]["interrupted"] and 2 <= rows["omega=0"]["trials"] < 200
    assert (out / "sweep.png").stat().st_size > 0 and not (out / "omega=0.33").exists()
    caption = (out / "sweep.md").read_text().splitlines()[0]
    assert "Cut short by Ctrl-C: 0 " in caption and "of 200 trials" in caption and "0.33 not started" in caption


def test_interrupt_of_a_comparison_over_seeds_keeps_the_seed_done(env, tmp_path):
    """Ctrl-C during seed 1 of `compare --seeds 1,2`: both designs of seed 1 are written (the
    running one tested with its best command so far), the summary over seed 1 is written,
    seed 2 never starts, and the exit is 130 with one line naming the summary."""
    out = tmp_path / "cs"
    proc, log = _start_until(env, tmp_path, ["compare", "linear", "tactile", "--seeds", "1,2", "--trials", 200,
                                             "--out", out], [out / "seed-1" / "linear" / "history.json"], 2)
    proc.send_signal(signal.SIGINT)
    code, err = _finish(proc, log, timeout=120)
    assert code == 130, err
    assert "Traceback" not in err and len(err.splitlines()) == 1 and "compare_seeds.json" in err, err
    data = json.loads((out / "compare_seeds.json").read_text())
    assert data["seeds"] == [1] and data["complete"] is False and list(data["cases"]) == ["linear"]
    assert data["cases"]["linear"]["test_score"]["values"] == [
        json.loads((out / "seed-1" / "compare.json").read_text())["designs"]["linear"]["test_score"]]
    assert not (out / "seed-2").exists() and (out / "compare_seeds.png").stat().st_size > 0


def test_compare_over_seeds_prints_the_paired_table(env, tmp_path):
    r = cli(env, "compare", "linear", "linear:button.m_cap=0.004", "--seeds", "1,2", "--trials", 2,
            "--set", "test_presses=4", "--out", tmp_path / "c", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "paired by seed" in r.stdout and "| linear:button.m_cap=0.004 |" in r.stdout
    data = json.loads((tmp_path / "c" / "compare_seeds.json").read_text())
    assert data["complete"] and data["paired"]["linear:button.m_cap=0.004"]["test_score"]["n"] == 2


def test_sigterm_stops_the_supervised_run_in_one_line_and_keeps_the_history(env, tmp_path):
    """`kill PID` of the command: the supervisor forwards SIGTERM to the child's group, the
    child ends, and the supervisor says so in one line with 128 + 15; history.json stays."""
    out = tmp_path / "train"
    proc, log = _start_training(env, tmp_path, out)
    proc.send_signal(signal.SIGTERM)
    code, err = _finish(proc, log, timeout=30)
    assert code == 128 + signal.SIGTERM, err
    assert err.strip() == "pyneuromech: stopped by SIGTERM; results written so far are kept", err
    hist = json.loads((out / "history.json").read_text())["trials"]
    assert [h["trial"] for h in hist] == list(range(1, len(hist) + 1)) and len(hist) >= 3


def test_table2_of_some_buttons(env, tmp_path):
    """`table2 --buttons midair,touch`: those two, in Table 2's order, each the train result of
    that button; the others never train; a name that is no shipped button is one line."""
    r = cli(env, "table2", "--buttons", "midair,touch", "--trials", 2, "--set", "test_presses=3", "--out", "t",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    table = json.loads((tmp_path / "t" / "table2.json").read_text())["buttons"]
    assert list(table) == ["touch", "midair"]
    assert "| | touch | midair |" in (tmp_path / "t" / "table2.md").read_text()
    assert not (tmp_path / "t" / "linear").exists() and (tmp_path / "t" / "p_center_errors.png").is_file()
    one_line_error(cli(env, "table2", "--buttons", "linear,clicky", "--out", "u", cwd=tmp_path),
                   "--buttons", "'clicky' is none", "linear, tactile, touch, midair")
    assert not (tmp_path / "u").exists()


def test_a_full_disk_names_the_file_keeps_the_old_one_and_says_resume(tmp_path, monkeypatch):
    """A write that fails half way (ENOSPC: the disk is full) leaves the file as it was, no
    .tmp behind, and the one-line error names the file and says how to go on."""
    import errno

    from pyneuromech import protocol

    f = tmp_path / "history.json"
    protocol._write_json(f, {"trials": [1]})
    real = Path.write_text

    def full(self, text, *a, **kw):
        real(self, text[: len(text) // 2], *a, **kw)  # part of it reached the disk
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(OSError) as e:
        protocol._write_json(f, {"trials": [1, 2]})
    monkeypatch.undo()
    assert json.loads(f.read_text()) == {"trials": [1]} and not list(tmp_path.glob("*.tmp"))
    line = cli_module._oserror(e.value)
    assert line.startswith(f"{f}: No space left on device; free some space") and "--resume" in line, line


@pytest.mark.parametrize("extra, words", [
    (["--path", "fused"], "--path fused: a button FMU runs on the coupled path"),
    (["--press-fmu", "PRESS"], "--button-fmu and --press-fmu: a button FMU or a whole press model, not both"),
])
@pytest.mark.parametrize("command", ["press", "train", "parameters"])
def test_a_path_or_fmu_that_contradicts_the_button_fmu_is_refused(env, tmp_path, fmu_dir, command, extra, words):
    """--path fused beside --button-fmu (which runs the coupled path) and a button FMU beside a
    press FMU are refused in one line, not run as something else in silence."""
    extra = [str(fmu_dir / "LinearPress.fmu") if a == "PRESS" else a for a in extra]
    r = cli(env, command, "--button-fmu", fmu_dir / "LinearButton.fmu", *extra, cwd=tmp_path)
    assert r.returncode == 2 and words in r.stderr and r.stderr.count("\n") == 1, r.stderr


def test_build_model_builds_and_simulates_an_example_of_the_package(env, tmp_path):
    """build-model --class of a package Example (no files): its FMU in the current folder,
    simulated over its experiment annotation, the CSV and the plot beside it; the press it
    records is a real one (the switch makes at 2 mm of travel, within its 4 mm stop)."""
    r = cli(env, "build-model", "--class", "NeuroMechanic.Examples.PressLinearSwitch", "--simulate",
            "--plot", "press.x_b", "press.fc_ag", "command.u", cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert "simulated to 0.6 s; 3 variables" in r.stdout
    assert (tmp_path / "PressLinearSwitch.png").stat().st_size > 10_000
    data = np.genfromtxt(tmp_path / "PressLinearSwitch.csv", delimiter=",", names=True)
    assert data["time"][-1] == pytest.approx(0.6)
    # at the annotation's Interval, 0.1 ms (fmpy's own default would coarsen it to 0.8 ms)
    assert len(data) == 6001 and np.diff(data["time"]) == pytest.approx(1e-4)
    assert 2e-3 < data["pressx_b"].max() < 4.2e-3 and data["commandu"].max() == pytest.approx(0.35)


@pytest.mark.parametrize("args, words", [
    ([], ["no Modelica file given", "--class", "NeuroMechanic.Examples.PressLinearSwitch"]),
    (["--class", "NeuroMechanic.Examples.Nope"], ["--class NeuroMechanic.Examples.Nope",
                                                  "not a class of the NeuroMechanic package"]),
    (["--class", "NeuroMechanic.Examples.BaseClasses.PartialPress"], ["a partial model", "not a model to build"]),
    (["--class", "NeuroMechanic.Examples.PressLinearSwitch", "--simulate", "--plot", "press.nope"],
     ["--plot press.nope", "no such variable"]),
])
def test_build_model_with_bad_input_is_one_line(env, tmp_path, args, words):
    one_line_error(cli(env, "build-model", *args, cwd=tmp_path), *words)


def test_build_model_does_not_overwrite_a_shipped_fmu(env, fmu_dir, tmp_path):
    """A package class whose identifier is a shipped FMU's, built into the project's FMU folder,
    would be taken for the shipped one (this one, the bare component, breaks the contract)."""
    before = (fmu_dir / "MidAirButton.fmu").read_bytes()
    one_line_error(cli(env, "build-model", "--class", "NeuroMechanic.Components.MidAirButton", "--out", fmu_dir,
                       cwd=tmp_path), "MidAirButton.fmu is one of the project's own FMUs", "give another --out")
    assert (fmu_dir / "MidAirButton.fmu").read_bytes() == before


@pytest.mark.parametrize("stem", [".", "..", "compare.json", "test_presses.csv", "seed-1", "superseded-2"])
def test_a_design_named_like_the_comparisons_own_files_is_refused_before_training(env, tmp_path, stem):
    """A force-curve design is named by its file's stem: one that would be '.', '..', a file
    of the comparison's own or one of its seed-N / superseded-N folders would write its run
    outside --out or over the table, so it is refused in one line before anything trains."""
    from test_forcecurves import GOOD_ROWS, HEADER

    curve = tmp_path / "curves" / f"{stem}.csv"
    curve.parent.mkdir()
    curve.write_text(HEADER + "\n" + "\n".join(GOOD_ROWS) + "\n")
    r = cli(env, "compare", "linear", curve, "--trials", 1, "--set", "test_presses=2", "--no-animations",
            "--out", "sub/cmp", cwd=tmp_path)
    one_line_error(r, f"design name '{stem}' cannot be a folder of the comparison", "rename the file")
    assert "trial 1" not in r.stdout and not (tmp_path / "sub").exists()


@pytest.mark.parametrize("name, text", [("compare.json", '{"designs": 5}'), ("table2_seeds.json", '{"seeds": true}'),
                                        ("sweep.json", '{"rows": 1.5}'), ("compare.json", "[" * 100_000)])
def test_an_earlier_summary_of_the_wrong_shape_is_set_aside_not_a_traceback(env, tmp_path, name, text):
    """A fresh table into a folder whose summary JSON is damaged (a number where its cases
    are listed, or nested past the JSON reader's depth) sets that file aside and runs."""
    out = tmp_path / "o"
    out.mkdir()
    (out / name).write_text(text)
    command = {"compare.json": ["compare", "linear"], "table2_seeds.json": ["table2", "--buttons", "linear"],
               "sweep.json": ["sweep", "omega=0.33", "--button", "linear"]}[name]
    r = cli(env, *command, "--trials", 1, "--set", "test_presses=2", "--no-animations", "--out", out, cwd=tmp_path)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert (out / "superseded-1" / name).read_text() == text


def test_a_force_curve_of_ones_own_is_not_credited_to_thereminGoat(env, tmp_path):
    """press --force-curve names the curve it pressed, and credits ThereminGoat only for a
    curve of their collection (the shared set), not for a file of one's own."""
    shared = ROOT.parent / "shared" / "data" / "force-curves" / "cherry-mx-blue.csv"
    if not shared.is_file():
        pytest.skip(f"measured force curves not found at {shared.parent}")
    (tmp_path / "mine").mkdir()
    mine = tmp_path / "mine" / "my-switch.csv"
    mine.write_bytes(shared.read_bytes())
    for f, credited in ((shared, True), (mine, False)):
        r = cli(env, "press", "--force-curve", f, "--no-animations", "--out", tmp_path / f.stem, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert ("ThereminGoat" in r.stdout) is credited, r.stdout
        assert f"{f.name} on the linear table button: onset" in r.stdout
