"""Every FMU the project builds (models.FMU_MODELS), as fmpy and an FMI 2.0 importer see it.

- fmpy.validate_fmu reports no problem;
- fmpy.simulate_fmu runs it as co-simulation under a deterministic input and gives finite
  values of every output up to the stop time;
- an FMU-state round trip (fmi2GetFMUstate / fmi2SetFMUstate, and fmi2SerializeFMUstate /
  fmi2DeSerializeFMUstate into a second instance) reproduces a trajectory bit for bit, with a
  communication step on the internal RK4 grid and with one off it;
- each FMU reproduces its committed reference result fmus/reference/<Identifier>.csv
  (fmpy's band check, and within 1 % of each signal's range). After an intended physics
  change, regenerate the references: ``python -m pyneuromech.build.reference --write``
  (fmus/README.md, "Reference results").
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description, simulate_fmu
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.validation import validate_fmu

from pyneuromech.build import reference as refmod
from pyneuromech.build.models import FMU_MODELS, identifier

IDENTIFIERS = [identifier(m) for m in FMU_MODELS]
#: largest deviation from the committed reference, as a fraction of each signal's range;
#: a 5-10 % change of any physical parameter moves some signal by 1-70 % of its range
REFERENCE_TOLERANCE = 1e-2
REFERENCE_MAX_BYTES = 100_000


def scenario_input(fmu, stop_time=refmod.REFERENCE_STOP_TIME):
    """The deterministic input of the FMU's reference scenario (reference.SCENARIOS)."""
    sc = refmod.SCENARIOS[fmu.stem]
    return refmod.deterministic_input(fmu, stop_time, amplitudes=sc.get("amplitudes"),
                                      offsets=sc.get("offsets"), signals=sc.get("signals"))


class Instance:
    """One FMU2Slave with its own callbacks (kept alive on the object)."""

    def __init__(self, fmu, tmp_path, name):
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        unzip = extract(str(fmu), unzipdir=str(tmp_path / f"{fmu.stem}_{name}"))
        self.messages = []

        def log(env, inst, status, category, message):  # noqa: ARG001
            self.messages.append((status, message.decode(errors="replace")))

        self._cb = fmi2CallbackFunctions()
        self._log = fmi2CallbackLoggerTYPE(log)
        self._alloc = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._free = fmi2CallbackFreeMemoryTYPE(free)
        self._cb.logger, self._cb.allocateMemory, self._cb.freeMemory = self._log, self._alloc, self._free
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._cb)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.inputs = [v for v in self.md.modelVariables if v.causality == "input"]
        # every Real the importer can read: outputs, states, derivatives, locals, parameters
        self.observed = [v.valueReference for v in self.md.modelVariables
                         if v.type == "Real" and v.causality != "independent"]

    def run(self, sig, t0, n, h):
        """n steps of h from t0 (t from the step counter), inputs interpolated from sig."""
        rows = []
        for k in range(n):
            t = t0 + k * h
            if self.inputs:
                self.fmu.setReal([v.valueReference for v in self.inputs],
                                 [float(np.interp(t, sig["time"], sig[v.name])) for v in self.inputs])
            self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            rows.append(self.fmu.getReal(self.observed))
        return np.array(rows)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        self.fmu.freeLibrary()


def test_every_fmu_has_a_reference_scenario():
    assert set(IDENTIFIERS) == set(refmod.SCENARIOS)


@pytest.mark.parametrize("ident", IDENTIFIERS)
def test_validate_fmu(fmu_dir, ident):
    fmu = fmu_dir / f"{ident}.fmu"
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu))
    assert md.fmiVersion == "2.0" and md.coSimulation is not None
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate


@pytest.mark.parametrize("ident", IDENTIFIERS)
def test_simulate_fmu_cosimulation(fmu_dir, ident):
    fmu = fmu_dir / f"{ident}.fmu"
    stop = 0.3
    sig = scenario_input(fmu, stop)
    res = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=stop, output_interval=1e-3, input=sig)
    md = read_model_description(str(fmu))
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs and set(outputs) <= set(res.dtype.names)
    assert res["time"][-1] == pytest.approx(stop)
    assert len(res) == 301
    for name in outputs:
        assert np.all(np.isfinite(res[name])), name
    # the scenario moves the FMU: some output changes
    assert max(float(np.ptp(res[name])) for name in outputs) > 0


@pytest.mark.parametrize("h", [1e-3, 3.3e-4], ids=["on-grid", "off-grid"])
@pytest.mark.parametrize("ident", IDENTIFIERS)
def test_fmu_state_round_trip_is_bit_exact(fmu_dir, tmp_path, ident, h):
    """Run to t1, save the state, run to t2 recording every Real, restore, re-run: identical.
    Then serialize the saved state, deserialize it into a second instance and run it again."""
    fmu = fmu_dir / f"{ident}.fmu"
    sig = scenario_input(fmu)
    n1, n2 = 120, 240  # t1 = n1 h, t2 = t1 + n2 h (0.12 / 0.36 s at h = 1 ms)
    a = Instance(fmu, tmp_path, "a")
    b = None
    try:
        a.run(sig, 0.0, n1, h)
        t1 = n1 * h
        state = a.fmu.getFMUstate()
        first = a.run(sig, t1, n2, h)
        assert np.all(np.isfinite(first))
        assert np.ptp(first, axis=0).max() > 0  # the trajectory is not trivially constant
        a.fmu.setFMUstate(state)
        second = a.run(sig, t1, n2, h)
        assert np.array_equal(first, second)

        blob = a.fmu.serializeFMUstate(state)
        a.fmu.freeFMUstate(state)
        b = Instance(fmu, tmp_path, "b")
        b.run(sig, 0.0, 7, h)  # put the second instance somewhere else first
        state_b = b.fmu.deSerializeFMUstate(blob)
        b.fmu.setFMUstate(state_b)
        b.fmu.freeFMUstate(state_b)
        third = b.run(sig, t1, n2, h)
        assert np.array_equal(first, third)
        assert not [m for s, m in a.messages + b.messages if s >= 3]
    finally:
        a.close()
        if b is not None:
            b.close()


@pytest.mark.parametrize("ident", IDENTIFIERS)
def test_reference_result(fmu_dir, ident):
    """The freshly built FMU reproduces fmus/reference/<ident>.csv (regenerate with
    ``python -m pyneuromech.build.reference --write`` after an intended physics change)."""
    fmu = fmu_dir / f"{ident}.fmu"
    ref = refmod.reference_path(ident)
    assert ref.is_file(), f"no reference {ref}; run 'python -m pyneuromech.build.reference --write'"
    for p in (ref, refmod.input_path(ref), refmod.params_path(ref)):
        if p.exists():
            assert p.stat().st_size < REFERENCE_MAX_BYTES, p
    assert refmod.check_against_reference(fmu, ref) == []
    dev = refmod.deviations(fmu, ref)
    md = read_model_description(str(fmu))
    assert set(dev) == {v.name for v in md.modelVariables if v.causality == "output"}
    worst = max(dev, key=dev.get)
    assert dev[worst] <= REFERENCE_TOLERANCE, (
        f"{ident}: {worst} deviates by {dev[worst]:.3g} of its range from {ref.name}; if the physics "
        f"change is intended, run 'python -m pyneuromech.build.reference --write'")


def test_reference_check_detects_a_physics_change(fmu_dir, tmp_path):
    """A reference written with a 10 % weaker agonist does not pass for the shipped FMU."""
    fmu = fmu_dir / "LinearPress.fmu"
    sc = refmod.SCENARIOS["LinearPress"]
    ref = refmod.write_reference(fmu, tmp_path / "LinearPress.csv", stop_time=refmod.REFERENCE_STOP_TIME,
                                 output_interval=refmod.REFERENCE_OUTPUT_INTERVAL, start_values={"agonist.k_max": 90.0},
                                 **sc)
    settings = refmod.params_path(ref)
    data = json.loads(settings.read_text())
    assert data["start_values"] == {"agonist.k_max": 90.0}
    data["start_values"] = {}  # check it against the FMU with its default k_max = 100 N/m
    settings.write_text(json.dumps(data))
    assert refmod.check_against_reference(fmu, ref)
    assert max(refmod.deviations(fmu, ref).values()) > 10 * REFERENCE_TOLERANCE


def test_reference_cli_writes_and_checks(fmu_dir, tmp_path, capsys):
    out = tmp_path / "refs"
    assert refmod.main(["--write", "--out", str(out), "--fmu-dir", str(fmu_dir), "Finger", "HillMuscle"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(
        f"{i}{suffix}" for i in ("Finger", "HillMuscle") for suffix in (".csv", ".input.csv", ".start.json"))
    assert refmod.main(["--check", "--out", str(out), "--fmu-dir", str(fmu_dir), "Finger", "HillMuscle"]) == 0
    assert "Finger: OK" in capsys.readouterr().out
    # a reference of another FMU fails the check, with exit status 1
    for suffix in (".csv", ".input.csv", ".start.json"):
        (out / f"Finger{suffix}").write_bytes((out / f"HillMuscle{suffix}").read_bytes())
    assert refmod.main(["--check", "--out", str(out), "--fmu-dir", str(fmu_dir), "Finger"]) == 1
    assert "problem" in capsys.readouterr().out


def test_deterministic_input_offsets_and_signals(fmu_dir):
    fmu = fmu_dir / "HillMuscle.fmu"
    sig = scenario_input(fmu, 0.5)
    assert sig["l"][0] == pytest.approx(0.3) and sig["l"].min() == pytest.approx(0.27)
    # ldot is the derivative of l
    assert np.allclose(np.gradient(sig["l"], sig["time"])[1:-1], sig["ldot"][1:-1], atol=2e-4)
    assert sig["u"].max() == pytest.approx(1.0)
    mid = refmod.deterministic_input(fmu_dir / "MidAirButton.fmu", 0.5, amplitudes={"s_finger": -0.04},
                                     offsets={"s_finger": 0.03})
    assert mid["s_finger"][0] == pytest.approx(0.03) and mid["s_finger"].min() == pytest.approx(-0.01)
    assert math.isclose(mid["f_contact"].max(), 1.0)  # default amplitude 1 from the start value 0


#: The runnable Examples: (shipped press FMU, start height, command μ, τ, σ, stop time)
RUNNABLE = {"PressLinearSwitch": ("LinearPress", 0.0, (0.1, 0.35, 0.12), 0.6),
            "PressTactileSwitch": ("TactilePress", 0.0, (0.1, 0.35, 0.12), 0.6),
            "PressTouchSurface": ("TouchPress", 0.03, (0.1, 0.7, 0.2), 0.8),
            "PressMidAir": ("MidAirPress", 0.03, (0.1, 0.7, 0.2), 0.8)}


@pytest.mark.parametrize("example", list(RUNNABLE))
def test_the_runnable_examples_press_as_the_orchestrator_drives_the_shipped_presses(fmu_dir, tmp_path, example):
    """Examples.Press* (a press system driven by Sources.RectangularCommand, with its
    experiment annotation) built by `pyneuromech build-model` and simulated by fmpy over its
    DefaultExperiment gives the press the orchestrator's FusedPress gives the shipped press
    FMU for the same noise-free pulse sampled at the communication points. The one
    difference: inside the FMU the pulse's edges are met at the RK4 stages of the 0.1 ms
    internal step, outside at the communication points, so the presses may differ by a shift
    of the edges within one internal step: finger and cap positions by less than the finger's
    peak speed times 0.1 ms, the make within 0.1 ms. Measured: linear 6.0 um (bound 29 um),
    tactile 4.7 (28), touch 52.5 (64), mid-air 51.0 (62); touch's and mid-air's is the end
    edge, where 0.1 + 0.2 > 0.3 in floating point puts the sample at 0.3 s inside the sampled
    pulse, which the FMU's stages after 0.3 s do not see: 0.83 of a step at 0.64 m/s."""
    from pyneuromech.build.all import build_model
    from pyneuromech.cosim import FusedPress
    from pyneuromech.neural import pulse

    shipped, s_start, (mu, tau, sigma), stop = RUNNABLE[example]
    path = build_model([], f"NeuroMechanic.Examples.{example}", tmp_path, progress=lambda m: None)
    de = read_model_description(str(path)).defaultExperiment
    assert (float(de.stopTime), float(de.stepSize)) == (stop, 1e-4)
    names = ["press.s_finger", "press.s_cap", "press.x_b", "press.fc_ag", "command.u"]
    h = float(de.stepSize)
    ex = simulate_fmu(str(path), output=names, output_interval=h)  # start, stop and step from its experiment
    t = np.arange(int(round(stop / h)) + 1) * h
    assert np.array_equal(ex["time"], t)
    u = pulse(t, mu, tau, sigma)
    assert np.array_equal(ex["command.u"], u)  # the block's pulse is the orchestrator's, sample for sample
    press = FusedPress(fmu_dir / f"{shipped}.fmu")
    try:
        ref = press.run(s_start, u, np.zeros_like(u), duration=stop, dt_neural=h, h=h)
    finally:
        press.close()
    shift = np.max(np.abs(ref["v_finger"])) * 1e-4  # m: the finger's travel in one internal step
    for name in ("s_finger", "s_cap"):
        assert np.max(np.abs(ex[f"press.{name}"] - ref[name])) < shift, name
    assert np.max(ref["x_b"]) > ref["x_make"]  # a real press: the button makes
    make = [t[np.argmax(x >= ref["x_make"])] for x in (ex["press.x_b"], ref["x_b"])]
    assert abs(make[0] - make[1]) <= 1e-4 + 1e-12
    assert np.max(ex["press.fc_ag"]) == pytest.approx(np.max(ref["fc_ag"]), rel=1e-3)
