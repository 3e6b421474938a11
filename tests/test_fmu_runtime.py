"""The FMU generator and the generic FMI 2.0 co-simulation runtime, on hand-built ModelIRs.

Models (built directly in CasADi, independent of the Modelica front end):
- MSD: mass-spring-damper, force input, position/velocity outputs, a local, initial
  position/velocity from parameters (states initial="calculated").
- Filter: 2nd-order low-pass with constant start states (initial="exact") and an output
  with direct feedthrough of the input.
- NanModel: der(x) = -sqrt(x), x(0) = 1: x crosses 0 at t = 2 and the state becomes NaN.
"""
from __future__ import annotations

import math
import shutil
import subprocess
import time
import xml.etree.ElementTree as ET
import zipfile
from ctypes import byref, c_double

import casadi as ca
import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2LastSuccessfulTime)
from fmpy.validation import validate_fmu

from pyneuromech.build import fmu as fmu_mod
from pyneuromech.build.errors import BuildError
from pyneuromech.build.fmu import build_fmu, build_fmus
from pyneuromech.build.ir import ModelIR, Variable
from pyneuromech.build.reference import check_against_reference, write_reference

M, K, D, S0, V0 = 1.0, 100.0, 2.0, 0.1, 0.0


def msd_ir(identifier: str = "MSD") -> ModelIR:
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 5)
    m, k, d, s0, v0 = (p[i] for i in range(5))
    force = u[0] - k * x[0] - d * x[1]
    return ModelIR(
        name="Test.MassSpringDamper", identifier=identifier, description="mass-spring-damper",
        states=[Variable("mass.s", "position", "m"), Variable("mass.v", "velocity", "m/s")],
        inputs=[Variable("F", "external force", "N", 0.0)],
        outputs=[Variable("s", "position", "m"), Variable("v", "velocity", "m/s")],
        parameters=[Variable("m", "mass", "kg", M), Variable("k", "stiffness", "N/m", K),
                    Variable("d", "damping", "N.s/m", D), Variable("s0", "initial position", "m", S0),
                    Variable("v0", "initial velocity", "m/s", V0)],
        locals=[Variable("netForce", "net force", "N")],
        f_ode=ca.Function("f_ode", [x, u, p], [ca.vertcat(x[1], force / m)]),
        f_out=ca.Function("f_out", [x, u, p], [ca.vertcat(x[0], x[1], force)]),
        f_init=ca.Function("f_init", [p], [ca.vertcat(s0, v0)]),
    )


def filter_ir() -> ModelIR:
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 3)
    w, z, g = p[0], p[1], p[2]
    return ModelIR(
        name="Test.Filter", identifier="Filter", description="2nd-order low-pass filter",
        states=[Variable("lp.y", "filtered value", "1"), Variable("lp.dy", "its rate", "1/s")],
        inputs=[Variable("u", "raw value", "1", 0.0)],
        outputs=[Variable("y", "filtered", "1"), Variable("yPlusFeedthrough", "y + g*u", "1")],
        parameters=[Variable("w", "cut-off", "rad/s", 20.0), Variable("zeta", "damping ratio", "1", 0.7),
                    Variable("g", "feedthrough gain", "1", 0.5)],
        f_ode=ca.Function("f_ode", [x, u, p], [ca.vertcat(x[1], w * w * (u[0] - x[0]) - 2 * z * w * x[1])]),
        f_out=ca.Function("f_out", [x, u, p], [ca.vertcat(x[0], x[0] + g * u[0])]),
        f_init=ca.Function("f_init", [p], [ca.DM([0.25, 0.0])]),
    )


def nan_ir() -> ModelIR:
    x, u, p = ca.SX.sym("x", 1), ca.SX.sym("u", 0), ca.SX.sym("p", 1)
    return ModelIR(
        name="Test.NanModel", identifier="NanModel", description="der(x) = -sqrt(x): NaN after t = 2",
        states=[Variable("tank.x", "level", "m")], inputs=[], outputs=[Variable("level", "level", "m")],
        parameters=[Variable("x0", "initial level", "m", 1.0)],
        f_ode=ca.Function("f_ode", [x, u, p], [-ca.sqrt(x[0])]),
        f_out=ca.Function("f_out", [x, u, p], [x[0]]),
        f_init=ca.Function("f_init", [p], [p[0]]),
    )


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus")
    t0 = time.perf_counter()
    paths = build_fmus([msd_ir(), filter_ir(), nan_ir()], out)
    print(f"built 3 FMUs in {time.perf_counter() - t0:.2f} s")
    return dict(zip(["msd", "filter", "nan"], paths))


# ----------------------------------------------------------------------- helpers


class Slave:
    """An FMU2Slave with a capturing logger and preallocated helpers."""

    def __init__(self, fmu_path, tmp_path, logging_on=False):
        self.md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dir = extract(str(fmu_path), unzipdir=str(tmp_path / f"x_{fmu_path.stem}_{id(self)}"))
        self.messages: list[tuple[int, str, str]] = []

        def log(env, name, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(log)
        from fmpy import calloc, free
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="inst")
        self.fmu.instantiate(callbacks=self._cb, loggingOn=logging_on)

    def init(self, start=None):
        self.fmu.setupExperiment(startTime=0.0)
        for name, value in (start or {}).items():
            self.fmu.setReal([self.vr[name]], [value])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def status_of(self, call, *args):
        """Call an fmi2 function through the raw interface; return its status."""
        try:
            call(*args)
            return 0
        except FMICallException as e:
            return int(str(e).split("status ")[1].split(" ")[0])

    def errors(self):
        return [m for s, c, m in self.messages if s == 3]

    def close(self):
        self.fmu.freeInstance()
        self.fmu.freeLibrary()


def run(slave: Slave, t0: float, n: int, h: float, names, force=None):
    """n steps of size h from t0 (time from an integer counter); returns rows of names."""
    rows = []
    for i in range(n):
        t = t0 + i * h
        if force is not None:
            slave.fmu.setReal([slave.vr["F"]], [force(t)])
        slave.fmu.doStep(t, h)
        rows.append(slave.get(*names))
    return np.array(rows)


def msd_analytic(t, F=0.0, s0=S0, v0=V0, m=M, k=K, d=D):
    a = d / (2 * m)
    wd = math.sqrt(k / m - a * a)
    xp = F / k
    A = s0 - xp
    B = (v0 + a * A) / wd
    e = np.exp(-a * t)
    s = xp + e * (A * np.cos(wd * t) + B * np.sin(wd * t))
    v = e * ((-a * A + wd * B) * np.cos(wd * t) + (-a * B - wd * A) * np.sin(wd * t))
    return s, v


# ------------------------------------------------------------------------ tests


def test_validate_fmu_reports_no_problems(fmus):
    for path in fmus.values():
        assert validate_fmu(str(path)) == [], path


def test_model_description_structure(fmus):
    md = read_model_description(str(fmus["filter"]))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert not md.coSimulation.needsExecutionTool
    by_name = {v.name: v for v in md.modelVariables}
    # value reference = ModelVariables index - 1, time first
    assert [v.valueReference for v in md.modelVariables] == list(range(len(md.modelVariables)))
    assert md.modelVariables[0].name == "time" and md.modelVariables[0].causality == "independent"
    assert by_name["lp.y"].initial == "exact" and float(by_name["lp.y"].start) == 0.25
    assert by_name["der(lp.y)"].derivative is by_name["lp.y"]
    outs = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs}
    assert outs == {"y": ["lp.y"], "yPlusFeedthrough": ["lp.y", "u"]}
    ders = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.derivatives}
    assert ders == {"der(lp.y)": ["lp.dy"], "der(lp.dy)": ["lp.dy", "lp.y", "u"]}
    # MSD: states computed from parameters are initial="calculated" without start
    md2 = read_model_description(str(fmus["msd"]))
    s = {v.name: v for v in md2.modelVariables}["mass.s"]
    assert s.initial == "calculated" and s.start is None
    assert "mass.s" in {u.variable.name for u in md2.initialUnknowns}
    assert {u.name for u in md2.unitDefinitions} >= {"m", "m/s", "m/s2", "N", "kg", "N/m", "N.s/m", "s"}
    assert {c.name for c in md2.logCategories} >= {"logEvents", "logStatusError", "logStatusWarning", "logAll"}


def test_guid_is_deterministic(tmp_path, fmus):
    again = build_fmu(msd_ir(), tmp_path)
    assert read_model_description(str(again)).guid == read_model_description(str(fmus["msd"])).guid
    changed = msd_ir()
    changed.parameters[1].start = 123.0
    other = build_fmu(changed, tmp_path / "other")
    assert read_model_description(str(other)).guid != read_model_description(str(fmus["msd"])).guid


@pytest.mark.parametrize("F, s0, v0", [(0.0, S0, V0), (3.0, -0.05, 0.4)])
def test_msd_matches_closed_form(fmus, F, s0, v0):
    h = 1e-3
    inp = np.array([(0.0, F), (2.0, F)], dtype=[("time", float), ("F", float)])
    r = simulate_fmu(str(fmus["msd"]), fmi_type="CoSimulation", stop_time=2.0, output_interval=h, input=inp,
                     start_values={"s0": s0, "v0": v0})
    s, v = msd_analytic(r["time"], F=F, s0=s0, v0=v0)
    assert r["time"][-1] == pytest.approx(2.0)
    # RK4 at 1e-4 s with omega = 10 rad/s: global error ~ 1e-12
    assert np.max(np.abs(r["s"] - s)) < 1e-10
    assert np.max(np.abs(r["v"] - v)) < 1e-9


def test_variable_step_sizes_and_getters(fmus, tmp_path):
    sl = Slave(fmus["msd"], tmp_path)
    sl.init()
    t = 0.0
    for h in [1e-3, 0.00037, 0.25, 1e-4, 0.013]:  # on and off the internal grid
        sl.fmu.doStep(t, h)
        t += h
    s_an, v_an = msd_analytic(t)
    s, v, tt, acc, dv, p_k, F = sl.get("s", "v", "time", "netForce", "der(mass.v)", "k", "F")
    assert tt == pytest.approx(t, abs=1e-12)
    assert s == pytest.approx(s_an, abs=1e-9) and v == pytest.approx(v_an, abs=1e-8)
    assert acc == pytest.approx(-K * s - D * v) and dv == pytest.approx(acc / M)
    assert p_k == K and F == 0.0
    val = c_double()
    sl.fmu.fmi2GetRealStatus(sl.fmu.component, fmi2LastSuccessfulTime, byref(val))
    assert val.value == pytest.approx(t, abs=1e-12)
    sl.close()


def test_time_is_counted_not_accumulated(fmus, tmp_path):
    sl = Slave(fmus["filter"], tmp_path)
    sl.init()
    h, n = 1e-3, 5000
    for i in range(n):
        sl.fmu.doStep(i * h, h)
    assert sl.get("time")[0] == n * h  # exactly: 0 + 50000 * 1e-4
    sl.close()


def _trajectory(sl, t0, n, h):
    return run(sl, t0, n, h, ["s", "v", "netForce"], force=lambda t: math.sin(7 * t))


def test_fmu_state_round_trip_is_bit_exact(fmus, tmp_path):
    sl = Slave(fmus["msd"], tmp_path)
    sl.init({"k": 50.0})
    h = 1e-3
    _trajectory(sl, 0.0, 100, h)
    state = sl.fmu.getFMUstate()
    first = _trajectory(sl, 100 * h, 200, h)
    sl.fmu.setFMUstate(state)
    second = _trajectory(sl, 100 * h, 200, h)
    assert np.array_equal(first, second)
    # serialize / deserialize, into a fresh instance of the same FMU
    blob = sl.fmu.serializeFMUstate(state)
    sl.fmu.freeFMUstate(state)
    sl2 = Slave(fmus["msd"], tmp_path)
    sl2.init()
    state2 = sl2.fmu.deSerializeFMUstate(blob)
    sl2.fmu.setFMUstate(state2)
    third = _trajectory(sl2, 100 * h, 200, h)
    assert np.array_equal(first, third)
    assert sl2.get("k") == [50.0]
    sl2.fmu.freeFMUstate(state2)
    # a serialized state of another model is refused
    sl3 = Slave(fmus["filter"], tmp_path)
    with pytest.raises(FMICallException):
        sl3.fmu.deSerializeFMUstate(blob)
    assert any("size" in m or "different model" in m for m in sl3.errors())
    for s in (sl, sl2, sl3):
        s.close()


def test_reset_reproduces_first_run(fmus, tmp_path):
    sl = Slave(fmus["msd"], tmp_path)
    sl.init({"s0": 0.2})
    first = _trajectory(sl, 0.0, 300, 1e-3)
    sl.fmu.reset()
    sl.init({"s0": 0.2})
    second = _trajectory(sl, 0.0, 300, 1e-3)
    assert np.array_equal(first, second)
    sl.fmu.reset()  # parameters back to their defaults
    sl.init()
    assert sl.get("s0", "s") == [S0, S0]
    sl.close()


def test_calling_sequence_and_argument_errors(fmus, tmp_path):
    sl = Slave(fmus["msd"], tmp_path)
    c = sl.fmu.component
    f = sl.fmu
    vr = sl.vr
    # getReal before initialization mode: not allowed in "instantiated"
    assert sl.status_of(sl.get, "s") == 3
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    # doStep before exitInitializationMode
    assert sl.status_of(f.doStep, 0.0, 1e-3) == 3
    assert any("fmi2DoStep must not be called" in m for m in sl.errors())
    # outputs, derivatives and calculated states cannot be set
    for name in ("s", "der(mass.s)", "mass.s", "netForce", "time"):
        n_before = len(sl.errors())
        assert sl.status_of(f.setReal, [vr[name]], [1.0]) == 3, name
        assert len(sl.errors()) == n_before + 1 and name in sl.errors()[-1]
    # an unknown value reference
    assert sl.status_of(f.getReal, [10_000]) == 3
    assert "unknown value reference 10000" in sl.errors()[-1]
    # NULL arrays with nvr > 0
    assert sl.status_of(f.fmi2GetReal, c, None, 1, None) == 3
    assert "must not be NULL" in sl.errors()[-1]
    # in initialization mode the calculated state follows the parameters
    f.setReal([vr["s0"]], [0.3])
    assert sl.get("mass.s") == [0.3]
    f.exitInitializationMode()
    # fixed parameters cannot be changed after initialization
    assert sl.status_of(f.setReal, [vr["k"]], [1.0]) == 3
    assert "fixed parameter" in sl.errors()[-1] and '"k"' in sl.errors()[-1]
    assert sl.get("k") == [K]
    # inputs can; a step must start at the FMU's time
    f.setReal([vr["F"]], [1.0])
    assert sl.status_of(f.doStep, 0.5, 1e-3) == 3
    assert "does not match the FMU time" in sl.errors()[-1]
    assert sl.status_of(f.doStep, 0.0, -1e-3) == 3
    f.doStep(0.0, 1e-3)  # the rejected calls left the instance usable
    assert sl.status_of(f.exitInitializationMode) == 3
    assert sl.status_of(f.setDebugLogging, True, ["noSuchCategory"]) == 3
    assert "unknown log category" in sl.errors()[-1]
    f.terminate()
    assert sl.status_of(f.doStep, 1e-3, 1e-3) == 3
    assert sl.get("s")  # getters are allowed after terminate
    assert all(cat == "logStatusError" for s, cat, m in sl.messages if s == 3)
    sl.close()


def test_debug_logging_categories(fmus, tmp_path):
    sl = Slave(fmus["filter"], tmp_path, logging_on=False)
    sl.init()
    assert not [m for m in sl.messages if m[1] in ("logEvents", "logAll")]
    sl.fmu.setDebugLogging(True, ["logAll"])
    sl.fmu.doStep(0.0, 1e-3)
    assert any(c == "logAll" and "fmi2DoStep" in m for s, c, m in sl.messages)
    sl.fmu.setDebugLogging(False, ["logAll", "logStatusError"])
    n = len(sl.messages)
    assert sl.status_of(sl.fmu.setReal, [sl.vr["y"]], [0.0]) == 3
    assert len(sl.messages) == n  # errors silenced on request
    sl.fmu.setDebugLogging(True, [])  # all debug categories on
    sl.fmu.terminate()
    assert any(c == "logEvents" and "Terminated" in m for s, c, m in sl.messages)
    sl.close()


def test_guid_mismatch_refused(fmus, tmp_path):
    md = read_model_description(str(fmus["filter"]))
    d = extract(str(fmus["filter"]), unzipdir=str(tmp_path / "g"))
    fmu = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=d,
                    modelIdentifier=md.coSimulation.modelIdentifier)
    from fmpy import calloc, free

    said = []
    # its own callbacks: fmpy's default ones log through a process-wide proxy that an earlier
    # simulate_fmu(logger=...) may have left pointing at a freed callback
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: said.append((status, msg.decode())))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu.instantiate(callbacks=cb)
    assert said == [(3, "fmi2Instantiate: the GUID does not match the GUID of this binary.")]
    fmu.freeLibrary()


def test_nan_state_is_an_error(fmus, tmp_path):
    sl = Slave(fmus["nan"], tmp_path)
    sl.init()
    h = 0.01
    t = 0.0
    status = 0
    for i in range(400):
        t = i * h
        status = sl.status_of(sl.fmu.doStep, t, h)
        if status:
            break
    assert status == 3
    assert 1.9 < t < 2.1
    assert any('"tank.x"' in m and "nan" in m.lower() for m in sl.errors())
    # the instance stays in the error phase until reset
    assert sl.status_of(sl.fmu.doStep, t + h, h) == 3
    sl.fmu.reset()
    sl.init()
    sl.fmu.doStep(0.0, 1.0)
    assert sl.get("level")[0] == pytest.approx(0.25, abs=1e-12)  # x = (1 - t/2)^2
    sl.close()
    # simulate_fmu reports the failure instead of returning NaNs
    with pytest.raises(Exception):
        simulate_fmu(str(fmus["nan"]), fmi_type="CoSimulation", stop_time=3.0, output_interval=0.01)


def test_reference_result(fmus, tmp_path):
    ref = write_reference(fmus["msd"], tmp_path / "refs" / "MSD.csv", stop_time=0.5, amplitudes={"F": 5.0})
    assert check_against_reference(fmus["msd"], ref) == []
    # a different model does not pass
    text = ref.read_text().splitlines()
    header, rows = text[0], text[1:]
    cols = [c.strip('"') for c in header.split(",")]
    i = cols.index("s")
    bad = []
    for r in rows:
        vals = r.split(",")
        vals[i] = repr(float(vals[i]) * 1.5 + 0.01)
        bad.append(",".join(vals))
    ref.write_text("\n".join([header] + bad) + "\n")
    problems = check_against_reference(fmus["msd"], ref)
    assert problems and problems[0].startswith("s:")
    assert check_against_reference(fmus["msd"], tmp_path / "missing.csv")


def test_gcc_failure_raises_build_error(tmp_path, monkeypatch):
    monkeypatch.setattr(fmu_mod, "CFLAGS", fmu_mod.CFLAGS + ["-DPNM_ARR(n)=((n)+@)"])
    with pytest.raises(BuildError, match="gcc failed") as e:
        build_fmu(filter_ir(), tmp_path)
    assert "error" in str(e.value)


def test_bad_ir_raises_build_error(tmp_path):
    ir = msd_ir()
    ir.outputs.append(Variable("extra"))
    with pytest.raises(BuildError, match="f_out returns 3 values"):
        build_fmu(ir, tmp_path)
    ir = msd_ir()
    ir.parameters[0].start = None
    with pytest.raises(BuildError, match="no start"):
        build_fmu(ir, tmp_path)


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed")
def test_rebuild_from_sources_with_fmpy(fmus, tmp_path):
    from fmpy.build import build_platform_binary

    d = tmp_path / "unzipped"
    with zipfile.ZipFile(fmus["msd"]) as zf:
        zf.extractall(d)
    so = d / "binaries" / "linux64" / "MSD.so"
    so.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(d, build_dir=tmp_path / "build")
    assert so.is_file()
    r_new = simulate_fmu(str(d), fmi_type="CoSimulation", stop_time=0.5, output_interval=1e-3)
    r_old = simulate_fmu(str(fmus["msd"]), fmi_type="CoSimulation", stop_time=0.5, output_interval=1e-3)
    assert np.allclose(r_new["s"], r_old["s"], rtol=0, atol=1e-13)


def test_build_speed(tmp_path):
    irs = [msd_ir(f"MSD{i}") for i in range(4)]
    t0 = time.perf_counter()
    paths = build_fmus(irs, tmp_path, jobs=2)
    dt = time.perf_counter() - t0
    assert len(paths) == 4 and all(p.is_file() for p in paths)
    assert dt < 20, f"4 FMUs took {dt:.1f} s"


def test_xml_is_plain_fmi2(fmus):
    with zipfile.ZipFile(fmus["msd"]) as zf:
        names = set(zf.namelist())
        root = ET.fromstring(zf.read("modelDescription.xml"))
    assert {"modelDescription.xml", "binaries/linux64/MSD.so", "sources/pnm_fmi2.c",
            "sources/model_MSD.c", "sources/MSD_casadi.c"} <= names
    assert root.get("fmiVersion") == "2.0" and root.get("guid").startswith("{")
    assert [f.get("name") for f in root.iter("File")] == ["pnm_fmi2.c", "pnm_solver.c", "model_MSD.c", "MSD_casadi.c"]


@pytest.mark.skipif(shutil.which("nm") is None, reason="nm (binutils) is not installed")
def test_only_fmi2_symbols_are_exported(fmus, tmp_path):
    with zipfile.ZipFile(fmus["msd"]) as zf:
        zf.extract("binaries/linux64/MSD.so", tmp_path)
    out = subprocess.run(["nm", "-D", "--defined-only", str(tmp_path / "binaries/linux64/MSD.so")],
                         capture_output=True, text=True, check=True).stdout
    symbols = {line.split()[-1] for line in out.splitlines() if line.strip()}
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2GetFMUstate"} <= symbols
    assert all(s.startswith("fmi2") for s in symbols), sorted(s for s in symbols if not s.startswith("fmi2"))


def test_stateless_parameterless_model(tmp_path):
    """A pure feedthrough (no states, no parameters) builds, validates and runs."""
    x, u, p = ca.SX.sym("x", 0), ca.SX.sym("u", 1), ca.SX.sym("p", 0)
    ir = ModelIR(name="Test.Static", identifier="Static", description="f = 100 s", states=[],
                 inputs=[Variable("s", "position", "m", 0.0)], outputs=[Variable("f", "force", "N")], parameters=[],
                 f_ode=ca.Function("f_ode", [x, u, p], [ca.SX(0, 1)]),
                 f_out=ca.Function("f_out", [x, u, p], [100 * u]),
                 f_init=ca.Function("f_init", [p], [ca.SX(0, 1)]))
    path = build_fmu(ir, tmp_path)
    assert validate_fmu(str(path)) == []
    sl = Slave(path, tmp_path)
    sl.init()
    sl.fmu.setReal([sl.vr["s"]], [0.02])
    assert sl.get("f") == [pytest.approx(2.0)]  # direct feedthrough, recomputed on get
    sl.fmu.doStep(0.0, 0.1)
    assert sl.get("f", "time") == [pytest.approx(2.0), pytest.approx(0.1)]
    sl.close()


# ------------------------------------------------- input interpolation (canInterpolateInputs)


def msd_forced(t, coeffs, s0=0.0, v0=0.0, m=M, k=K, d=D):
    """The MSD's exact response to F(t) = sum_j coeffs[j] t^j (j <= 3): the polynomial
    particular solution plus the free response to what is left of the initial state."""
    c = list(coeffs) + [0.0] * (4 - len(coeffs))
    # m s'' + d s' + k s = F with s_p = sum_j a_j t^j, solved from the top coefficient down
    a = [0.0] * 4
    for j in (3, 2, 1, 0):
        rhs = c[j] - (d * (j + 1) * a[j + 1] if j < 3 else 0.0) - (m * (j + 2) * (j + 1) * a[j + 2] if j < 2 else 0.0)
        a[j] = rhs / k
    sp = sum(a[j] * t ** j for j in range(4))
    vp = sum(j * a[j] * t ** (j - 1) for j in range(1, 4))
    sh, vh = msd_analytic(t, 0.0, s0 - a[0], v0 - a[1], m, k, d)
    return sp + sh, vp + vh


@pytest.mark.parametrize("order", [1, 2, 3])
def test_input_derivatives_make_a_long_step_follow_a_polynomial_input(fmus, tmp_path, order):
    """fmi2SetRealInputDerivatives (FMI 2.0 CS section 4.2.1): given the input's value and its
    time derivatives at each communication point, a 20 ms step sees the input's Taylor
    polynomial at every RK4 stage, so the MSD follows the exact response to a polynomial force
    within RK4's error at the 0.1 ms internal step (measured 2e-15 m for a ramp); held over the
    step the same input is 1e-3 m off and more."""
    coeffs = {1: (0.0, 50.0), 2: (1.0, -20.0, 400.0), 3: (0.5, 10.0, -300.0, 3000.0)}[order]
    assert read_model_description(str(fmus["msd"])).coSimulation.canInterpolateInputs

    def deriv(t, q):  # the q-th derivative of the force at t
        return sum(math.perm(j, q) * c * t ** (j - q) for j, c in enumerate(coeffs) if j >= q)

    h, errs = 0.02, {}
    for use in (False, True):
        sl = Slave(fmus["msd"], tmp_path)
        sl.init({"s0": 0.0, "v0": 0.0})
        err = 0.0
        for i in range(25):
            t = i * h
            sl.fmu.setReal([sl.vr["F"]], [deriv(t, 0)])
            if use:
                sl.fmu.setRealInputDerivatives([sl.vr["F"]] * order, list(range(1, order + 1)),
                                               [deriv(t, q) for q in range(1, order + 1)])
            sl.fmu.doStep(t, h)
            s, v = sl.get("s", "v")
            es, ev = msd_forced(t + h, coeffs)
            err = max(err, abs(s - es))
        errs[use] = err
        sl.close()
    assert errs[True] < 1e-10 and errs[False] > 1e-4, errs


def test_input_derivatives_persist_until_set_and_are_part_of_the_fmu_state(fmus, tmp_path):
    """A derivative stays in force until it is set again (0 ends it) and the step's Taylor
    polynomial starts at each step's communication point from the input's set value; it is part
    of the FMU state (get / set state), and fmi2Reset clears it. Outputs with direct feedthrough
    are computed at the step's end from the interpolated input, then from the set value once
    the input is set."""
    sl = Slave(fmus["filter"], tmp_path)
    f, vr = sl.fmu, sl.vr
    sl.init()
    f.setReal([vr["u"]], [1.0])
    f.setRealInputDerivatives([vr["u"]], [1], [10.0])
    f.doStep(0.0, 0.01)
    y, yf = sl.get("y", "yPlusFeedthrough")
    assert yf == pytest.approx(y + 0.5 * (1.0 + 10.0 * 0.01), abs=1e-15)  # u(t + h) = 1.1
    f.setReal([vr["u"]], [1.0])
    assert sl.get("yPlusFeedthrough")[0] == pytest.approx(y + 0.5 * 1.0, abs=1e-15)
    state = f.getFMUstate()
    f.doStep(0.01, 0.01)  # the derivative still holds: u = 1 + 10 (t - 0.01)
    after = sl.get("y")
    f.setFMUstate(state)
    f.doStep(0.01, 0.01)
    assert sl.get("y") == after  # restored with the state, bit for bit
    f.setRealInputDerivatives([vr["u"]], [1], [0.0])
    f.setFMUstate(state)
    f.setRealInputDerivatives([vr["u"]], [1], [0.0])  # ended: the input is held at 1 again
    f.doStep(0.01, 0.01)
    held = sl.get("y")
    assert held != after
    # the same from a reset instance that never had a derivative
    f.reset()
    f.setupExperiment(startTime=0.0)
    f.enterInitializationMode()
    f.exitInitializationMode()
    f.setReal([vr["u"]], [1.0])
    f.doStep(0.0, 0.01)
    plain = Slave(fmus["filter"], tmp_path)
    plain.init()
    plain.fmu.setReal([vr["u"]], [1.0])
    plain.fmu.doStep(0.0, 0.01)
    assert sl.get("y", "lp.dy") == plain.get("y", "lp.dy")  # fmi2Reset cleared the derivative
    f.freeFMUstate(state)
    sl.close()
    plain.close()


def test_input_derivatives_are_refused_where_fmi_forbids_them(fmus, tmp_path):
    """Only inputs, orders 1-3, finite values, in initialization mode or between steps; a
    refused call names the variable and changes nothing."""
    sl = Slave(fmus["msd"], tmp_path)
    f, vr, c = sl.fmu, sl.vr, sl.fmu.component
    set_der = f.fmi2SetRealInputDerivatives
    from ctypes import c_int, c_uint

    def call(names, orders, values):
        n = len(names)
        return sl.status_of(set_der, c, (c_uint * n)(*[vr[x] for x in names]), n, (c_int * n)(*orders),
                            (c_double * n)(*values))

    assert call(["F"], [1], [1.0]) == 3 and "fmi2SetRealInputDerivatives must not be called" in sl.errors()[-1]
    sl.init({"s0": 0.0, "v0": 0.0})
    for names, orders, values, words in ((["s"], [1], [1.0], '"s" is not a Real input'),
                                         (["k"], [1], [1.0], '"k" is not a Real input'),
                                         (["F"], [0], [1.0], 'order 0 of "F" is not supported; this FMU takes orders 1 to 3'),
                                         (["F"], [4], [1.0], "order 4"),
                                         (["F", "F"], [1, 2], [1.0, math.nan], 'order-2 derivative of "F" is nan')):
        assert call(names, orders, values) == 3, words
        assert words in sl.errors()[-1], sl.errors()[-1]
    f.doStep(0.0, 0.01)
    s_held = sl.get("s")
    # nothing of the refused calls took effect: the step held F at its start value 0, as a fresh instance does
    ref = Slave(fmus["msd"], tmp_path)
    ref.init({"s0": 0.0, "v0": 0.0})
    ref.fmu.doStep(0.0, 0.01)
    assert s_held == ref.get("s")
    assert call(["F"], [1], [1.0]) == 0
    f.terminate()
    assert call(["F"], [1], [1.0]) == 3
    sl.close()
    ref.close()



def test_output_derivatives_are_the_models_own_rates(fmus, tmp_path):
    """fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder = 1): dy/dx der(x) + dy/du du of
    the model, from CasADi's forward derivative. The MSD's d(s)/dt is its velocity and d(v)/dt
    its acceleration (F - k s - d v) / m; the filter's direct-feedthrough output y + g u has the
    rate dy/dt + g du/dt, the input's derivative included when it is set (else the input is
    held: 0). A forward difference of the output over 1 us agrees to 1e-5 relative.
    Only outputs, only order 1, only between steps."""
    from ctypes import c_int, c_uint

    sl = Slave(fmus["msd"], tmp_path)
    f, vr = sl.fmu, sl.vr
    assert read_model_description(str(fmus["msd"])).coSimulation.maxOutputDerivativeOrder == 1
    sl.init({"s0": 0.1, "v0": -0.5})
    f.setReal([vr["F"]], [3.0])
    f.doStep(0.0, 0.05)
    s, v = sl.get("s", "v")
    ds, dv = f.getRealOutputDerivatives([vr["s"], vr["v"]], [1, 1])
    assert ds == pytest.approx(v, rel=1e-14) and dv == pytest.approx((3.0 - K * s - D * v) / M, rel=1e-12)

    def rate_by_difference(slave, name, t, u, du, eps=1e-6):
        """(y(t + eps) - y(t)) / eps, the instance put back where it was."""
        state = slave.fmu.getFMUstate()
        before = slave.get(name)[0]
        slave.fmu.setReal([slave.vr["u"]], [u])
        slave.fmu.setRealInputDerivatives([slave.vr["u"]], [1], [du])
        slave.fmu.doStep(t, eps)
        after = slave.get(name)[0]
        slave.fmu.setFMUstate(state)
        slave.fmu.freeFMUstate(state)
        return (after - before) / eps

    fl = Slave(fmus["filter"], tmp_path)
    fl.init()
    fl.fmu.setReal([fl.vr["u"]], [1.0])
    fl.fmu.doStep(0.0, 0.05)
    fl.fmu.setReal([fl.vr["u"]], [1.0])
    held = fl.fmu.getRealOutputDerivatives([fl.vr["y"], fl.vr["yPlusFeedthrough"]], [1, 1])
    assert held[1] == pytest.approx(held[0], rel=1e-14)  # u held: g du/dt = 0
    fl.fmu.setRealInputDerivatives([fl.vr["u"]], [1], [40.0])
    dy, dyf = fl.fmu.getRealOutputDerivatives([fl.vr["y"], fl.vr["yPlusFeedthrough"]], [1, 1])
    assert dy == pytest.approx(held[0], rel=1e-14) and dyf == pytest.approx(dy + 0.5 * 40.0, rel=1e-12)
    assert rate_by_difference(fl, "yPlusFeedthrough", 0.05, 1.0, 40.0) == pytest.approx(dyf, rel=1e-5)

    def status(names, orders):
        n = len(names)
        return sl.status_of(f.fmi2GetRealOutputDerivatives, f.component, (c_uint * n)(*[vr[x] for x in names]), n,
                            (c_int * n)(*orders), (c_double * n)())

    for names, orders, words in ((["F"], [1], '"F" is not a Real output'), (["netForce"], [1], '"netForce" is not a Real output'),
                                 (["s"], [2], 'order 2 of "s" is not provided (maxOutputDerivativeOrder=1)')):
        assert status(names, orders) == 3 and words in sl.errors()[-1], sl.errors()[-1]
    fresh = Slave(fmus["msd"], tmp_path)
    assert fresh.status_of(fresh.fmu.fmi2GetRealOutputDerivatives, fresh.fmu.component, (c_uint * 1)(vr["s"]), 1,
                           (c_int * 1)(1), (c_double * 1)()) == 3  # before initialization
    for x in (sl, fl, fresh):
        x.close()


def oscillator_ir(identifier: str = "Driven") -> ModelIR:
    """A model of time (ModelIR's four-argument form): der(x) = a cos(w t), x(0) = 0, so
    x(t) = a/w sin(w t); outputs x and the time-weighted t x (its rate x + t a cos(w t) has an
    explicit d/dt part)."""
    t, x, u, p = ca.SX.sym("t"), ca.SX.sym("x", 1), ca.SX.sym("u", 0), ca.SX.sym("p", 2)
    a, w = p[0], p[1]
    return ModelIR(
        name="Test.Driven", identifier=identifier, description="der(x) = a cos(w time)",
        states=[Variable("x", "integral of the drive", "m")], inputs=[],
        outputs=[Variable("y", "x", "m"), Variable("ty", "time times x", "m.s")],
        parameters=[Variable("a", "drive amplitude", "m/s", 2.0), Variable("w", "drive frequency", "rad/s", 7.0)],
        f_ode=ca.Function("f_ode", [t, x, u, p], [a * ca.cos(w * t)]),
        f_out=ca.Function("f_out", [t, x, u, p], [ca.vertcat(x[0], t * x[0])]),
        f_init=ca.Function("f_init", [p], [ca.DM([0.0])]),
        experiment={"startTime": 0.0, "stopTime": 2.0, "stepSize": 0.01},
    )


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_a_model_of_time_follows_its_drive_in_both_interfaces(tmp_path, fmi_version):
    """Equations that read time (a Modelica source: a command pulse, a tremor) see the time of
    each RK4 stage in co-simulation and fmi2SetTime's in model exchange; the output rates carry
    the explicit d/dt; the experiment annotation becomes the DefaultExperiment. Exact solution
    a/w sin(w t): RK4 at the 0.1 ms internal step is within 1e-12 of it over 2 s, whatever the
    communication step (a drive read at the communication point instead would be off by
    ~a h / 2 = 10 mm at h = 10 ms, and by 0.1 mm at h = 0.1 ms)."""
    path = build_fmu(oscillator_ir(), tmp_path, fmi_version=fmi_version, fmi_type="me_cs")
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    de = md.defaultExperiment
    assert (float(de.startTime), float(de.stopTime), float(de.stepSize)) == (0.0, 2.0, 0.01)
    # time is a known the outputs and derivatives depend on (FMI's independent variable)
    by_name = {v.name: v for v in md.modelVariables}
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md.outputs + md.derivatives}
    assert deps == {"y": ["x"], "ty": ["time", "x"], "der(x)": ["time"]}, deps
    assert by_name["time"].causality == "independent"
    for h in (0.01, 1e-4, 0.0137, 0.01234):  # on the 0.1 ms grid, and off it (h / n sub-steps)
        r = simulate_fmu(str(path), fmi_type="CoSimulation", step_size=h, output_interval=h, stop_time=2.0)
        exact = 2.0 / 7.0 * np.sin(7.0 * r["time"])
        assert np.max(np.abs(r["y"] - exact)) < 1e-12, h
        assert np.allclose(r["ty"], r["time"] * r["y"], rtol=0, atol=1e-15)
    me = simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10,
                      output_interval=0.01, stop_time=2.0)
    assert np.max(np.abs(me["y"] - 2.0 / 7.0 * np.sin(7.0 * me["time"]))) < 1e-6  # CVode at rtol 1e-10: 1e-8
    if fmi_version == "2.0":  # the model's derivative at a time the importer sets, and the output rate
        from fmpy.fmi2 import FMU2Model

        unzip = extract(str(path), unzipdir=str(tmp_path / "me"))
        m = FMU2Model(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.modelExchange.modelIdentifier,
                      instanceName="m")
        m.instantiate()
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.exitInitializationMode()
        m.enterContinuousTimeMode()
        dx = (c_double * 1)()
        for t in (0.0, 0.3, 1.1):
            m.setTime(t)
            m.getDerivatives(dx, 1)
            assert dx[0] == pytest.approx(2.0 * math.cos(7.0 * t), rel=1e-15, abs=1e-15)
        m.terminate()
        m.freeInstance()
        sl = Slave(path, tmp_path)
        sl.init()
        for i in range(30):
            sl.fmu.doStep(i * 0.01, 0.01)
        t, x = 0.3, sl.get("y")[0]
        dy, dty = sl.fmu.getRealOutputDerivatives([sl.vr["y"], sl.vr["ty"]], [1, 1])
        assert dy == pytest.approx(2.0 * math.cos(7.0 * t), rel=1e-12)
        assert dty == pytest.approx(x + t * 2.0 * math.cos(7.0 * t), rel=1e-12)
        sl.close()
