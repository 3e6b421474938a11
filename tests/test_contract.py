"""check_button_file / button_problems / check_button on toy FMUs built from hand-made ModelIRs.

Every non-conforming variant differs from the conforming toy button in one respect and must
produce exactly one problem, which names the variable (or the file problem) and what to do.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from pyneuromech.contract import EXERCISE_PULSE, button_problems, check_button, check_button_file, exercise_button
from pyneuromech.fmi import FMUError, Slave, describe
from toy_fmus import K, edited_copy, nan_output_copy, without_member

ADVICE = ("re-export", "export it", "fmpy compile", "pass a", "check the path")


def only_problem(path) -> str:
    problems = check_button_file(path)
    assert len(problems) == 1, problems
    p = problems[0]
    assert "\n" not in p and any(a in p for a in ADVICE), p
    return p


def model_exchange_only(text: str) -> str:
    root = ET.fromstring(text)
    cs = root.find("CoSimulation")
    i = list(root).index(cs)
    root.remove(cs)
    root.insert(i, ET.Element("ModelExchange", {"modelIdentifier": cs.get("modelIdentifier")}))
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")


def test_conforming_button_has_no_problems(toy_fmus):
    assert check_button_file(toy_fmus["button"]) == []
    check_button(toy_fmus["button"])  # does not raise
    md = describe(toy_fmus["button"])
    assert button_problems(md) == []


def test_missing_x_make(toy_fmus):
    p = only_problem(toy_fmus["no_make"])
    assert "lacks the parameter 'x_make'" in p and "parameter Real x_make" in p


def test_x_b_as_parameter(toy_fmus):
    p = only_problem(toy_fmus["x_b_param"])
    assert "'x_b' has causality 'parameter'" in p and "needs 'output'" in p and "output Real x_b" in p


def test_s_cap_in_a_unit_without_a_base_unit(toy_fmus):
    p = only_problem(toy_fmus["mm"])
    assert "'s_cap' is in 'furlong'" in p and "needs 'm'" in p and "no BaseUnit" in p


def test_s_cap_in_a_unit_of_another_quantity(toy_fmus):
    p = only_problem(toy_fmus["cap_in_s"])
    assert "'s_cap' is in 's'" in p and "not of the same quantity" in p


def test_a_button_in_millimetres_presses_as_the_same_button_in_metres(toy_fmus, fmu_dir):
    """The toy button with positions in mm and velocity in mm/s, its UnitDefinitions saying
    mm = 0.001 m (as our build and OpenModelica write them): it meets the contract, the master
    converts f_contact / s_finger to it and s_cap / v_cap from it, and the press is the one of
    the toy in metres (to rounding), in the C loop as in the Python one, with x_b in mm."""
    from pyneuromech.contract import unit_conversions
    from pyneuromech.cosim import CoupledPress

    assert check_button_file(toy_fmus["in_mm"]) == []
    conv = unit_conversions(describe(toy_fmus["in_mm"]))
    assert conv == {n: (pytest.approx(1e-3), 0.0) for n in ("s_finger", "s_cap", "v_cap", "s_finger_start")}
    assert unit_conversions(describe(toy_fmus["button"])) == {}
    u = np.zeros(1000)
    u[100:400] = 0.5
    runs = {}
    for key, native in (("button", None), ("in_mm", None), ("in_mm", False)):
        cp = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", toy_fmus[key], native=native)
        try:
            runs[key, native] = cp.run(0.002, u, np.zeros(1000), duration=1.0)  # starting 2 mm above the cap
        finally:
            cp.close()
    m, mm, py = runs["button", None], runs["in_mm", None], runs["in_mm", False]
    assert all(np.array_equal(mm[k], py[k]) for k in mm if isinstance(mm[k], np.ndarray))
    for k in ("s_finger", "s_cap", "v_cap", "f_contact"):
        np.testing.assert_allclose(mm[k], m[k], rtol=1e-9, atol=1e-12 * np.max(np.abs(m[k])), err_msg=k)
    np.testing.assert_allclose(mm["x_b"], 1e3 * m["x_b"], rtol=1e-9, atol=1e-12)
    assert np.max(-m["s_cap"]) > 5e-3  # pressed well past the make point


def test_x_break_not_below_x_make(toy_fmus):
    p = only_problem(toy_fmus["hysteresis"])
    assert p.startswith("x_break (0.0015) must lie below x_make (0.001)") and "hysteresis" in p


def model_description_text(path) -> str:
    """The modelDescription.xml of the FMU ``path``, as text."""
    import zipfile

    with zipfile.ZipFile(path) as zf:
        return zf.read("modelDescription.xml").decode()


_X_MAKE_DECL = '<Real unit="m" start="0.002" />'  # the toy's x_make, as its modelDescription.xml has it


@pytest.mark.parametrize("name, attrs, words", [
    ("x_make", 'min="1" max="0"', ["'x_make' declares min=\"1\" max=\"0\", a minimum above its maximum",
                                   "declare min <= max"]),
    ("x_make", 'min="0.003"', ["'x_make' has the start value 0.002, outside its declared range (min=\"0.003\")"]),
    ("x_make", 'max="0.001"', ["'x_make' has the start value 0.002, outside its declared range (max=\"0.001\")"]),
    ("f_contact", 'min="1"', ["'f_contact' has the start value 0, outside its declared range (min=\"1\")"]),
])
def test_a_declared_range_without_its_start_or_any_value_is_one_problem(toy_fmus, fmu_dir, tmp_path, name, attrs,
                                                                        words):
    """A contract variable whose declared range holds no value (min above max: every value set
    for it is refused, `--set model.x_make=0.002` as 'below its minimum 1') or not its own start
    value: one problem line, and check_button (what press, train, compare and sweep run on load)
    refuses it in one line instead of training the button."""
    from pyneuromech.cosim import CoupledPress

    decl = {"x_make": _X_MAKE_DECL, "f_contact": '<Real unit="N" start="0.0" />'}[name]
    f = edited_copy(toy_fmus["button"], tmp_path / "Range.fmu",
                    lambda t: t.replace(decl, decl.replace(" start=", f" {attrs} start="), 1))
    assert f'{attrs} start=' in model_description_text(f)
    p = only_problem(f)
    assert all(w in p for w in words) and "re-export" in p, p
    with pytest.raises(FMUError) as e:
        check_button(f, f.name)
    assert str(e.value) == f"Range.fmu does not meet the button contract: {p}"
    with pytest.raises(FMUError, match="does not meet the button contract"):
        CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", f)


def test_a_declared_range_that_holds_the_start_is_no_problem(toy_fmus, tmp_path):
    f = edited_copy(toy_fmus["button"], tmp_path / "Ranged.fmu",
                    lambda t: t.replace(_X_MAKE_DECL, '<Real unit="m" min="0.002" max="0.002" start="0.002" />', 1))
    assert check_button_file(f) == []


def test_not_a_zip(tmp_path):
    f = tmp_path / "Button.fmu"
    f.write_text("<fmiModelDescription/>")
    p = only_problem(f)
    assert "not a zip archive" in p and "Button.fmu" in p


def test_missing_file(tmp_path):
    p = only_problem(tmp_path / "Nope.fmu")
    assert "no such FMU file" in p


def test_zip_without_model_description(toy_fmus, tmp_path):
    f = without_member(toy_fmus["button"], tmp_path / "NoXml.fmu", "modelDescription.xml")
    p = only_problem(f)
    assert "no modelDescription.xml" in p


def test_fmi1_description(toy_fmus, tmp_path):
    f = edited_copy(toy_fmus["button"], tmp_path / "Fmi1.fmu",
                    lambda t: t.replace('fmiVersion="2.0"', 'fmiVersion="1.0"'))
    p = only_problem(f)
    assert "FMI version 1.0" in p and "takes FMI 2.0 and 3.0" in p
    with pytest.raises(FMUError, match="FMI version 1.0"):
        Slave(f)


def test_fmi2_description_labelled_3_is_one_problem_not_a_schema_dump(toy_fmus, tmp_path):
    """An FMI 2.0 modelDescription that claims 3.0 (the FMI 3.0 schema gives it a dozen
    violations) is one line that says what it is; a mixed description falls to the schema."""
    f = edited_copy(toy_fmus["button"], tmp_path / "Fmi3.fmu",
                    lambda t: t.replace('fmiVersion="2.0"', 'fmiVersion="3.0"'))
    p = only_problem(f)
    assert 'says fmiVersion="3.0" but is written in FMI 2.0\'s form' in p and "guid" in p
    with pytest.raises(FMUError, match="written in FMI 2.0's form"):
        Slave(f)
    mixed = edited_copy(toy_fmus["button"], tmp_path / "Mixed.fmu",
                        lambda t: t.replace('fmiVersion="2.0"', 'fmiVersion="3.0"').replace(' guid=', ' instantiationToken='))
    problems = check_button_file(mixed)
    assert problems and all(p.startswith("fmpy validation:") for p in problems)


def test_model_exchange_only_with_a_co_simulation_binary(toy_fmus, tmp_path):
    """An FMI 2.0 FMU that declares Model Exchange only is a button the master integrates
    itself (tests/test_me_buttons.py), so its binary must be a Model Exchange one: a
    co-simulation binary relabelled so lacks the ME functions, named in one line."""
    f = edited_copy(toy_fmus["button"], tmp_path / "MeOnly.fmu", model_exchange_only)
    p = only_problem(f)
    assert "does not export fmi2CompletedIntegratorStep" in p and "fmpy compile MeOnly.fmu" in p
    with pytest.raises(FMUError, match="does not export fmi2CompletedIntegratorStep") as e:
        Slave(f)
    assert "\n" not in str(e.value)


def _binary_patched(src, dst, patch):
    """A copy of the FMU ``src`` whose linux64 binary is ``patch(bytes)``."""
    import zipfile

    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, patch(data) if item.filename.startswith("binaries/linux64/") else data)
    return dst


@pytest.mark.parametrize("patch, words", [
    (lambda b: b[:18] + (183).to_bytes(2, "little") + b[20:], "built for ARM aarch64 (64-bit); this machine is x86_64"),
    (lambda b: b[:4] + b"\x01" + b[5:], "built for x86_64 (32-bit); this machine is x86_64 (64-bit)"),
    (lambda b: b"MZ" + b[2:], "a Windows or macOS binary, not a Linux shared library"),
    (lambda b: b"garbage!" * 8, "not a shared library (no ELF header)"),
])
def test_a_binary_for_another_machine_is_named_so(toy_fmus, tmp_path, patch, words):
    """An FMU exported on another processor (or as another kind of binary) is named by what its
    header says, not by the loader's "No such file or directory" (which glibc gives for an
    ELF of another machine)."""
    f = _binary_patched(toy_fmus["button"], tmp_path / "Other.fmu", patch)
    p = only_problem(f)
    assert words in p and "fmpy compile Other.fmu" in p, p
    with pytest.raises(FMUError, match=words.replace("(", r"\(").replace(")", r"\)")):
        Slave(f)


def test_missing_binary_with_sources(toy_fmus, tmp_path):
    f = without_member(toy_fmus["button"], tmp_path / "NoBin.fmu", "binaries/linux64/ToyButton.so")
    p = only_problem(f)
    assert "no binary for linux64" in p and "fmpy compile NoBin.fmu" in p
    with pytest.raises(FMUError, match=r"NoBin.fmu: it has no binary for linux64 .*fmpy compile NoBin.fmu"):
        Slave(f)  # the checker's words, not fmpy's (and no extraction folder)


def test_schema_problems_are_each_reported(toy_fmus, tmp_path):
    f = edited_copy(toy_fmus["button"], tmp_path / "Banana.fmu",
                    lambda t: t.replace('causality="input"', 'causality="banana"'))
    problems = check_button_file(f)
    assert len(problems) == 2  # f_contact and s_finger
    assert all(p.startswith("fmpy validation: ") and "banana" in p and "re-export" in p for p in problems)
    with pytest.raises(FMUError, match=r"invalid modelDescription.xml .*banana.* and 1 more"):
        describe(f)


def test_several_problems_at_once(toy_fmus, tmp_path):
    def wreck(t: str) -> str:
        t = t.replace('unit="m/s"', 'unit="km/h"')  # v_cap (and der(cap.s)) in km/h
        return t.replace('name="x_break"', 'name="x_release"')
    f = edited_copy(toy_fmus["button"], tmp_path / "Wrecked.fmu", wreck)
    problems = check_button_file(f)
    assert any("'v_cap' is in 'km/h'" in p for p in problems), problems
    assert any("lacks the parameter 'x_break'" in p for p in problems), problems
    # km/h is not in UnitDefinitions: fmpy's validation says so, prefixed
    assert any(p.startswith("fmpy validation: ") and "km/h" in p and "v_cap" in p for p in problems), problems
    assert all("\n" not in p for p in problems)


def test_check_button_raises_one_line(toy_fmus):
    md = describe(toy_fmus["mm"])
    with pytest.raises(FMUError) as e:
        check_button(md, "CapInFurlong.fmu")
    msg = str(e.value)
    assert msg.startswith("CapInFurlong.fmu does not meet the button contract: ") and "'s_cap' is in 'furlong'" in msg
    assert "\n" not in msg


# -- the exercise press ---------------------------------------------------------------------------

def test_exercise_press_of_the_conforming_toy_follows_its_spring(toy_fmus, fmu_dir):
    """The toy cap (10 g on 400 N/m, 200 rad/s) is quasi-static under the 4 Hz muscle: its
    travel at the peak push is the peak contact force / k (within 3 %); it activates while
    pushed and releases after the push ends."""
    r = exercise_button(toy_fmus["button"], fmu_dir=fmu_dir)
    assert r.problems == []
    end = EXERCISE_PULSE[0] + EXERCISE_PULSE[2]
    assert EXERCISE_PULSE[0] < r.activated_at < end < r.released_at < 1.0
    assert r.cap_travel == pytest.approx(r.peak_contact_force / K, rel=0.03)
    assert "activates at" in r.summary() and "releases at" in r.summary()


@pytest.mark.parametrize("kind", ["Linear", "Tactile", "Touch", "MidAir"])
def test_exercise_press_of_the_shipped_buttons(fmu_dir, kind):
    """Each shipped button passes; the key switches bottom out at their 4 mm of travel, the
    touch surface gives under 0.1 mm, mid-air has no contact at all."""
    r = exercise_button(fmu_dir / f"{kind}Button.fmu", fmu_dir=fmu_dir)
    assert r.problems == [], r.problems
    end = EXERCISE_PULSE[0] + EXERCISE_PULSE[2]
    assert r.activated_at < end < r.released_at
    if kind in ("Linear", "Tactile"):
        assert r.cap_travel == pytest.approx(4.0e-3, abs=0.1e-3)
    elif kind == "Touch":
        assert 0 < r.cap_travel < 1e-4 and r.peak_contact_force > 1.0
    else:
        assert r.peak_contact_force == 0.0 and r.cap_rest < -0.05


@pytest.mark.parametrize("key, words", [
    ("rises", ["s_cap rises", "negative s_cap"]),
    ("offset", ["at rest s_cap = 2.00 mm", "shift s_cap"]),
    ("active_at_rest", ["at rest x_b = 0.003", "x_make = 0.002", "sign and offset"]),
    ("never_active", ["x_b reaches only", "below x_make = 0.002", "sign and unit"]),
    ("sticky", ["never releases", "x_break = 0.0012"]),
    ("contact_closed", ["at rest the contact x_b is already closed", "contact's condition"]),
    ("contact_never", ["the contact x_b never closes", "cap travel 10.", "--push"]),
])
def test_exercise_press_names_what_a_conforming_table_hides(toy_fmus, fmu_dir, key, words):
    """Declarations that meet the contract, behaviour that does not: one problem line each."""
    assert check_button_file(toy_fmus[key]) == []
    problems = exercise_button(toy_fmus[key], fmu_dir=fmu_dir).problems
    assert len(problems) == 1, problems
    assert "\n" not in problems[0]
    for w in words:
        assert w in problems[0], (w, problems[0])


def test_exercise_press_of_a_button_that_turns_nan(toy_fmus, fmu_dir):
    """A conforming toy whose cap acceleration gets sqrt(s_cap + 0.5 mm): NaN once pressed
    0.5 mm. The exercise press reports the failing step in one line instead of passing it."""
    fmu = toy_fmus["nan_button"]
    assert check_button_file(fmu) == []
    r = exercise_button(fmu, fmu_dir=fmu_dir)
    assert len(r.problems) == 1
    assert r.problems[0].startswith("pressing it failed:") and "nan" in r.problems[0].lower()
    assert r.activated_at is None


def test_a_button_whose_output_turns_nan_is_named_not_the_finger(tmp_path, fmu_dir):
    """A button FMU that steps without error but reports NaN outputs (fmi2GetReal patched, from
    its 2000th call, ~0.2 s into a press): the finger is the FMU that fails on that input, but
    the error names the button, its output and the time (CoupledPress._upstream)."""
    from pyneuromech.cosim import CoupledPress

    messages = []
    for native in (True, False):  # the loop in C and in Python word it alike
        fmu = nan_output_copy(fmu_dir / "LinearButton.fmu", tmp_path / f"{native}" / "NanOutput.fmu",
                              after_calls=2000)
        assert check_button_file(fmu) == []
        cp = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", fmu, native=native)
        t = np.arange(300) * 1e-3
        try:
            with pytest.raises(FMUError) as e:
                cp.run(0.0, np.where(t >= 0.02, 0.5, 0.0), 0 * t, duration=0.3, h=1e-4)
        finally:
            cp.close()
        messages.append(str(e.value).replace(str(fmu.parent), "DIR"))
    msg = messages[0]
    assert msg.startswith("button (NanOutput.fmu): its output s_cap became nan at t = 0.19"), msg
    assert "check-button" in msg and "finger" not in msg.lower()
    assert messages[1] == msg


@pytest.mark.parametrize("stem", ["Linear", "Tactile", "Touch", "MidAir"])
def test_exercise_press_says_which_buttons_take_a_1_ms_step(fmu_dir, stem):
    """The exercise press is also made at 1 ms: where no light cap rides on the pulp (touch,
    mid-air) the coupling is second order and that press stays within 0.05 mm of the 0.1 ms one
    (measured 0.004 / 0.015 mm); a key switch's cap rides on the stiff pulp, which the finger
    follows within the step with its interpolated inputs (DESIGN.md §6): 0.038 / 0.039 mm
    (linear / tactile). With the finger's inputs held over the step (`interpolate=False`,
    --set interpolate_inputs=false) a key switch strays 0.59 / 0.50 mm and keeps 0.1 ms."""
    r = exercise_button(fmu_dir / f"{stem}Button.fmu", fmu_dir=fmu_dir)
    assert r.problems == []
    assert r.coarse_step_ok
    assert r.coarse_step_error < 5e-5 and "--set h_coupled=0.001" in r.step_advice()
    if stem in ("Linear", "Tactile"):
        r = exercise_button(fmu_dir / f"{stem}Button.fmu", fmu_dir=fmu_dir, interpolate=False)
        assert not r.coarse_step_ok
        assert 2e-4 < r.coarse_step_error < 1e-3 and "keep the default 0.1 ms" in r.step_advice()


def test_a_button_whose_reset_fails_is_instantiated_again_and_presses_alike(tmp_path, fmu_dir):
    """An FMU whose fmi2Reset returns fmi2Error (FMI 2.0 requires it; some exporters' FMUs fail
    it): the master frees and instantiates the instance again before each press instead, so
    a reused Presser gives the presses of the shipped button bit for bit, and the exercise
    press names the failure (not a blocking problem: training goes on, with a warning)."""
    from toy_fmus import reset_failing_copy

    from pyneuromech.neural import Command
    from pyneuromech.protocol import Presser

    bad = reset_failing_copy(fmu_dir / "LinearButton.fmu", tmp_path / "NoReset.fmu")
    r = exercise_button(bad, fmu_dir=fmu_dir)
    assert len(r.problems) == 1 and "fmi2Reset fails" in r.problems[0] and "does not implement" in r.problems[0]
    assert r.blocking == [] and r.activated_at is not None
    ours, theirs = Presser("linear", path="coupled"), Presser("linear", button_fmu=bad)
    try:
        for i in range(3):
            a, b = (p.press(Command(0.1, 0.35, 0.15), 0.2, np.random.default_rng(i)) for p in (ours, theirs))
            assert np.array_equal(a.trajectory.s_finger, b.trajectory.s_finger), i
            assert a.activation_time == b.activation_time
        assert theirs.sim.button.reset_failure and ours.sim.button.reset_failure is None
    finally:
        ours.close()
        theirs.close()


def test_an_fmu_instantiable_once_per_process_gets_a_binary_per_instance(tmp_path, fmu_dir, monkeypatch):
    """canBeInstantiatedOnlyOncePerProcess="true", and the binary refuses a second live
    instance (toy_fmus.once_per_process_copy): sharing one loaded library, as an ordinary
    FMU's instances do, the second instance fails; each Slave loads a private copy instead,
    so training (whose check press runs beside the training's instance) gives the shipped
    button's result bit for bit, and the private copies go when the instances close."""
    import pathlib

    import pyneuromech.fmi as fmi
    from toy_fmus import once_per_process_copy

    from pyneuromech.protocol import Settings, train

    once = once_per_process_copy(fmu_dir / "LinearButton.fmu", tmp_path / "Once.fmu")
    with monkeypatch.context() as m:  # the shared extraction every instance of an ordinary FMU loads
        shared = fmi._unzipped
        m.setattr(fmi, "_unzipped", lambda path, private=False: shared(path))
        first = Slave(once, "first")
        try:
            with pytest.raises(FMUError, match="only once per process"):
                Slave(once, "second")
        finally:
            first.close()
    first = Slave(once, "first")
    try:
        second = Slave(once, "second")  # while `first` lives: its own copy
        dirs = [pathlib.Path(first._private_dir), pathlib.Path(second._private_dir)]
        assert dirs[0] != dirs[1] and all(d.is_dir() for d in dirs)
        second.close()
        assert not dirs[1].exists()
    finally:
        first.close()
    small = Settings(attempts=3, test_presses=4)
    a = train("linear", trials=2, seed=3, button_fmu=once, settings=small, figures=False, progress=None)
    b = train("linear", trials=2, seed=3, path="coupled", settings=small, figures=False, progress=None)
    assert np.array_equal(a["pc_o"], b["pc_o"], equal_nan=True) and a["peak_muscle_force_n"] == b["peak_muscle_force_n"]


def test_a_button_without_the_optional_start_height_is_pressed_as_mid_air_too(toy_fmus):
    """s_finger_start is optional in the contract: a button without it, trained with mid-air's
    start heights (--kind midair, 3 cm above), is pressed like the same button with it
    (whose equations do not use it), instead of the master handing the parameter elsewhere."""
    from pyneuromech.protocol import simulate_press

    assert check_button_file(toy_fmus["no_start"]) == []
    cmd = (0.1, 0.6, 0.2)
    a = simulate_press("midair", cmd, seed=4, button_fmu=toy_fmus["no_start"]).trajectory
    b = simulate_press("midair", cmd, seed=4, button_fmu=toy_fmus["button"]).trajectory
    assert a.s_finger[0] > 0.01
    assert np.array_equal(a.s_finger, b.s_finger) and np.array_equal(a.x_b, b.x_b)



def test_an_integer_or_boolean_x_b_meets_the_contract(toy_fmus):
    """x_b may be an encoder's count (Integer, with thresholds in counts) or a switch contact
    (Boolean: true is made, and it needs no x_make / x_break); an Integer x_b still needs them."""
    for key in ("contact", "counter"):
        assert check_button_file(toy_fmus[key]) == [], key
    md = describe(toy_fmus["contact"])
    assert {v.name: v.type for v in md.modelVariables}["x_b"] == "Boolean"
    assert not {"x_make", "x_break"} & {v.name for v in md.modelVariables}
    p = only_problem(toy_fmus["counter_no_make"])
    assert "lacks the parameter 'x_make'" in p


def test_a_contact_and_a_count_activate_where_their_travel_says(toy_fmus, fmu_dir):
    """Three buttons with the same cap and spring, whose x_b differ only in type: the travel
    itself (Real, make 2 mm, break 1.2 mm), a contact closed from 2 mm of travel (Boolean) and
    the travel in whole 0.1 mm counts (Integer, make 20, break 12). The presses are the same
    (x_b feeds nothing back), all three make within the same recorded sample, and they release
    in the order their break travel says: the contact below 2 mm, the count below 1.3 mm (the
    count is 12 from 1.2 mm up to 1.3 mm), the travel at 1.2 mm. The loop in C reads the
    Integer and Boolean x_b as the Python loop does, bit for bit."""
    from pyneuromech.cosim import CoupledPress
    from pyneuromech.sensing import ActivationDetector

    u = np.zeros(1000)
    u[100:400] = 0.5  # the exercise press's pulse, 1 ms samples
    runs = {}
    for key in ("button", "contact", "counter"):
        for native in (None, False):
            cp = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", toy_fmus[key], native=native)
            try:
                assert (cp.native is not None) == (native is None)
                runs[key, native] = cp.run(0.0, u, np.zeros(1000), duration=1.0)
            finally:
                cp.close()
        a, b = runs[key, None], runs[key, False]
        assert all(np.array_equal(a[s], b[s]) for s in a if isinstance(a[s], np.ndarray)), key
    real, contact, count = (runs[k, None] for k in ("button", "contact", "counter"))
    for other in (contact, count):
        assert np.array_equal(other["s_finger"], real["s_finger"])
    assert set(np.unique(contact["x_b"])) == {0.0, 1.0} and (contact["x_make"], contact["x_break"]) == (1.0, 0.0)
    assert np.array_equal(count["x_b"], np.floor(-real["s_cap"] / 1e-4 + 1e-9))
    ev = {k: ActivationDetector(r["x_make"], r["x_break"]).events(r["t"], r["x_b"])
          for k, r in (("real", real), ("contact", contact), ("count", count))}
    (t_make, t_real), (c_make, t_contact), (n_make, t_count) = (ev[k][0] for k in ("real", "contact", "count"))
    dt = float(real["t"][1] - real["t"][0])  # the recorded samples' interval, 1 ms
    # a Real x_b's crossing is interpolated between samples; a contact is made at the first
    # sample where it is true, so up to one sample later
    assert 0 <= c_make - t_make < dt and abs(n_make - t_make) < dt
    assert t_contact < t_count < t_real + dt and t_real - t_contact > 5 * dt
    assert -np.interp(t_contact, real["t"], real["s_cap"]) < 2e-3 + 1e-9


@pytest.mark.parametrize("factor", ["0", "-0.001", "nan", "1e300"])
def test_a_base_unit_with_an_impossible_factor_is_a_problem(toy_fmus, tmp_path, factor):
    """The toy in mm with its mm BaseUnit's factor edited: no factor that is not a positive
    number of a plausible size converts anything; one problem line per variable in mm that
    names the factor (not a crash, a silent zero velocity, or a finger blamed for it)."""
    fmu = edited_copy(toy_fmus["in_mm"], tmp_path / "Edited.fmu",
                      lambda t: t.replace('<BaseUnit m="1" factor="0.001" />', f'<BaseUnit m="1" factor="{factor}" />'))
    problems = check_button_file(fmu)
    assert problems and all("factor" in p for p in problems), problems  # a NaN fails fmpy's schema first
    assert all("'mm'" in p for p in problems if "BaseUnit's factor" in p)
    assert "mm/s" not in " ".join(problems)  # its own BaseUnit is sound


def test_a_contact_that_declares_thresholds_of_its_own_takes_any_values(toy_fmus, fmu_dir, tmp_path):
    """A Boolean x_b with x_make / x_break parameters as well: they are no thresholds of the
    display (the contact is), so no make/break order is imposed on them, and the press is the
    contact's."""
    from pyneuromech.protocol import Settings, check_model_parameters, simulate_press

    fmu = toy_fmus["contact_own_thresholds"]
    assert check_button_file(fmu) == []
    st = Settings(model=(("x_make", 0.0008),))  # below its x_break of 1.2 mm
    check_model_parameters("linear", st, button_fmu=fmu)  # does not raise
    a = simulate_press("linear", (0.1, 0.4, 0.15), seed=3, button_fmu=fmu, settings=st)
    b = simulate_press("linear", (0.1, 0.4, 0.15), seed=3, button_fmu=toy_fmus["contact"])
    assert a.activated and a.activation_time == b.activation_time


def test_an_integer_x_b_beyond_the_integer_range_fails_by_name(toy_fmus, fmu_dir):
    """A count of the travel in picometres passes 2^31 at 2.1 mm: fmi2GetInteger refuses it
    naming the variable, instead of handing the master a wrapped number."""
    r = exercise_button(toy_fmus["counter_overflow"], fmu_dir=fmu_dir)
    assert len(r.problems) == 1 and "outside the range of an Integer" in r.problems[0] and '"x_b"' in r.problems[0]


def test_a_press_model_whose_declared_range_holds_no_value_is_refused_in_one_line(fmu_dir, tmp_path):
    """The press contract's variables are range-checked as a button's are: LinearPress with
    x_make declared min="1" max="0" is still a press model (not taken for a button), and
    check_press names the range."""
    from pyneuromech.contract import check_press, press_problems

    def edit(text):
        i = text.index('name="x_make"')
        j = text.index('<Real unit="m" start="0.002"', i)
        return text[:j] + '<Real unit="m" min="1" max="0" start="0.002"' + text[j + len('<Real unit="m" start="0.002"'):]

    bad = edited_copy(fmu_dir / "LinearPress.fmu", tmp_path / "BadRange.fmu", edit)
    assert press_problems(describe(bad)) == []
    with pytest.raises(FMUError) as exc:
        check_press(bad, "linear")
    assert str(exc.value).count("\n") == 0
    assert "BadRange.fmu: 'x_make' declares min=\"1\" max=\"0\", a minimum above its maximum" in str(exc.value)
    check_press(fmu_dir / "LinearPress.fmu", "linear")  # the shipped one: no problem


def test_a_press_model_with_a_contact_presses_as_its_real_twin(toy_fmus):
    """A press model (the fused path's contract) may have a Boolean x_b too: it meets the press
    contract without thresholds, and its press is its Real twin's, with x_b = travel >= 2 mm
    in every record and make / break at 1 / 0."""
    from pyneuromech.contract import check_press, press_problems
    from pyneuromech.cosim import FusedPress

    assert press_problems(describe(toy_fmus["contact_press"])) == []
    check_press(toy_fmus["contact_press"])  # does not raise
    u = np.zeros(1000)
    u[100:400] = 0.5  # 1 N against 50 N/m: 20 mm of travel
    out = {}
    for key in ("press", "contact_press"):
        fp = FusedPress(toy_fmus[key])
        try:
            out[key] = fp.run(0.0, u, np.zeros(1000), duration=1.0, h=1e-3)
        finally:
            fp.close()
    real, contact = out["press"], out["contact_press"]
    assert np.array_equal(real["s_finger"], contact["s_finger"]) and real["x_b"].max() > 0.015
    assert np.array_equal(contact["x_b"], (real["x_b"] >= 2e-3).astype(float))
    assert (contact["x_make"], contact["x_break"]) == (1.0, 0.0) and (real["x_make"], real["x_break"]) == (2e-3, 1.5e-3)


def test_an_x_b_of_another_type_is_one_line(toy_fmus, tmp_path):
    """A String x_b: one problem, its type, with both ways out (a Real transducer or a Boolean
    contact); no lines about the thresholds that only a Real or Integer x_b would need."""
    import re

    def to_string(text):
        return re.sub(r'(<ScalarVariable name="x_b"[^>]*variability=")continuous(" initial="calculated">\s*)'
                      r'<Real unit="m" />', r'\1discrete\2<String />', text)

    p = only_problem(edited_copy(toy_fmus["button"], tmp_path / "StringXb.fmu", to_string))
    assert "'x_b' is String" in p and "output Real x_b" in p and "output Boolean x_b" in p


def test_the_one_line_names_every_lacking_variable_together(toy_fmus, fmu_dir):
    """check_button's one line: two or more lacking variables named together by causality,
    every other problem as check-button words it, one lacking variable in full."""
    from pyneuromech.contract import one_line

    full = button_problems(describe(fmu_dir / "Finger.fmu"))  # the finger: no button at all
    line = one_line(full)
    assert line.startswith("it lacks the output x_b and the parameters x_make, x_break (")
    others = [p for p in full if not p.startswith("it lacks the ")]
    assert others and all(p in line for p in others)
    assert len(line) < len("; ".join(full))
    single = button_problems(describe(toy_fmus["no_make"]))
    assert one_line(single) == "; ".join(single)  # one lacking variable: its full sentence


def test_an_fmu_without_unit_definitions_is_one_line_naming_its_units(toy_fmus, tmp_path):
    """An FMU whose variables name units it never defines (FMI requires each in UnitDefinitions;
    an export without them fails fmpy's check on nearly every variable) is refused in one line
    that names each unit with its variables, not a line per variable: in check-button and on load."""
    import re as _re

    f = edited_copy(toy_fmus["button"], tmp_path / "NoUnits.fmu",
                    lambda t: _re.sub(r"\s*<UnitDefinitions>.*?</UnitDefinitions>", "", t, flags=_re.S))
    problems = check_button_file(f)
    assert len(problems) == 1, problems
    p = problems[0]
    assert p.startswith("fmpy validation: ") and "UnitDefinitions do not define" in p and "\n" not in p
    assert "'m/s' (" in p and "'N' (" in p and "'kg' (" in p
    with pytest.raises(FMUError) as e:
        describe(f)
    assert "UnitDefinitions do not define" in str(e.value) and " more); re-export" not in str(e.value)
    assert len(e.value.problems) == 1


def test_an_input_the_master_does_not_drive_is_noted_with_the_value_it_keeps(toy_fmus, tmp_path):
    """A button FMU with an input beyond the contract's (a temperature, say) is pressed with
    that input at its start value: check-button's notes say so and how to vary it."""
    from pyneuromech.contract import button_notes

    extra = ('<ScalarVariable name="temperature" valueReference="9999" causality="input" '
             'variability="continuous" description="ambient temperature"><Real start="313"/></ScalarVariable>\n')
    f = edited_copy(toy_fmus["button"], tmp_path / "Extra.fmu",
                    lambda t: t.replace("</ModelVariables>", extra + "</ModelVariables>"))
    notes = button_notes(describe(f))
    said = [n for n in notes if "'temperature'" in n]
    assert len(said) == 1 and "keeps its start value (313)" in said[0] and "--set model.temperature" in said[0]
    assert not any("input" in n for n in button_notes(describe(toy_fmus["button"])))
