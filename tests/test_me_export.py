"""This project's FMUs exported for Model Exchange (`build_fmu(..., fmi_type="me" | "me_cs")`,
`build-button/build-press/build-fmus --fmi-type`), as FMI 2.0 and as FMI 3.0: the runtime's
entry points for an importer that integrates the model itself.

Two paths to each answer: integrated by the master's RK4 (fmi.SlaveME, fmi.SlaveME3) a Model Exchange build
presses bit for bit as the co-simulation build does (the same model functions, the same RK4
arithmetic, the same step); integrated by fmpy's CVode (an independent, variable-step solver)
it follows the co-simulation build within the RK4's error."""
from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from pyneuromech.cosim import SIGNALS, CoupledPress, FusedPress
from pyneuromech.fmi import FMUError, Slave, Slave3, SlaveME, SlaveME3

ROOT = Path(__file__).resolve().parents[1]
MODELS = ["NeuroMechanic.FMUs.Finger", "NeuroMechanic.FMUs.HillMuscle", "NeuroMechanic.FMUs.LinearButton",
          "NeuroMechanic.FMUs.TouchButton", "NeuroMechanic.Examples.TactilePress"]


VERSIONS = pytest.mark.parametrize("version", ["2.0", "3.0"], ids=["fmi2", "fmi3"])
#: the Slave class that runs a co-simulation FMU and a Model Exchange-only one, per FMI version
CS_CLASS = {"2.0": Slave, "3.0": Slave3}
ME_CLASS = {"2.0": SlaveME, "3.0": SlaveME3}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """{(fmi_version, fmi_type): folder} of the finger, muscle, two buttons and a press model
    built each way, with the master's loop beside them (as build-fmus --out writes a set)."""
    from pyneuromech.build.all import build_all

    d = tmp_path_factory.mktemp("me_export")
    return {(v, t): build_all(d / f"{v}_{t}", MODELS, fmi_version=v, fmi_type=t, progress=lambda s: None)[0].parent
            for v in ("2.0", "3.0") for t in ("me", "me_cs")}


def _u(n=600):
    t = np.arange(n) * 1e-3
    return np.where((t >= 0.05) & (t < 0.3), 0.5, 0.0)


def _coupled(folder, button, native=None, h=1e-4, env=None, interpolate=True):
    sim = CoupledPress(folder / "Finger.fmu", folder / "HillMuscle.fmu", button, native=native)
    try:
        kinds = {type(s) for s in (sim.finger, sim.agonist, sim.button)}
        # a Model Exchange finger's inputs are interpolated by the master's RK4 (pnm_me_set_input_derivatives)
        assert sim.interpolating
        return sim.run(0.0, _u(), np.zeros(600), duration=0.6, h=h, interpolate=interpolate), kinds
    finally:
        sim.close()


@VERSIONS
@pytest.mark.parametrize("fmi_type", ["me", "me_cs"])
def test_the_exports_pass_fmpy_validation_and_declare_their_interfaces(exported, fmi_type, version):
    platform = {"2.0": "linux64", "3.0": "x86_64-linux"}[version]
    for fmu in sorted(exported[version, fmi_type].glob("*.fmu")):
        assert validate_fmu(str(fmu)) == [], fmu.name
        md = read_model_description(str(fmu))
        assert md.fmiVersion == version
        assert md.modelExchange is not None and (md.coSimulation is not None) == (fmi_type == "me_cs")
        assert md.numberOfEventIndicators == 0 and md.numberOfContinuousStates > 0
        with zipfile.ZipFile(fmu) as z:
            assert f"binaries/{platform}/{md.modelExchange.modelIdentifier}.so" in z.namelist()


@VERSIONS
@pytest.mark.parametrize("button", ["LinearButton", "TouchButton"])
def test_a_model_exchange_set_presses_bit_for_bit_as_the_shipped_set(exported, fmu_dir, button, monkeypatch, version):
    """Every FMU of the coupled press (finger, both muscles, button) built for Model Exchange
    only, as FMI 2.0 or as FMI 3.0, and integrated by the master: the press is the shipped FMI
    2.0 co-simulation set's, every signal bit for bit, in the C loop and the Python loop, at
    0.1 ms and at 0.5 ms (five RK4 sub-steps per step), with the finger's inputs interpolated
    (the runtime's fmi2SetRealInputDerivatives there, the adapters' RK4 here) and held."""
    me = exported[version, "me"]
    monkeypatch.setenv("PYNEUROMECH_FMU_DIR", str(me))  # SlaveME's pnm_master.so: the set's own
    for h, ip in ((1e-4, True), (5e-4, True), (1e-4, False)):
        ref, kinds = _coupled(fmu_dir, fmu_dir / f"{button}.fmu", h=h, interpolate=ip)
        assert kinds == {Slave}
        for native in (None, False):
            out, kinds = _coupled(me, me / f"{button}.fmu", native=native, h=h, interpolate=ip)
            assert kinds == {ME_CLASS[version]}
            for name in SIGNALS:
                np.testing.assert_array_equal(out[name], ref[name],
                                              err_msg=f"{button} {name} h={h} native={native} interpolate={ip}")
    assert ref["x_b"].max() > 0  # the press reached the button: the comparison is not of a rest


@VERSIONS
def test_a_model_exchange_press_model_runs_the_fused_path_bit_for_bit(exported, fmu_dir, version):
    """A whole press model built for Model Exchange (build-press --fmi-type me, FMI 2.0 or 3.0)
    on the fused path, 1 ms steps of ten RK4 sub-steps: the shipped TactilePress's press, bit
    for bit."""
    outs = []
    for f in (fmu_dir / "TactilePress.fmu", exported[version, "me"] / "TactilePress.fmu"):
        p = FusedPress(f)
        try:
            assert type(p.slave) is (Slave if f.parent == fmu_dir else ME_CLASS[version])
            outs.append(p.run(0.0, _u(1000), np.zeros(1000), duration=1.0))
        finally:
            p.close()
    for name in SIGNALS:
        np.testing.assert_array_equal(outs[1][name], outs[0][name], err_msg=name)
    assert outs[0]["x_b"].max() > outs[0]["x_make"]


@VERSIONS
def test_an_independent_solver_agrees_with_the_co_simulation_build(exported, fmu_dir, version):
    """fmpy's CVode (variable step, rtol 1e-10) on the Model Exchange LinearButton against the
    shipped co-simulation build's RK4, under the same force (0 N, then 0.6 N from 20 ms: the
    switch's spring and damping over millimetres of travel): within 1e-6 m at the RK4's 0.1 ms
    (measured 4.7e-7 m, where the cap crosses the kinks of the FD table), and converging on
    CVode as the RK4 step shrinks: under 1e-9 m at 1 us (measured 2e-10 m)."""
    t = np.array([0.0, 0.02, 0.02, 0.3])
    inputs = np.array(list(zip(t, [0.0, 0.0, 0.6, 0.6])), dtype=[("time", float), ("f_contact", float)])
    kw = dict(stop_time=0.3, input=inputs, output=["s_cap"], output_interval=1e-3)
    me = simulate_fmu(str(exported[version, "me"] / "LinearButton.fmu"), fmi_type="ModelExchange",
                      relative_tolerance=1e-10,
                      **kw)
    err = {}
    for h_int in (1e-4, 1e-6):
        cs = simulate_fmu(str(fmu_dir / "LinearButton.fmu"), fmi_type="CoSimulation", step_size=1e-4,
                          start_values={"_internalStep": h_int}, **kw)
        common = np.intersect1d(np.round(me["time"], 9), np.round(cs["time"], 9))
        a, b = np.interp(common, me["time"], me["s_cap"]), np.interp(common, cs["time"], cs["s_cap"])
        assert np.min(b) < -1e-3  # it travelled millimetres
        err[h_int] = float(np.max(np.abs(a - b)))
    assert err[1e-4] < 1e-6 and err[1e-6] < 1e-9 and err[1e-6] < err[1e-4] / 100, err


@VERSIONS
def test_the_me_cs_build_runs_either_way_alike(exported, version):
    """One binary with both interfaces: the master picks its co-simulation solver; the same
    FMU integrated as Model Exchange (SlaveME, SlaveME3) gives the same outputs bit for bit."""
    f = exported[version, "me_cs"] / "LinearButton.fmu"
    cs_class, me_class = CS_CLASS[version], ME_CLASS[version]
    rows = {}
    for cls in (cs_class, me_class):
        with cls(f, "b") as b:
            assert type(b) is cls
            b.start()
            pin, pout = b.port(["f_contact", "s_finger"]), b.port(["s_cap", "v_cap", "x_b"])
            out = []
            for k in range(2000):
                b.set(pin, (0.8 if k >= 100 else 0.0, 0.0))
                b.do_step(k * 1e-4, 1e-4)
                out.append(b.get(pout).copy())
            rows[cls] = np.array(out)
    with Slave(f, "x") as s:  # Slave(path) of a two-interface FMU: its co-simulation
        assert type(s) is cs_class
    np.testing.assert_array_equal(rows[me_class], rows[cs_class])
    assert rows[cs_class][:, 2].max() > 2e-3


def test_the_model_exchange_calling_sequence_is_checked(exported):
    """The runtime's checks in its Model Exchange mode: fmi2DoStep on an ME instance, a wrong
    number of states, a state that is not finite, fmi2SetContinuousStates outside
    continuous-time mode and an ME-only FMU instantiated for co-simulation each return
    fmi2Error with a message naming the problem."""
    from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.fmi1 import FMICallException
    from fmpy import extract

    f = exported["2.0", "me"] / "LinearButton.fmu"
    md = read_model_description(str(f))
    unzip = extract(str(f))
    messages = []
    logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: messages.append(msg.decode()))
    m = FMU2Model(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.modelExchange.modelIdentifier,
                  instanceName="m")
    cb = fmi2CallbackFunctions()
    from fmpy import calloc, free
    from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE
    cb.logger, cb.allocateMemory, cb.freeMemory = logger, fmi2CallbackAllocateMemoryTYPE(calloc), \
        fmi2CallbackFreeMemoryTYPE(free)
    m.instantiate(callbacks=cb)
    try:
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.exitInitializationMode()
        nx = md.numberOfContinuousStates
        x = (ctypes.c_double * nx)()
        with pytest.raises(FMICallException):  # in event mode: states are set in continuous-time mode
            m.fmi2SetContinuousStates(m.component, x, nx)
        assert "must not be called in phase \"event mode\"" in messages[-1]
        m.enterContinuousTimeMode()
        with pytest.raises(FMICallException):
            m.fmi2GetDerivatives(m.component, x, nx + 1)
        assert f"nx = {nx + 1}, but the model has {nx} continuous states" in messages[-1]
        bad = (ctypes.c_double * nx)(*([float("nan")] * nx))
        with pytest.raises(FMICallException):
            m.fmi2SetContinuousStates(m.component, bad, nx)
        assert "would be nan" in messages[-1]
        do_step = m.dll.fmi2DoStep  # exported (FMI 2.0 binds every function); fmpy's FMU2Model does not wrap it
        do_step.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        do_step.restype = ctypes.c_int
        assert do_step(m.component, 0.0, 1e-4, 1) == 3  # fmi2Error
        assert "instantiated for model exchange" in messages[-1]
    finally:
        m.terminate()
        m.freeInstance()
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.modelExchange.modelIdentifier,
                  instanceName="s")
    with pytest.raises(Exception):
        s.instantiate(callbacks=cb)
    assert "supports model exchange only" in messages[-1]


def test_the_fmi3_model_exchange_calling_sequence_is_checked(exported):
    """The same checks through the FMI 3.0 face (runtime/pnm_fmi3.c): states set in event mode,
    a wrong number of states, a state that is not finite, fmi3DoStep on an ME instance and an
    ME-only FMU instantiated for co-simulation each return fmi3Error with a message in FMI 3.0
    words; the counts fmi3GetNumberOf* give are the description's, and the event iteration
    settles at once with no time event (fmi3UpdateDiscreteStates' out-arguments)."""
    from fmpy import extract
    from fmpy.fmi3 import FMU3Model, FMU3Slave

    f = exported["3.0", "me"] / "LinearButton.fmu"
    md = read_model_description(str(f))
    unzip = extract(str(f))
    messages = []

    def log(env, status, category, message):
        messages.append(message.decode())

    m = FMU3Model(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.modelExchange.modelIdentifier,
                  instanceName="m")
    m.instantiate(logMessage=log)
    try:
        m.enterInitializationMode(startTime=0.0)
        m.exitInitializationMode()
        nx = md.numberOfContinuousStates
        assert m.getNumberOfContinuousStates() == nx and m.getNumberOfEventIndicators() == 0
        update, terminate, nominals, values, defined, nxt = m.updateDiscreteStates()
        assert not (update or terminate or nominals or values or defined)
        x = (ctypes.c_double * nx)()
        with pytest.raises(Exception):  # in event mode: states are set in continuous-time mode
            m.fmi3SetContinuousStates(m.component, x, nx)
        assert 'fmi3SetContinuousStates must not be called in phase "event mode"' in messages[-1]
        m.enterContinuousTimeMode()
        with pytest.raises(Exception):
            m.fmi3GetContinuousStateDerivatives(m.component, x, nx + 1)
        assert messages[-1].startswith("fmi3GetContinuousStateDerivatives: nx = ")
        bad = (ctypes.c_double * nx)(*([float("nan")] * nx))
        with pytest.raises(Exception):
            m.fmi3SetContinuousStates(m.component, bad, nx)
        assert "would be nan" in messages[-1]
        enter, term = m.completedIntegratorStep()
        assert not enter and not term
        do_step = m.dll.fmi3DoStep  # exported (FMI 3.0 requires every function); FMU3Model does not wrap it
        do_step.restype = ctypes.c_int
        flags = [ctypes.c_bool() for _ in range(3)]
        last = ctypes.c_double()
        assert do_step(ctypes.c_void_p(m.component), ctypes.c_double(0.0), ctypes.c_double(1e-4), ctypes.c_bool(True),
                       *map(ctypes.byref, flags), ctypes.byref(last)) == 3  # fmi3Error
        assert "fmi3DoStep" in messages[-1] and "instantiated for model exchange" in messages[-1]
    finally:
        m.terminate()
        m.freeInstance()
    s = FMU3Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.modelExchange.modelIdentifier,
                  instanceName="s")
    with pytest.raises(Exception):
        s.instantiate(logMessage=log)
    assert messages[-1] == "fmi3InstantiateCoSimulation: not supported by this FMU (model exchange only)."


def test_build_button_writes_a_model_exchange_fmu_that_check_button_presses(tmp_path, fmu_dir):
    """The CLI: build-button --fmi-type me builds the tests' Modelica button for Model Exchange
    and checks it with the exercise press (integrated by the master); build-fmus refuses a
    non-default type without --out."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYNEUROMECH_FMU_DIR=str(fmu_dir), PYNEUROMECH_NO_BUILD="1")

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "pyneuromech.cli", *map(str, args)], env=env, cwd=tmp_path,
                              capture_output=True, text=True, timeout=600)

    r = cli("build-button", ROOT / "tests" / "data" / "MyButtons.mo", "--class", "MyButtons.DomeButton",
            "--out", tmp_path, "--fmi-type", "me")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "(FMI 2.0 model exchange)" in r.stdout and "activates at" in r.stdout
    md = read_model_description(str(tmp_path / "DomeButton.fmu"))
    assert md.coSimulation is None and md.modelExchange is not None
    r = cli("build-button", ROOT / "tests" / "data" / "MyButtons.mo", "--class", "MyButtons.DomeButton",
            "--out", tmp_path / "v3", "--fmi-type", "me", "--fmi-version", "3.0")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "(FMI 3.0 model exchange)" in r.stdout and "activates at" in r.stdout
    md = read_model_description(str(tmp_path / "v3" / "DomeButton.fmu"))
    assert md.fmiVersion == "3.0" and md.coSimulation is None and md.modelExchange is not None
    r = cli("build-fmus", "--fmi-type", "me")
    assert r.returncode == 2 and "give --out DIR" in r.stderr and "Traceback" not in r.stderr


@VERSIONS
def test_a_model_exchange_finger_refuses_derivatives_it_cannot_interpolate(exported, monkeypatch, version):
    """The adapters interpolate a Model Exchange finger's inputs to first order only: asked for
    an order-2 derivative, or a derivative of a variable that is not an input, the press fails
    in one line naming the master's interpolation and the reason (for the order, the setting
    that holds the inputs instead), in the C loop and the Python loop alike; held, the same
    instance presses."""
    me = exported[version, "me"]
    monkeypatch.setenv("PYNEUROMECH_FMU_DIR", str(me))
    for change, words in ((lambda d: d._order.__setitem__(1, 2),
                           "a derivative of an order other than 1 was given (the master's RK4 interpolates inputs "
                           "linearly); give first derivatives only, or '--set interpolate_inputs=false'"),
                          (lambda d: d._vr.__setitem__(0, 0), "not one of its Real inputs")):
        messages = []
        for native in (None, False):
            sim = CoupledPress(me / "Finger.fmu", me / "HillMuscle.fmu", me / "LinearButton.fmu", native=native)
            try:
                change(sim._f_der)
                with pytest.raises(FMUError) as e:
                    sim.run(0.0, _u(), np.zeros(600), duration=0.6, h=1e-4)
                messages.append(str(e.value))
                r = sim.run(0.0, _u(), np.zeros(600), duration=0.6, h=1e-4, interpolate=False)
                assert np.ptp(r["s_finger"]) > 1e-3
            finally:
                sim.close()
        msg = messages[0]
        assert msg == messages[1] and "\n" not in msg, messages
        assert msg.startswith("finger (Finger.fmu): the master's input interpolation (f_drive, s_cap, v_cap)"), msg
        assert words in msg, msg


@VERSIONS
def test_a_model_exchange_finger_interpolates_as_the_runtime_on_any_call_order(exported, fmu_dir, monkeypatch,
                                                                                version):
    """The same calls to the shipped co-simulation finger and to its Model Exchange build, in an
    order the coupled loop never makes: all inputs with derivatives, a step; then one input set
    again (the others must be back at their set values, not at the extrapolation the step's
    outputs were computed from), the derivatives of that one ended, a step; then nothing set, a
    step (the derivatives persist, from the set values). Every output after every step is the
    same double on both."""
    me = exported[version, "me"]
    monkeypatch.setenv("PYNEUROMECH_FMU_DIR", str(me))
    rows = []
    for path in (fmu_dir / "Finger.fmu", me / "Finger.fmu"):
        sl = Slave(path, "finger")
        try:
            sl.start({"s_start": 0.0})
            pin, pout = sl.port(["f_drive", "s_cap", "v_cap"]), sl.port(["s_finger", "v_finger", "f_contact", "delta"])
            one = sl.port(["f_drive"])
            der = sl.derivative_port(["f_drive", "s_cap", "v_cap"], [1, 1, 1])
            set_der = sl.raw_set_input_derivatives()
            comp = sl.raw_calls().component

            def derivatives(values):
                for i, v in enumerate(values):
                    der._val[i] = v
                assert set_der(comp, der._vr, der._n, der._order, der._val) <= 1

            out = []
            sl.set(pin, (-2.0, 0.0, 0.0))
            derivatives((-40.0, -0.05, 0.3))
            sl.do_step(0.0, 0.01)
            out.append(sl.get(pout).copy())
            sl.set(one, (-2.5,))
            derivatives((0.0, -0.05, 0.3))
            sl.do_step(0.01, 0.01)
            out.append(sl.get(pout).copy())
            sl.do_step(0.02, 0.01)
            out.append(sl.get(pout).copy())
            rows.append(np.array(out))
        finally:
            sl.close()
    np.testing.assert_array_equal(rows[1], rows[0])
    assert np.ptp(rows[0][:, 0]) > 0  # the finger moved
