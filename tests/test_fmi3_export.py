"""FMI 3.0 co-simulation export (build_fmu(..., fmi_version="3.0"), runtime/pnm_fmi3.c).

The FMI 3.0 FMU of a ModelIR runs the FMI 2.0 runtime behind an FMI 3.0 face, so it must
give the FMI 2.0 FMU's numbers bit for bit; the toy buttons of tests/toy_fmus.py (a Real,
a Boolean and an Integer x_b) are built both ways once per module.
"""
from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import (FMU3Slave, fmi3Boolean, fmi3Float32, fmi3Float64, fmi3InstanceEnvironment,
                       fmi3IntermediateUpdateCallback, fmi3LogMessageCallback, fmi3ValueReference)
from fmpy.validation import validate_fmu
from toy_fmus import button_ir, contact_button_ir, counter_button_ir, msd_step_response

from pyneuromech.build.errors import BuildError
from pyneuromech.build.fmu import build_fmu, build_fmus, fmi_headers_dir

ERROR = 3
KEYS = ("button", "contact", "counter")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """{(key, "2.0" | "3.0"): path} of the three toy buttons in both FMI versions."""
    irs = [button_ir("ToyButton"), contact_button_ir("ContactButton"), counter_button_ir("CounterButton")]
    out = tmp_path_factory.mktemp("fmi3")
    fmus = {}
    for version in ("2.0", "3.0"):
        paths = build_fmus(irs, out / version.replace(".", ""), fmi_version=version)
        fmus.update({(k, version): p for k, p in zip(KEYS, paths)})
    return fmus


def press_signal(stop=0.3, n=301):
    """A finger force pressing the cap past its 2 mm make and letting go (N, down)."""
    t = np.linspace(0.0, stop, n)
    f = np.where(t < 0.15, 1.2 * np.sin(np.pi * t / 0.15) ** 2, 0.0)
    return np.array(list(zip(t, f, np.full_like(t, 0.01))),
                    dtype=[("time", float), ("f_contact", float), ("s_finger", float)])


class Slave3:
    """An FMU3Slave with a capturing logMessage callback."""

    def __init__(self, fmu, tmp_path, name="inst3", init=True, logging_on=False):
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dir = extract(str(fmu), unzipdir=str(tmp_path / f"x3_{fmu.stem}_{name}"))
        self.messages: list[tuple[int, str, str]] = []
        self.fmu = FMU3Slave(guid=self.md.instantiationToken, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(loggingOn=logging_on, logMessage=self._log)
        if init:
            self.init()

    def _log(self, env, status, category, message):  # noqa: ARG002
        self.messages.append((status, category.decode(), message.decode()))

    def init(self, start=None):
        self.fmu.enterInitializationMode(startTime=0.0)
        for name, value in (start or {}).items():
            self.fmu.setFloat64([self.vr[name]], [value])
        self.fmu.exitInitializationMode()

    def errors(self):
        return [m for s, c, m in self.messages if s >= ERROR]

    def close(self):
        self.fmu.freeInstance()
        self.fmu.freeLibrary()


class Slave2:
    """The FMI 2.0 build of the same model, driven the same way."""

    def __init__(self, fmu, tmp_path, name="inst2"):
        from fmpy import calloc, free

        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dir = extract(str(fmu), unzipdir=str(tmp_path / f"x2_{fmu.stem}_{name}"))
        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(lambda *a: None)
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._cb)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        self.fmu.freeLibrary()


REALS = ["s_cap", "v_cap", "cap.s", "cap.v", "der(cap.s)", "der(cap.v)"]


def run3(s: Slave3, sig, t0, n, h, typed=None):
    """n steps of h from t0 (t from the step counter); rows of the Reals (and x_b read with
    `typed`: "Boolean" or "Int32") after every step."""
    rows = []
    vrs = [s.vr[n_] for n_ in REALS]
    for k in range(n):
        t = t0 + k * h
        s.fmu.setFloat64([s.vr["f_contact"], s.vr["s_finger"]],
                         [float(np.interp(t, sig["time"], sig["f_contact"])), 0.01])
        event, terminate, early, last = s.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        assert (event, terminate, early) == (False, False, False)
        assert last == t0 + (k + 1) * h or abs(last - (t0 + (k + 1) * h)) < 1e-12
        row = list(s.fmu.getFloat64(vrs))
        if typed == "Boolean":
            row.append(float(s.fmu.getBoolean([s.vr["x_b"]])[0]))
        elif typed == "Int32":
            row.append(float(s.fmu.getInt32([s.vr["x_b"]])[0]))
        rows.append(row)
    return np.array(rows)


def run2(s: Slave2, sig, t0, n, h, typed=None):
    rows = []
    vrs = [s.vr[n_] for n_ in REALS]
    for k in range(n):
        t = t0 + k * h
        s.fmu.setReal([s.vr["f_contact"], s.vr["s_finger"]], [float(np.interp(t, sig["time"], sig["f_contact"])), 0.01])
        s.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        row = list(s.fmu.getReal(vrs))
        if typed == "Boolean":
            row.append(float(s.fmu.getBoolean([s.vr["x_b"]])[0]))
        elif typed == "Int32":
            row.append(float(s.fmu.getInteger([s.vr["x_b"]])[0]))
        rows.append(row)
    return np.array(rows)


# ---------------------------------------------------------------- (a) the FMU itself


def exported_symbols(so) -> set[str]:
    out = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in out.splitlines() if line.strip()}


@pytest.mark.parametrize("key", KEYS)
def test_fmi3_fmu_validates_and_exports_only_fmi3(built, tmp_path, key):
    fmu3, fmu2 = built[(key, "3.0")], built[(key, "2.0")]
    assert validate_fmu(str(fmu3)) == []
    md3, md2 = read_model_description(str(fmu3)), read_model_description(str(fmu2))
    assert md3.fmiVersion == "3.0" and md3.coSimulation is not None and md3.modelExchange is None
    cs = md3.coSimulation
    # (fmpy keeps the FMI 2.0 spelling ...FMUstate for FMI 3.0's canGetAndSetFMUState, canSerializeFMUState)
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and cs.canHandleVariableCommunicationStepSize
    assert not cs.hasEventMode and not cs.providesIntermediateUpdate
    # a token of its own: FMI 2.0 and 3.0 builds of one model are different binaries
    assert re.fullmatch(r"\{[0-9a-f-]{36}\}", md3.instantiationToken) and md3.instantiationToken != md2.guid

    # the same variables under the same value references, FMI 3.0 type names
    v2 = {v.name: v for v in md2.modelVariables}
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    assert [v.name for v in md3.modelVariables] == [v.name for v in md2.modelVariables]
    for v in md3.modelVariables:
        w = v2[v.name]
        assert (v.valueReference, v.type, v.causality, v.variability, v.start, v.unit) == (
            w.valueReference, types[w.type], w.causality, w.variability, w.start, w.unit), v.name
    assert md3.modelVariables[0].name == "time" and md3.modelVariables[0].causality == "independent"
    # derivative and dependencies name the states (by value reference in the XML)
    der = {v.name: v.derivative.name for v in md3.modelVariables if v.derivative is not None}
    assert der == {"der(cap.s)": "cap.s", "der(cap.v)": "cap.v"}
    deps = {u.variable.name: sorted(d.name for d in u.dependencies) for u in md3.outputs}
    assert deps == {"s_cap": ["cap.s"], "v_cap": ["cap.v"], "x_b": ["cap.s"]}
    xb = {v.name: v for v in md3.modelVariables}["x_b"]
    assert xb.type == {"button": "Float64", "contact": "Boolean", "counter": "Int32"}[key]
    assert xb.variability == ("continuous" if key == "button" else "discrete")

    with zipfile.ZipFile(fmu3) as z:
        names = set(z.namelist())
        build = z.read("sources/buildDescription.xml").decode()
    ident = md3.coSimulation.modelIdentifier
    so = f"binaries/x86_64-linux/{ident}.so"
    assert so in names and not any(n.startswith("binaries/linux64") for n in names)
    listed = re.findall(r'<SourceFile name="([^"]+)"', build)
    assert listed == ["pnm_fmi3.c", "pnm_solver.c", f"model_{ident}.c", f"{ident}_casadi.c"]
    assert {f"sources/{n}" for n in listed + ["pnm_fmi2.c", "pnm_runtime.h"]} <= names

    unzip = extract(str(fmu3), unzipdir=str(tmp_path / "x"))
    syms = exported_symbols(f"{unzip}/{so}")
    header = (fmi_headers_dir() / "fmi3Functions.h").read_text()
    api = set(re.findall(r"FMI3_Export\s+\w+TYPE\s+(fmi3\w+);", header))
    assert len(api) == 75 and syms == api  # every FMI 3.0 function, nothing else (no fmi2*, no pnm_*)
    lib = ctypes.CDLL(f"{unzip}/{so}")
    assert not hasattr(lib, "fmi2DoStep") and not hasattr(lib, "fmi2Instantiate")
    assert lib.fmi3DoStep is not None


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed")
def test_rebuild_from_build_description_with_fmpy(built, tmp_path):
    """fmpy compile builds from sources/buildDescription.xml (pnm_fmi3.c includes pnm_fmi2.c):
    the rebuilt binary exports no fmi2 function and gives the same numbers."""
    from fmpy.build import build_platform_binary

    d = tmp_path / "unzipped"
    with zipfile.ZipFile(built[("contact", "3.0")]) as zf:
        zf.extractall(d)
    so = d / "binaries" / "x86_64-linux" / "ContactButton.so"
    so.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(d, build_dir=tmp_path / "build")
    assert so.is_file()
    assert not [s for s in exported_symbols(so) if s.startswith("fmi2")]
    sig = press_signal()
    r_new = simulate_fmu(str(d), stop_time=0.3, output_interval=1e-3, input=sig)
    r_old = simulate_fmu(str(built[("contact", "3.0")]), stop_time=0.3, output_interval=1e-3, input=sig)
    assert np.allclose(r_new["s_cap"], r_old["s_cap"], rtol=0, atol=1e-13)
    assert np.array_equal(r_new["x_b"], r_old["x_b"]) and r_new["x_b"].any()


def test_fmi_version_is_checked(tmp_path):
    with pytest.raises(BuildError, match="fmi_version"):
        build_fmu(button_ir("Bad"), tmp_path, fmi_version="2")


# ------------------------------------------------------ (b) same numbers as FMI 2.0


@pytest.mark.parametrize("interval", [1e-3, 3.3e-4], ids=["on-grid", "off-grid"])
def test_simulate_fmu_fmi3_equals_fmi2_bit_for_bit(built, interval):
    sig = press_signal()
    for key in KEYS:
        r2 = simulate_fmu(str(built[(key, "2.0")]), stop_time=0.3, output_interval=interval, input=sig,
                          output=["s_cap", "v_cap", "x_b"])
        r3 = simulate_fmu(str(built[(key, "3.0")]), stop_time=0.3, output_interval=interval, input=sig,
                          output=["s_cap", "v_cap", "x_b"])
        assert r2.dtype == r3.dtype and len(r2) == len(r3)
        for name in r2.dtype.names:
            assert np.array_equal(r2[name], r3[name]), (key, name)
        # the press goes past the 2 mm make and the cap comes back up
        assert r3["s_cap"].min() < -2.2e-3 and abs(r3["s_cap"][-1]) < 2e-4
        if key == "contact":
            assert r3["x_b"].any() and not r3["x_b"][-1]
            assert np.array_equal(r3["x_b"], -r3["s_cap"] >= 2e-3)


def test_fmi3_step_response_is_the_mass_spring_damper(built):
    """A constant 1 N on the cap: the analytic step response (RK4 at 0.1 ms is far below 1e-9 m)."""
    sig = np.array([(0.0, 1.0, 0.01), (1.0, 1.0, 0.01)],
                   dtype=[("time", float), ("f_contact", float), ("s_finger", float)])
    r = simulate_fmu(str(built[("button", "3.0")]), stop_time=0.1, output_interval=1e-3, input=sig,
                     output=["s_cap", "v_cap"])
    s, v = msd_step_response(r["time"], 1.0)
    assert np.max(np.abs(r["s_cap"] - s)) < 1e-9 and np.max(np.abs(r["v_cap"] - v)) < 1e-7
    assert r["s_cap"].min() < -2.5e-3  # 1 N / 400 N/m = 2.5 mm, overshooting


# ------------------------------------------------------ (c) Boolean and Int32 outputs


@pytest.mark.parametrize("key,typed", [("contact", "Boolean"), ("counter", "Int32")])
def test_typed_outputs_agree_with_fmi2(built, tmp_path, key, typed):
    sig = press_signal()
    s3, s2 = Slave3(built[(key, "3.0")], tmp_path), Slave2(built[(key, "2.0")], tmp_path)
    try:
        a = run3(s3, sig, 0.0, 300, 1e-3, typed)
        b = run2(s2, sig, 0.0, 300, 1e-3, typed)
        assert np.array_equal(a, b)
        xb = a[:, -1]
        if typed == "Boolean":
            assert set(xb) == {0.0, 1.0}
            assert np.array_equal(xb == 1.0, -a[:, 0] >= 2e-3)
        else:  # the travel in whole 0.1 mm counts
            assert xb.max() >= 22 and xb.min() < 0  # pressed 2.2 mm and more; rebounds above rest
            assert np.array_equal(xb, np.floor(-a[:, 0] / 1e-4 + 1e-9))
        # a Boolean/Int32 variable is not a Float64
        with pytest.raises(FMICallException) as e:
            s3.fmu.getFloat64([s3.vr["x_b"]])
        assert e.value.status == ERROR
        assert any('fmi3GetFloat64: "x_b" is a' in m and f"use fmi3Get{typed}" in m for m in s3.errors()), \
            s3.errors()
        assert not any("fmi2" in m for _, _, m in s3.messages)
        # ... and a Float64 is neither
        with pytest.raises(FMICallException):
            (s3.fmu.getBoolean if typed == "Boolean" else s3.fmu.getInt32)([s3.vr["s_cap"]])
        assert "use fmi3GetFloat64" in s3.errors()[-1]
    finally:
        s3.close()
        s2.close()


def test_boolean_and_int32_parameters_reach_the_model(tmp_path):
    """fmi3SetBoolean / fmi3SetInt32 convert the 1-byte bools and the int32s element-wise: a
    Boolean parameter "stiff" doubles the spring, and the step response of 1 N follows it."""
    import casadi as ca
    from dataclasses import replace

    from pyneuromech.build.ir import Variable

    ir = button_ir("TypedParams")
    n0 = len(ir.parameters)
    ir = replace(ir, parameters=ir.parameters + [Variable("stiff", "twice the spring", "", 1.0, type="Boolean"),
                                                 Variable("other", "another flag", "", 0.0, type="Boolean"),
                                                 Variable("count", "a count", "", 7.0, type="Integer")])
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 2), ca.SX.sym("p", n0 + 3)
    dx = ir.f_ode(x, u, p[:n0])  # m, k first: the extra spring force is stiff * k * s / m
    ir = replace(ir, f_ode=ca.Function("f_ode", [x, u, p], [ca.vertcat(dx[0], dx[1] - p[n0] * p[1] * x[0] / p[0])]),
                 f_out=ca.Function("f_out", [x, u, p], [ir.f_out(x, u, p[:n0])]),
                 f_init=ca.Function("f_init", [p], [ca.DM([0.0, 0.0])]))
    fmu = build_fmu(ir, tmp_path, fmi_version="3.0")
    assert validate_fmu(str(fmu)) == []
    for stiff in (False, True):
        s = Slave3(fmu, tmp_path, name=f"stiff{stiff}", init=False)
        try:
            vb = [s.vr["stiff"], s.vr["other"]]
            s.fmu.setBoolean(vb, [stiff, not stiff])
            s.fmu.setInt32([s.vr["count"]], [-12])
            s.init()
            assert s.fmu.getBoolean(vb) == [stiff, not stiff]
            assert s.fmu.getBoolean(vb[::-1]) == [not stiff, stiff]
            assert s.fmu.getInt32([s.vr["count"]]) == [-12]
            rows = []
            for k in range(50):
                s.fmu.setFloat64([s.vr["f_contact"]], [1.0])
                s.fmu.doStep(currentCommunicationPoint=k * 1e-3, communicationStepSize=1e-3)
                rows.append(s.fmu.getFloat64([s.vr["s_cap"]])[0])
            t = np.arange(1, 51) * 1e-3
            expected, _ = msd_step_response(t, 1.0, k=800.0 if stiff else 400.0)
            assert np.max(np.abs(np.array(rows) - expected)) < 1e-9
            assert not s.errors()
        finally:
            s.close()


# --------------------------------------------------------- (d) calling sequence


def test_calling_sequence_and_unsupported_functions(built, tmp_path):
    s = Slave3(built[("button", "3.0")], tmp_path, init=False)
    try:
        with pytest.raises(FMICallException) as e:
            s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        assert e.value.status == ERROR
        assert s.errors()[-1] == 'fmi3DoStep must not be called in phase "instantiated".'
        with pytest.raises(FMICallException):
            s.fmu.exitInitializationMode()
        assert s.errors()[-1].startswith("fmi3ExitInitializationMode must not be called")

        s.init()
        with pytest.raises(FMICallException):
            s.fmu.enterInitializationMode(startTime=0.0)  # once only
        assert s.errors()[-1].startswith("fmi3EnterInitializationMode must not be called")

        n = len(s.messages)
        for call, name in [(lambda: s.fmu.getFloat32([s.vr["s_cap"]]), "fmi3GetFloat32"),
                           (lambda: s.fmu.setInt64([s.vr["k"]], [1]), "fmi3SetInt64"),
                           (lambda: s.fmu.getString([s.vr["s_cap"]]), "fmi3GetString"),
                           (s.fmu.enterEventMode, "fmi3EnterEventMode"),
                           (s.fmu.enterStepMode, "fmi3EnterStepMode"),
                           (s.fmu.updateDiscreteStates, "fmi3UpdateDiscreteStates"),
                           (s.fmu.enterConfigurationMode, "fmi3EnterConfigurationMode"),
                           # (the low-level call: fmpy 0.3.32's getNumberOfVariableDependencies passes a type to byref)
                           (lambda: s.fmu.fmi3GetNumberOfVariableDependencies(
                               s.fmu.component, s.vr["s_cap"], ctypes.byref(ctypes.c_size_t())),
                            "fmi3GetNumberOfVariableDependencies"),
                           (lambda: s.fmu.getDirectionalDerivative([s.vr["s_cap"]], [s.vr["f_contact"]], [1.0]),
                            "fmi3GetDirectionalDerivative")]:
            with pytest.raises(FMICallException) as e:
                call()
            assert e.value.status == ERROR, name
            assert s.errors()[-1].startswith(f"{name}: not supported by this FMU ("), s.errors()[-1]
        assert len(s.messages) == n + 9
        assert all(c == "logStatusError" for _, c, _ in s.messages[n:])

        # a getter/setter with no value references is a no-op
        f32 = s.fmu._functions["fmi3GetFloat32"]
        assert f32(s.fmu.component, (fmi3ValueReference * 1)(), 0, (fmi3Float32 * 1)(), 0) == 0

        # nValues must equal nValueReferences (all variables are scalars)
        vrs = (fmi3ValueReference * 2)(s.vr["s_cap"], s.vr["v_cap"])
        out = (fmi3Float64 * 2)()
        with pytest.raises(FMICallException):
            s.fmu.fmi3GetFloat64(s.fmu.component, vrs, 2, out, 1)
        assert s.errors()[-1] == ("fmi3GetFloat64: nValues = 1 for 2 value references (every variable of this FMU "
                                  "is a scalar).")
        with pytest.raises(FMICallException):
            s.fmu.fmi3SetBoolean(s.fmu.component, vrs, 2, (fmi3Boolean * 3)(), 3)
        with pytest.raises(FMICallException):
            s.fmu.setFloat64([s.vr["s_cap"]], [1.0])  # an output
        assert s.errors()[-1] == 'fmi3SetFloat64: "s_cap" is an output and cannot be set.'
        with pytest.raises(FMICallException):
            s.fmu.setFloat64([s.vr["k"]], [1.0])  # a fixed parameter after initialization
        assert "fixed parameter" in s.errors()[-1]

        # '%' reaches the FMI 3.0 logger as it is (the FMI 2.0 runtime escapes it as "%%")
        with pytest.raises(FMICallException):
            s.fmu.setDebugLogging(True, ["100% of the log"])
        assert s.errors()[-1] == ('fmi3SetDebugLogging: unknown log category "100% of the log" (known: logEvents, '
                                  'logStatusError, logStatusWarning, logAll).')
        assert s.fmu.getVersion() == "3.0"
        s.fmu.terminate()
        with pytest.raises(FMICallException):
            s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
        assert s.errors()[-1] == 'fmi3DoStep must not be called in phase "terminated".'
        assert not any("fmi2" in m for _, _, m in s.messages)
    finally:
        s.close()


def test_output_derivatives_equal_fmi2s_bit_for_bit(built, tmp_path):
    """fmi3GetOutputDerivatives (maxOutputDerivativeOrder="1") is the FMI 2.0 runtime's
    fmi2GetRealOutputDerivatives: after the same steps the same doubles, the cap's d(s_cap)/dt
    its v_cap; an order-2 request, an input or an Int32 output is refused in FMI 3.0 words."""
    sig = press_signal()
    md = read_model_description(str(built["button", "3.0"]))
    assert md.coSimulation.maxOutputDerivativeOrder == 1
    s3, s2 = Slave3(built["button", "3.0"], tmp_path), Slave2(built["button", "2.0"], tmp_path)
    try:
        run3(s3, sig, 0.0, 150, 1e-3)
        run2(s2, sig, 0.0, 150, 1e-3)
        names = ["s_cap", "v_cap"]
        d3 = s3.fmu.getOutputDerivatives([s3.vr[n] for n in names], [1, 1])
        d2 = s2.fmu.getRealOutputDerivatives([s2.vr[n] for n in names], [1, 1])
        assert list(d3) == list(d2)
        assert d3[0] == s3.fmu.getFloat64([s3.vr["v_cap"]])[0] and d3[1] != 0.0
        for vr, order, words in ((s3.vr["s_cap"], 2, 'fmi3GetOutputDerivatives: order 2 of "s_cap" is not provided'),
                                 (s3.vr["f_contact"], 1, '"f_contact" is not a Real output')):
            with pytest.raises(FMICallException):
                s3.fmu.getOutputDerivatives([vr], [order])
            assert words in s3.errors()[-1], s3.errors()[-1]
        assert not any("fmi2" in m for _, _, m in s3.messages)
    finally:
        s3.close()
        s2.close()
    counter = Slave3(built["counter", "3.0"], tmp_path, name="counter")  # x_b an Int32 output
    try:
        with pytest.raises(FMICallException):
            counter.fmu.getOutputDerivatives([counter.vr["x_b"]], [1])
        assert counter.errors()[-1] == ('fmi3GetOutputDerivatives: "x_b" is not a Real output; only the derivatives '
                                        'of Real outputs can be read.'), counter.errors()[-1]
    finally:
        counter.close()


def test_instantiation_refusals(built, tmp_path):
    fmu = built[("button", "3.0")]
    md = read_model_description(str(fmu))
    unzip = extract(str(fmu), unzipdir=str(tmp_path / "x"))
    lib = ctypes.CDLL(f"{unzip}/binaries/x86_64-linux/{md.coSimulation.modelIdentifier}.so")
    messages = []
    log = fmi3LogMessageCallback(lambda env, status, cat, msg: messages.append((status, msg.decode())))
    lib.fmi3InstantiateCoSimulation.restype = ctypes.c_void_p
    lib.fmi3InstantiateModelExchange.restype = ctypes.c_void_p
    no_update = fmi3IntermediateUpdateCallback()

    def cosim(token=md.instantiationToken, event_mode=False, n_required=0):
        required = (fmi3ValueReference * 1)(1)
        return lib.fmi3InstantiateCoSimulation(b"i", token.encode(), b"", fmi3Boolean(False), fmi3Boolean(False),
                                               fmi3Boolean(event_mode), fmi3Boolean(True), required,
                                               ctypes.c_size_t(n_required), fmi3InstanceEnvironment(), log,
                                               no_update)

    assert cosim(event_mode=True) is None
    assert "eventModeUsed = true is not supported" in messages[-1][1] and messages[-1][0] == ERROR
    assert cosim(n_required=1) is None
    assert "required intermediate variables are not supported" in messages[-1][1]
    assert cosim(token=read_model_description(str(built[("button", "2.0")])).guid) is None
    assert "instantiationToken does not match" in messages[-1][1]
    assert lib.fmi3InstantiateModelExchange(b"i", md.instantiationToken.encode(), b"", fmi3Boolean(False),
                                            fmi3Boolean(False), fmi3InstanceEnvironment(), log) is None
    assert messages[-1][1] == "fmi3InstantiateModelExchange: not supported by this FMU (co-simulation only)."
    inst = cosim()  # earlyReturnAllowed = true is fine: the FMU never returns early
    assert inst
    lib.fmi3FreeInstance.argtypes = [ctypes.c_void_p]
    lib.fmi3FreeInstance(ctypes.c_void_p(inst))


# ------------------------------------------------ (e) FMU state, (f) reset


@pytest.mark.parametrize("h", [1e-3, 3.3e-4], ids=["on-grid", "off-grid"])
def test_fmu_state_round_trip_is_bit_exact(built, tmp_path, h):
    sig = press_signal()
    a, b = Slave3(built[("contact", "3.0")], tmp_path, "a"), None
    try:
        n1, n2 = 60, 150
        run3(a, sig, 0.0, n1, h, "Boolean")
        t1 = n1 * h
        state = a.fmu.getFMUState()
        first = run3(a, sig, t1, n2, h, "Boolean")
        assert np.ptp(first, axis=0).max() > 0 and first[:, -1].any()
        a.fmu.setFMUState(state)
        assert np.array_equal(run3(a, sig, t1, n2, h, "Boolean"), first)

        blob = a.fmu.serializeFMUState(state)
        a.fmu.freeFMUState(state)
        b = Slave3(built[("contact", "3.0")], tmp_path, "b")
        run3(b, sig, 0.0, 7, h, "Boolean")  # somewhere else first
        state_b = b.fmu.deserializeFMUState(blob)
        b.fmu.setFMUState(state_b)
        b.fmu.freeFMUState(state_b)
        assert np.array_equal(run3(b, sig, t1, n2, h, "Boolean"), first)
        assert not a.errors() and not b.errors()
    finally:
        a.close()
        if b is not None:
            b.close()


def test_reset_then_second_run_is_identical(built, tmp_path):
    sig = press_signal()
    s = Slave3(built[("counter", "3.0")], tmp_path, logging_on=True)
    try:
        first = run3(s, sig, 0.0, 200, 1e-3, "Int32")
        s.fmu.terminate()
        s.fmu.reset()
        s.init(start={"k": 800.0})  # a stiffer spring: another run
        stiff = run3(s, sig, 0.0, 200, 1e-3, "Int32")
        assert stiff[:, 0].min() > 0.6 * first[:, 0].min()  # half the travel (s_cap < 0 when pressed)
        s.fmu.reset()  # from step mode, not terminated: back to the start values too
        s.init()
        assert np.array_equal(run3(s, sig, 0.0, 200, 1e-3, "Int32"), first)
        events = [m for st, c, m in s.messages if c == "logEvents"]
        assert "Reset." in events and any(m.startswith("Instantiated") for m in events)
        assert not s.errors()
    finally:
        s.close()
