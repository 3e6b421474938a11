"""FMI 3.0 button FMUs on the separate-FMU path (fmi.Slave3, pnm_master.c's pnm3_* adapters).

The toy buttons of tests/toy_fmus.py are built twice, as FMI 2.0 (the `toy_fmus` fixture) and
as FMI 3.0 (same model, same RK4): a press must come out bit for bit the same through either
interface, in the C loop (adapters) and in the Python loop (wrappers around the bare fmi3
calls), with a Real, a Boolean (contact) and an Integer (count) x_b.
"""
from __future__ import annotations

import ctypes
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pyneuromech.contract import check_button_file, exercise_button
from pyneuromech.cosim import SIGNALS, CoupledPress, _load_native
from pyneuromech.fmi import FMUError, Slave, Slave3, _Adapter, adapters, describe
from pyneuromech.sensing import ActivationDetector
from toy_fmus import button_ir, contact_button_ir, counter_button_ir, edited_copy, nan_button_ir

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def fmi3_toys(tmp_path_factory):
    """FMI 3.0 builds of the toy buttons, under the FMI 2.0 toys' identifiers."""
    from pyneuromech.build.fmu import build_fmus

    irs = {"button": button_ir("ToyButton"), "contact": contact_button_ir("ContactButton"),
           "counter": counter_button_ir("CounterButton"), "nan_button": nan_button_ir("NanButton")}
    paths = build_fmus(list(irs.values()), tmp_path_factory.mktemp("fmi3_toys"), fmi_version="3.0")
    return dict(zip(irs, paths))


def _press(fmu_dir, button, native):
    n = 600
    t = np.arange(n) * 1e-3
    u_ag = np.where((t >= 0.05) & (t < 0.3), 0.5, 0.0)
    sim = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", button, native=native)
    try:
        return sim.run(0.0, u_ag, np.zeros(n), duration=0.6, h=1e-4), type(sim.button)
    finally:
        sim.close()


@pytest.mark.parametrize("key", ["button", "contact", "counter"])
def test_fmi3_button_presses_bit_for_bit_like_its_fmi2_build(key, toy_fmus, fmi3_toys, fmu_dir):
    ref, kind2 = _press(fmu_dir, toy_fmus[key], None)
    assert kind2 is Slave
    ev = ActivationDetector(ref["x_make"], ref["x_break"]).events(ref["t"], ref["x_b"])
    assert ev and ev[0][1] is not None  # the press makes and releases: the comparison is not of a rest
    for native in (None, False):  # C loop through the adapters; Python loop through the wrappers
        out, kind3 = _press(fmu_dir, fmi3_toys[key], native)
        assert kind3 is Slave3
        for name in SIGNALS:
            np.testing.assert_array_equal(out[name], ref[name], err_msg=f"{name}, native={native}")
        assert (out["x_make"], out["x_break"]) == (ref["x_make"], ref["x_break"])


def test_fmi3_button_meets_the_contract_and_is_checked_like_fmi2(toy_fmus, fmi3_toys, fmu_dir):
    f3 = fmi3_toys["contact"]
    assert describe(f3).fmiVersion == "3.0"
    assert check_button_file(f3) == []
    with Slave(f3) as sl:
        assert isinstance(sl, Slave3)
        assert sl.typed_port(["x_b"]).type == "Boolean"  # an FMI 3.0 Boolean output, read widened to int
    r3, r2 = exercise_button(f3, fmu_dir=fmu_dir), exercise_button(toy_fmus["contact"], fmu_dir=fmu_dir)
    assert r3.problems == [] and r3.activated_at is not None
    assert (r3.activated_at, r3.released_at, r3.cap_travel) == (r2.activated_at, r2.released_at, r2.cap_travel)


def _retyped(text: str, name: str, new_tag: str) -> str:
    import re

    return re.sub(rf'<Float64 name="{name}"', f'<{new_tag} name="{name}"', text, count=1)


def test_fmi3_x_b_of_a_type_the_contract_does_not_take_is_named_in_fmi3_words(fmi3_toys, tmp_path):
    f = edited_copy(fmi3_toys["button"], tmp_path / "Float32Xb.fmu", lambda t: _retyped(t, "x_b", "Float32"))
    problems = [p for p in check_button_file(f) if not p.startswith("fmpy validation")]
    assert len(problems) == 1, problems
    assert "'x_b' is Float32, the contract needs Float64 or Int32 or Boolean" in problems[0]


def test_fmi3_array_variable_is_refused_as_not_a_scalar(fmi3_toys, tmp_path):
    import re

    def to_array(text):
        return re.sub(r'(<Float64 name="s_cap"[^>]*?)\s*/>', r'\1><Dimension start="2" /></Float64>', text, count=1)

    f = edited_copy(fmi3_toys["button"], tmp_path / "ArrayCap.fmu", to_array)
    problems = [p for p in check_button_file(f) if not p.startswith("fmpy validation")]
    assert len(problems) == 1, problems
    assert "'s_cap' is an array (2)" in problems[0] and "scalar" in problems[0]


def test_fmi3_description_labelled_2_is_one_problem(fmi3_toys, tmp_path):
    f = edited_copy(fmi3_toys["button"], tmp_path / "Labelled2.fmu",
                    lambda t: t.replace('fmiVersion="3.0"', 'fmiVersion="2.0"'))
    (p,) = check_button_file(f)
    assert 'says fmiVersion="2.0" but is written in FMI 3.0\'s form' in p and "instantiationToken" in p
    assert "re-export" in p


def test_fmi3_names_its_own_calls_and_variables_in_errors(fmi3_toys, fmu_dir):
    with Slave(fmi3_toys["button"]) as sl:
        with pytest.raises(FMUError, match="has no Float64 variable 'nope'"):
            sl.port(["nope"])
        with pytest.raises(FMUError, match="fmi3GetFloat64 of s_cap"):  # before start(): the FMU refuses
            sl.get(sl.port(["s_cap"]))
    with pytest.raises(FMUError) as e:
        _press(fmu_dir, fmi3_toys["nan_button"], None)
    msg = str(e.value)
    assert "fmi3DoStep" in msg and "NanButton.fmu" in msg and "nan" in msg.lower(), msg
    assert "\n" not in msg


def _adapter_lib(fmu_dir):
    _, lib = _load_native(fmu_dir)
    assert lib is not None, "pnm_master.so is built with the FMUs"
    return adapters(lib)


def test_adapter_step_fails_when_the_fmu_asks_to_terminate(fmu_dir):
    """pnm3_do_step: an FMU that returns OK but sets terminateSimulation (or returns early)
    fails the step with status 3 and says which; a plain OK step passes its status through."""
    lib = _adapter_lib(fmu_dir)
    step_t = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                              ctypes.POINTER(ctypes.c_bool), ctypes.POINTER(ctypes.c_bool),
                              ctypes.POINTER(ctypes.c_bool), ctypes.POINTER(ctypes.c_double))
    asked = {"terminate": False, "early": False, "status": 0}

    def fake_step(inst, t, h, no_set, event, terminate, early, last):
        terminate[0], early[0] = asked["terminate"], asked["early"]
        last[0] = t + (h / 2 if asked["early"] else h)
        return asked["status"]

    fn = step_t(fake_step)
    ad = _Adapter(None, None, ctypes.cast(fn, ctypes.c_void_p).value, None, None, None, 0, 0.0)
    ref = ctypes.c_void_p(ctypes.addressof(ad))
    assert lib.pnm3_do_step(ref, 0.5, 0.01, 1) == 0 and ad.terminated == 0 and ad.last_time == 0.51
    asked["status"] = 1  # a warning passes as a warning
    assert lib.pnm3_do_step(ref, 0.5, 0.01, 1) == 1 and ad.terminated == 0
    asked.update(status=0, terminate=True)
    assert lib.pnm3_do_step(ref, 0.5, 0.01, 1) == 3 and ad.terminated == 1
    ad.terminated = 0
    asked.update(terminate=False, early=True)
    assert lib.pnm3_do_step(ref, 0.5, 0.01, 1) == 3 and ad.terminated == 2 and ad.last_time == 0.505


def test_adapter_widens_fmi3_booleans_in_chunks(fmu_dir):
    """fmi3Boolean is one byte: pnm3_get_boolean reads it in chunks of 16 into the loop's ints."""
    lib = _adapter_lib(fmu_dir)
    get_t = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint), ctypes.c_size_t,
                             ctypes.POINTER(ctypes.c_bool), ctypes.c_size_t)
    calls = []

    def fake_get(inst, vr, nvr, values, n_values):
        calls.append((nvr, n_values))
        for i in range(nvr):
            values[i] = vr[i] % 3 == 0
        return 0

    fn = get_t(fake_get)
    ad = _Adapter(None, None, None, None, None, ctypes.cast(fn, ctypes.c_void_p).value, 0, 0.0)
    n = 37
    vrs, out = (ctypes.c_uint * n)(*range(n)), (ctypes.c_int * n)(*([7] * n))
    assert lib.pnm3_get_boolean(ctypes.c_void_p(ctypes.addressof(ad)), vrs, n, out) == 0
    assert list(out) == [1 if i % 3 == 0 else 0 for i in range(n)]
    assert calls == [(16, 16), (16, 16), (5, 5)]


def _cli(fmu_dir, cwd, *args) -> subprocess.CompletedProcess:
    """`pyneuromech ARGS` in a child process on the fixture's FMUs (never rebuilt)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYNEUROMECH_FMU_DIR=str(fmu_dir), PYNEUROMECH_NO_BUILD="1")
    return subprocess.run([sys.executable, "-m", "pyneuromech.cli", *map(str, args)], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def test_check_button_cli_on_an_fmi3_fmu(fmi3_toys, fmu_dir, tmp_path):
    r = _cli(fmu_dir, tmp_path, "check-button", fmi3_toys["counter"])
    assert r.returncode == 0, r.stdout + r.stderr
    assert "FMI 3.0 co-simulation" in r.stdout and "activates at 0.1" in r.stdout


def test_fmi3_press_model_runs_the_fused_path_bit_for_bit_like_fmi2(toy_fmus, tmp_path):
    """A whole press model as FMI 3.0 (FusedPress through Slave3's wrappers) presses as its
    FMI 2.0 build, with a Real and with a Boolean (contact) x_b."""
    from pyneuromech.build.fmu import build_fmus
    from pyneuromech.cosim import FusedPress
    from toy_fmus import press_ir

    f3 = dict(zip(("press", "contact_press"), build_fmus(
        [press_ir("ToyPress"), press_ir("ToyContactPress", x_b_type="Boolean")], tmp_path, fmi_version="3.0")))
    n = 400
    t = np.arange(n) * 1e-3
    u_ag = np.where((t >= 0.05) & (t < 0.25), 0.6, 0.0)
    for key, f in f3.items():
        outs = []
        for path in (toy_fmus[key], f):
            fp = FusedPress(path)
            try:
                outs.append(fp.run(0.0, u_ag, np.zeros(n), duration=0.4, h=1e-3))
            finally:
                fp.close()
        assert isinstance(FusedPress(f).slave, Slave3)
        assert np.ptp(outs[0]["s_finger"]) > 1e-3  # the toy press moves
        for name in SIGNALS:
            np.testing.assert_array_equal(outs[1][name], outs[0][name], err_msg=f"{key}: {name}")


def test_build_button_cli_writes_fmi3_on_request(fmu_dir, tmp_path):
    r = _cli(fmu_dir, tmp_path, "build-button", ROOT / "tests/data/MyButtons.mo", "--class", "MyButtons.ContactDome",
             "--out", tmp_path, "--fmi-version", "3.0")
    assert r.returncode == 0, r.stdout + r.stderr
    fmu = tmp_path / "ContactDome.fmu"
    assert describe(fmu).fmiVersion == "3.0", list(tmp_path.iterdir())
    assert "FMI 3.0 co-simulation" in r.stdout and "activates at" in r.stdout


def test_every_fmu_of_the_coupled_press_may_be_fmi3(fmu_dir, tmp_path):
    """The finger, the muscle and the button all built as FMI 3.0 (with the C loop beside
    them): the coupled press is the shipped FMI 2.0 one with the finger's inputs held bit for
    bit, in C and in Python (FMI 3.0 has no input derivatives, so an FMI 3.0 finger's inputs
    are held over the step)."""
    from pyneuromech.build.all import build_all

    names = ["Finger", "HillMuscle", "TactileButton"]
    build_all(tmp_path, [f"NeuroMechanic.FMUs.{n}" for n in names], fmi_version="3.0", progress=lambda s: None)
    assert all(describe(tmp_path / f"{n}.fmu").fmiVersion == "3.0" for n in names)
    assert (tmp_path / "pnm_master.so").is_file()
    n = 500
    t = np.arange(n) * 1e-3
    u_ag = np.where((t >= 0.05) & (t < 0.3), 0.4, 0.0)
    outs = {}
    for key, d, native in (("2.0", fmu_dir, True), ("3.0 C", tmp_path, True), ("3.0 Python", tmp_path, False)):
        sim = CoupledPress(d / "Finger.fmu", d / "HillMuscle.fmu", d / "TactileButton.fmu", native=native)
        try:
            assert all(isinstance(s, Slave3) for s in sim._slaves) == key.startswith("3.0")
            assert sim.interpolating is (key == "2.0")
            outs[key] = sim.run(0.0, u_ag, np.zeros(n), duration=0.5, h=1e-4, interpolate=False)
        finally:
            sim.close()
    assert outs["2.0"]["x_b"].max() > outs["2.0"]["x_make"]  # the tactile switch is pressed through its make
    for key in ("3.0 C", "3.0 Python"):
        for name in SIGNALS:
            np.testing.assert_array_equal(outs[key][name], outs["2.0"][name], err_msg=f"{key}: {name}")


def test_build_fmus_cli_writes_an_fmi3_set_only_beside_the_projects(fmu_dir, tmp_path):
    r = _cli(fmu_dir, tmp_path, "build-fmus", "--fmi-version", "3.0")  # would replace the set every command uses
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    (line,) = r.stderr.splitlines()
    assert line.startswith("pyneuromech: error: --fmi-version 3.0") and "--out DIR" in line
    r = _cli(fmu_dir, tmp_path, "build-fmus", "--fmi-version", "3.0", "--out", tmp_path / "v3", "--only",
             "NeuroMechanic.FMUs.Finger")
    assert r.returncode == 0, r.stderr
    assert describe(tmp_path / "v3" / "Finger.fmu").fmiVersion == "3.0"
