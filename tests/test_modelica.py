"""Modelica package and front end: names, balance (rumoca), unsupported constructs, physics.

The physics checks here integrate the ModelIR's f_ode with scipy: a quick check of the
Modelica, not a substitute for the FMU-level tests.
"""
from __future__ import annotations

import math
import re
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pyneuromech.build.errors import BuildError
from pyneuromech.build.frontend import load_model
from pyneuromech.build.models import FMU_MODELS, identifier

ROOT = Path(__file__).resolve().parents[1]
MODELICA = ROOT / "modelica"
PACKAGE = MODELICA / "NeuroMechanic" / "package.mo"

BUTTON_IO = (["f_contact", "s_finger"], ["s_cap", "v_cap", "x_b"],
             ["x_make", "x_break", "s_finger_start"])
PRESS_IO = (["u_ag", "u_an"],
            ["s_finger", "v_finger", "f_contact", "delta", "s_cap", "v_cap", "x_b",
             "f_ag", "f_an", "a_ag", "a_an", "fc_ag", "fc_an"],
            ["s_start", "x_make", "x_break", "g", "L0"])
EXPECTED = {
    "NeuroMechanic.FMUs.Finger": (["f_drive", "s_cap", "v_cap"],
                                  ["s_finger", "v_finger", "f_contact", "delta"],
                                  ["s_start", "g", "radius", "length", "rho", "k0", "k_m", "c_f"]),
    "NeuroMechanic.FMUs.HillMuscle": (["u", "l", "ldot"], ["f", "a", "f_c"],
                                      ["L0", "PCSA", "k_c", "k_max", "l_m", "v_m", "f_n", "zeta"]),
    **{m: BUTTON_IO for m in FMU_MODELS if m.endswith("Button")},
    **{m: PRESS_IO for m in FMU_MODELS if m.endswith("Press")},
}
STATES = {
    "NeuroMechanic.FMUs.Finger": {"finger.s", "finger.v"},
    "NeuroMechanic.FMUs.HillMuscle": {"muscle.y", "muscle.yd"},
    "NeuroMechanic.FMUs.LinearButton": {"button.s", "button.v"},
    "NeuroMechanic.FMUs.TactileButton": {"button.s", "button.v"},
    "NeuroMechanic.FMUs.TouchButton": {"button.s", "button.v"},
    "NeuroMechanic.FMUs.MidAirButton": set(),
    "NeuroMechanic.Examples.MidAirPress": {"finger.s", "finger.v", "agonist.y", "agonist.yd",
                                           "antagonist.y", "antagonist.yd"},
}
for _m in ("Linear", "Tactile", "Touch"):
    STATES[f"NeuroMechanic.Examples.{_m}Press"] = STATES["NeuroMechanic.Examples.MidAirPress"] | {
        "button.s", "button.v"}
#: Examples to simulate as they are (no inputs; built by build-model, not shipped as FMUs)
RUNNABLE = {f"NeuroMechanic.Examples.{ex}": {f"press.{s}" for s in STATES[f"NeuroMechanic.Examples.{press}"]}
            for ex, press in (("PressLinearSwitch", "LinearPress"), ("PressTactileSwitch", "TactilePress"),
                              ("PressTouchSurface", "TouchPress"), ("PressMidAir", "MidAirPress"))}


@pytest.fixture(scope="module")
def irs():
    t0 = time.perf_counter()
    out = {m: load_model(m, MODELICA) for m in FMU_MODELS}
    out["_seconds"] = time.perf_counter() - t0
    return out


def _refused(*args) -> str:
    """The BuildError that load_model(*args) raises, as its text."""
    with pytest.raises(BuildError) as e:
        load_model(*args)
    return str(e.value)


def test_fmu_model_list():
    assert len(FMU_MODELS) == 10 and len(set(map(identifier, FMU_MODELS))) == 10
    assert set(EXPECTED) == set(FMU_MODELS)


def test_all_models_load_fast(irs):
    # parse once (cached tree), flatten and solve each: seconds, not minutes
    assert irs["_seconds"] < 30, irs["_seconds"]


@pytest.mark.parametrize("name", FMU_MODELS)
def test_model_interface(irs, name):
    ir = irs[name]
    inputs, outputs, params = EXPECTED[name]
    assert ir.name == name and ir.identifier == name.rsplit(".", 1)[-1]
    assert [v.name for v in ir.inputs] == inputs
    assert [v.name for v in ir.outputs] == outputs
    pnames = [v.name for v in ir.parameters]
    for p in params:
        assert p in pnames, (p, pnames)
    assert {v.name for v in ir.states} == STATES[name]
    assert all(v.start is not None for v in ir.parameters)
    assert all(v.unit for v in ir.outputs), [(v.name, v.unit) for v in ir.outputs]
    # function signatures per ir.py
    nx, nu, npar = len(ir.states), len(ir.inputs), len(ir.parameters)
    assert ir.f_ode.size1_in(0) == 1  # time
    assert ir.f_ode.size1_in(1) == nx and ir.f_ode.size1_in(2) == nu and ir.f_ode.size1_in(3) == npar
    assert ir.f_ode.size1_out(0) == nx
    assert ir.f_out.size1_out(0) == len(ir.outputs) + len(ir.locals)
    assert ir.f_init.size1_out(0) == nx
    p = np.array([v.start for v in ir.parameters])
    x0 = np.array(ir.f_init(p)).ravel()
    u0 = np.array([v.start for v in ir.inputs])
    assert np.all(np.isfinite(np.array(ir.f_ode(0.0, x0, u0, p)))), name
    assert np.all(np.isfinite(np.array(ir.f_out(0.0, x0, u0, p)))), name
    assert not any("_pnm_" in v.name for v in ir.parameters + ir.locals)


@pytest.mark.parametrize("name", FMU_MODELS + list(RUNNABLE))
def test_rumoca_balanced(name):
    rm = pytest.importorskip("rumoca")
    session = rm.Session(roots=[str(MODELICA)])
    model = session.load(str(PACKAGE), model=name)
    st = model.structure()
    assert st.is_balanced and st.n_equations == st.n_unknowns, (name, st)
    assert st.n_states == len({**STATES, **RUNNABLE}[name])


@pytest.mark.parametrize("name", list(RUNNABLE))
def test_a_runnable_example_has_no_inputs_and_the_press_systems_states(name):
    """An Example to simulate as it is: nothing left for an importer to drive, the states of
    the press system it composes, an experiment to run."""
    ir = load_model(name, MODELICA)
    assert ir.inputs == [] and {v.name for v in ir.states} == RUNNABLE[name]
    assert ir.experiment.get("stopTime", 0) > 0 and ir.experiment.get("stepSize", 0) > 0


def test_rumoca_no_errors():
    rm = pytest.importorskip("rumoca")
    for name in FMU_MODELS + list(RUNNABLE):
        diags = rm.validate(str(PACKAGE), model=name)
        errors = [d for d in diags if d.level == "error"]
        assert not errors, [(d.message, d.file, d.line) for d in errors]


BAD_WHEN = """model BadWhen "bouncing ball with an event"
  Real h(start = 1, fixed = true) "height";
  Real v(start = 0, fixed = true) "velocity";
equation
  der(h) = v;
  der(v) = -9.81;
  // a comment mentioning when and pre(v) must not count
  when h < 0 then
    reinit(v, -0.8*v);
  end when;
end BadWhen;
"""

BAD_PRE = """model BadPre "discrete memory"
  Real x(start = 0, fixed = true) "state";
  Real y "algebraic";
  String s = "pre(x) in a string";
equation
  der(x) = 1;
  y = pre(x);
end BadPre;
"""


def test_when_raises_builderror(tmp_path):
    f = tmp_path / "BadWhen.mo"
    f.write_text(BAD_WHEN)
    msg = _refused("BadWhen", tmp_path)
    assert "BadWhen.mo:8:" in msg and "'when'" in msg, msg
    assert "BadWhen.mo:9:" in msg and "'reinit'" in msg, msg
    assert "noEvent" in msg
    assert ":7:" not in msg  # the comment


def test_pre_raises_builderror(tmp_path):
    f = tmp_path / "BadPre.mo"
    f.write_text(BAD_PRE)
    msg = _refused("BadPre", tmp_path)
    assert "BadPre.mo:7:" in msg and "'pre'" in msg, msg
    assert ":4:" not in msg  # the string


def test_bad_model_in_package_does_not_break_others(tmp_path):
    (tmp_path / "Good.mo").write_text(
        'model Good "ok"\n  Real x(start = 1, fixed = true) "x";\nequation\n  der(x) = -x;\nend Good;\n')
    (tmp_path / "BadWhen.mo").write_text(BAD_WHEN)
    ir = load_model("Good", tmp_path)
    assert [v.name for v in ir.states] == ["x"]
    with pytest.raises(BuildError):
        load_model("BadWhen", tmp_path)


TIMED = """model Timed "a model of time"
  parameter Real w(unit="rad/s") = 7 "drive frequency";
  Real x(start = 0, fixed = true) "integral of the drive";
  Real y "time times x";
equation
  der(x) = cos(w*time);
  y = time*x;
  annotation(experiment(StartTime=0, StopTime=STOP, Interval=0.01, Tolerance=1e-6),
    Documentation(info="<html>experiment(StopTime=99) in a string does not count</html>"));
end Timed;
"""


def test_time_and_the_experiment_annotation_reach_the_ir(tmp_path):
    """Equations that read time keep it as the functions' first argument (they were refused
    before); the model's own experiment annotation becomes ModelIR.experiment (FMI's names);
    a StopTime that is not a number, or none after the start, is a BuildError naming it."""
    (tmp_path / "Timed.mo").write_text(TIMED.replace("STOP", "2"))
    ir = load_model("Timed", tmp_path)
    assert ir.experiment == {"startTime": 0.0, "stopTime": 2.0, "stepSize": 0.01, "tolerance": 1e-6}
    assert float(ir.f_ode(0.3, [0.0], [], [7.0])) == pytest.approx(math.cos(2.1), rel=1e-15)
    y = [float(ir.f_out(t, [0.5], [], [7.0])[i]) for t in (0.0, 2.0) for i, v in enumerate(ir.outputs + ir.locals)
         if v.name == "y"]
    assert y == [0.0, 1.0]
    for k, (text, words) in enumerate(((TIMED.replace("STOP", "soon"), "StopTime = 'soon'"),
                                       (TIMED.replace("STOP", "-1"), "StopTime = -1"),
                                       (TIMED.replace("STOP", "2").replace("StartTime=0", "StartTime=3"),
                                        "stops at or before"))):
        (tmp_path / str(k)).mkdir()
        (tmp_path / str(k) / "Timed.mo").write_text(text)
        with pytest.raises(BuildError, match=re.escape(words)):
            load_model("Timed", tmp_path / str(k))


def test_one_derived_parameter_and_a_timed_integer_output(tmp_path):
    """A model with exactly one derived parameter builds (CasADi returns a lone result bare);
    an Integer output given a Real expression of time is refused like one of a state."""
    (tmp_path / "One.mo").write_text(
        'model One "one derived parameter"\n  parameter Real a(unit="1") = 1 "a";\n'
        '  parameter Real b(unit="1") = 2*a "twice a";\n  Real x(start = 0, fixed = true) "x";\n'
        'equation\n  der(x) = b;\nend One;\n')
    ir = load_model("One", tmp_path)
    assert float(ir.f_ode(0.0, [0.0], [], [1.0])) == 2.0 and "b" in {v.name for v in ir.locals}
    (tmp_path / "T").mkdir()
    (tmp_path / "T" / "Counts.mo").write_text(
        'model Counts "an Integer of time"\n  output Integer n "a count";\n'
        '  Real x(start = 0, fixed = true) "x";\nequation\n  der(x) = 1;\n  n = time*3.7;\nend Counts;\n')
    with pytest.raises(BuildError, match="the Integer output 'n' is given a Real expression"):
        load_model("Counts", tmp_path / "T")


def test_a_redeclare_is_named_with_its_line_and_the_way_around_it(tmp_path):
    """pymoca keeps the original component's equations after a `redeclare` (the model came out
    "not balanced: 138 equations for 132 unknowns"): the build names the line and the way around."""
    (tmp_path / "R.mo").write_text(
        'package R "redeclare"\n  model A "a"\n    replaceable B b "b";\n  end A;\n'
        '  model B "b"\n    Real x(start = 0, fixed = true) "x";\n  equation\n    der(x) = -x;\n  end B;\n'
        '  model C "c"\n    extends B;\n  end C;\n'
        '  model D "d"\n    extends A(redeclare C b);\n  end D;\nend R;\n')
    msg = _refused("R.D", tmp_path)
    assert msg.startswith(f"{tmp_path / 'R.mo'}:14: 'redeclare' is not supported"), msg
    assert "declare the component with your class" in msg and "\n" not in msg


def test_an_undeclared_name_is_named_with_its_line(tmp_path):
    """pymoca stops on a name nobody declares with a bare KeyError: the build names the name
    and the line of its first use (not the one in a comment or a string before it)."""
    (tmp_path / "Undeclared.mo").write_text(
        'model Undeclared "uses k_spring, which it never declares"\n  Real x(start = 0, fixed = true) "x";\n'
        '  // k_spring is meant to be a parameter\nequation\n  der(x) = -k_spring*x;\nend Undeclared;\n')
    msg = _refused("Undeclared", tmp_path)
    assert msg.startswith(f"{tmp_path / 'Undeclared.mo'}:5: 'k_spring' is not declared"), msg
    assert "declare it or correct the name" in msg and "\n" not in msg


def test_a_class_ended_with_another_name_is_named_with_its_line(tmp_path):
    """Modelica ends a class with its own name; pymoca takes 'end Other;', so the build's own
    scan says so, with the line, before pymoca parses. The nested 'end if;' / 'end when;' and a
    nested class's own end are no such mismatch (the package's files and the tests' have none)."""
    (tmp_path / "Mism.mo").write_text(
        'model Mism "ends with another name"\n  Real x(start = 1, fixed = true) "x";\n'
        '  model Inner "a nested class, ended rightly"\n  end Inner;\nequation\n'
        '  der(x) = if x > 0 then -x else 0;\nend Other;\n')
    msg = _refused("Mism", tmp_path)
    assert msg.startswith(f"{tmp_path / 'Mism.mo'}:7: 'end Other;' closes no class open there (Mism is)"), msg
    assert "write 'end Mism;'" in msg and "\n" not in msg
    (tmp_path / "Mism.mo").write_text((tmp_path / "Mism.mo").read_text().replace("end Other;", "end Mism;"))
    assert load_model("Mism", tmp_path).states



@pytest.mark.parametrize("ended", ["Medium", "Pkg"])
def test_the_end_check_reads_an_extends_header_and_a_partial_application(ended):
    """Two texts that look like class headers and are read as what they are: 'model extends
    Base(...)' opens a class named Base (ended 'end Base;'), and 'function f(p = ...)' inside an
    expression is a function's partial application, no class. A wrong end after either is
    still caught (the scan used to lose its stack there and stay quiet); the right ones are not."""
    from pyneuromech.build.pymoca_adapter import scan_source
    text = ('package Pkg "p"\n'
            '  package Medium "m"\n'
            '    redeclare model extends BaseProperties(p(start = 1)) "b"\n'
            '    equation\n      y = integrate(function fun(A = 2), 0, 1);\n'
            '    end BaseProperties;\n'
            '    function extends density "d"\n    algorithm\n      d := 1;\n    end density;\n'
            '  end Medium;\n'
            'end Pkg;\n')
    scan = scan_source(text, "Pkg.mo")
    assert scan.mismatched_ends == []
    assert {"Pkg.Medium.BaseProperties", "Pkg.Medium.density"} <= set(scan.classes)
    assert not any(n.endswith(".fun") or n.endswith(".extends") for n in scan.classes)
    assert scan.classes["Pkg.Medium"].end == text.index("end Medium;") + len("end Medium;")
    wrong = text.replace(f"end {ended};", f"end {ended}X;")
    assert scan_source(wrong, "Pkg.mo").mismatched_ends[0][1] == f"{ended}X"

def test_der_of_algebraic_raises(tmp_path):
    (tmp_path / "Idx.mo").write_text(
        'model Idx "needs index reduction"\n  Real x(start = 0, fixed = true) "x";\n'
        '  Real y "y";\nequation\n  der(x) = 1;\n  y = 2*x;\n  der(y) = x;\nend Idx;\n')
    with pytest.raises(BuildError) as e:
        load_model("Idx", tmp_path)
    assert "der()" in str(e.value) and "Idx.mo:" in str(e.value)


# ---------------------------------------------------------------- physics (ModelIR level)

def _jac(ir):
    import casadi as ca
    x = ca.SX.sym("x", len(ir.states))
    u = ca.SX.sym("u", len(ir.inputs))
    p = ca.SX.sym("p", len(ir.parameters))
    t = ca.SX.sym("t")
    return ca.Function("dfdx", [t, x, u, p], [ca.jacobian(ir.f_ode(t, x, u, p), x)])


def _sim(ir, ufun, T, pover=None, max_step=1e-3, method="Radau"):
    pover = pover or {}
    p = np.array([pover.get(v.name, v.start) for v in ir.parameters])
    x0 = np.array(ir.f_init(p)).ravel()
    jac = _jac(ir)
    r = solve_ivp(lambda t, x: np.array(ir.f_ode(t, x, ufun(t, x), p)).ravel(), (0, T), x0,
                  method=method, max_step=max_step, rtol=1e-7, atol=1e-10,
                  jac=lambda t, x: np.array(jac(t, x, ufun(t, x), p)))
    names = [v.name for v in ir.outputs]
    Y = np.array([np.array(ir.f_out(r.t[k], r.y[:, k], ufun(r.t[k], r.y[:, k]), p)).ravel()[:len(names)]
                  for k in range(len(r.t))])
    return r.t, r.y, {n: Y[:, i] for i, n in enumerate(names)}


def test_finger_free_fall(irs):
    ir = irs["NeuroMechanic.FMUs.Finger"]
    t, _, y = _sim(ir, lambda t, x: np.array([0.0, -1.0, 0.0]), 0.2, {"g": 9.81})
    assert y["s_finger"][-1] == pytest.approx(-0.5 * 9.81 * 0.2**2, rel=1e-6)
    assert np.all(y["f_contact"] == 0)


def test_finger_pulp_never_pulls(irs):
    ir = irs["NeuroMechanic.FMUs.Finger"]
    # finger pushed onto a fixed cap, then pulled away quickly
    t, _, y = _sim(ir, lambda t, x: np.array([-1.0 if t < 0.1 else 3.0, 0.0, 0.0]), 0.25,
                   {"s_start": 0.0}, max_step=2e-4)
    assert y["f_contact"].min() >= 0.0
    assert y["f_contact"].max() > 0.9
    assert np.all(y["delta"] >= 0)
    # 1 N compresses the pulp by 1-2 mm (MODEL.md): F_k = 1 N at ln(5)/1200 = 1.34 mm
    k0, km = 300.0, 1200.0
    assert k0 / km * (np.exp(km * 1.341e-3) - 1) == pytest.approx(1.0, rel=0.01)


def _fd(ir, T=2.0, kv=2e4):
    def xt(t):
        return 0.0045 * (t / (T / 2) if t < T / 2 else (T - t) / (T / 2)) - 0.0002

    def u(t, x):
        return np.array([max(0.0, kv * (xt(t) + x[0])), 0.0])

    t, x, y = _sim(ir, u, T, max_step=5e-4, method="LSODA")
    X = -y["s_cap"]
    F = np.array([u(t[k], x[:, k])[0] for k in range(len(t))])
    up = t < T / 2

    def at(xq, press=True):
        m = up if press else ~up
        return F[m][np.argmin(np.abs(X[m] - xq))]

    return X, at


def test_linear_button_fd(irs):
    X, at = _fd(irs["NeuroMechanic.FMUs.LinearButton"])
    assert at(1e-4) == pytest.approx(0.41, abs=0.02)  # preload 0.40 N
    assert at(0.002) == pytest.approx(0.58, abs=0.02)
    assert at(0.002) - at(0.002, press=False) == pytest.approx(0.05, abs=0.02)
    assert X.max() < 0.0042  # bottom-out at 4 mm
    assert at(0.0041) > 2.0


def test_tactile_button_fd(irs):
    X, at = _fd(irs["NeuroMechanic.FMUs.TactileButton"])
    assert at(0.00175) == pytest.approx(0.645, abs=0.02)
    assert at(0.0022) == pytest.approx(0.47, abs=0.02)
    assert at(0.0035) > at(0.0022)  # rising to bottom-out
    assert at(0.00145, press=False) < at(0.001, press=False)  # release dip
    assert all(at(x, press=False) < at(x) for x in (0.0005, 0.001, 0.00175, 0.003))


def test_touch_button(irs):
    ir = irs["NeuroMechanic.FMUs.TouchButton"]
    t, _, y = _sim(ir, lambda t, x: np.array([2.0, -0.001]), 0.05, max_step=1e-4)
    assert y["s_cap"][-1] == pytest.approx(-2.0 / 1e5, rel=0.05)  # near-rigid
    d = y["s_cap"][-1] + 0.001
    assert y["x_b"][-1] == pytest.approx(np.pi * (2 * 0.007 * d - d * d), rel=1e-9)


def test_midair_button(irs):
    ir = irs["NeuroMechanic.FMUs.MidAirButton"]
    p = np.array([v.start for v in ir.parameters])
    y = dict(zip([v.name for v in ir.outputs],
                 np.array(ir.f_out(0.0, [], [0.0, -0.005], p)).ravel()))
    assert y["s_cap"] == -1.0 and y["v_cap"] == 0.0
    assert y["x_b"] == pytest.approx(0.03 + 0.005)


def test_muscle_activation_filter(irs):
    ir = irs["NeuroMechanic.FMUs.HillMuscle"]
    t, _, y = _sim(ir, lambda t, x: np.array([0.3 if t < 0.1 else 0.0, 0.3, 0.0]), 0.8)
    a = y["a"]
    assert a.max() > 0.2 and 0.05 < t[np.argmax(a)] < 0.2  # rises with the 4 Hz filter
    assert a[-1] < 0.01 and a.min() >= 0  # decays, clamped at 0
    # full activation at rest length: F_l(L0) = 10 N
    t, _, y = _sim(ir, lambda t, x: np.array([1.0, 0.3, 0.0]), 1.0)
    assert y["a"][-1] == pytest.approx(1.0, abs=1e-3) and y["f"][-1] == pytest.approx(10.0, rel=1e-3)
    # passive element pushes apart when shortened (Eq. 4)
    t, _, y = _sim(ir, lambda t, x: np.array([0.0, 0.28, 0.0]), 0.05)
    assert y["f"][-1] == pytest.approx(-3.2 * (np.exp(6 * 0.02 / 0.3) - 1), rel=1e-6)


@pytest.mark.parametrize("btn,s0", [("Linear", 0.0), ("Tactile", 0.0), ("Touch", 0.03),
                                    ("MidAir", 0.03)])
def test_composite_equals_coupled_separate_models(irs, btn, s0):
    comp = irs[f"NeuroMechanic.Examples.{btn}Press"]
    fi, mu = irs["NeuroMechanic.FMUs.Finger"], irs["NeuroMechanic.FMUs.HillMuscle"]
    bu = irs[f"NeuroMechanic.FMUs.{btn}Button"]

    def uf(t):
        return (0.3 if t < 0.15 else 0.0, 0.05 if t >= 0.15 else 0.0)

    t, _, y = _sim(comp, lambda t, x: np.array(uf(t)), 0.4, max_step=5e-4)
    assert y["f_contact"].min() >= 0

    def P(ir, **kw):
        return np.array([kw.get(v.name, v.start) for v in ir.parameters])

    def out(ir, x, u, p):
        return dict(zip([v.name for v in ir.outputs], np.array(ir.f_out(0.0, x, u, p)).ravel()))

    pf, pm, pb = P(fi, s_start=s0), P(mu), P(bu, s_finger_start=s0)
    nf, nm = len(fi.states), len(mu.states)
    L0 = 0.3

    def rhs(tt, X):
        xf, xa, xn, xb = X[:nf], X[nf:nf + nm], X[nf + nm:nf + 2 * nm], X[nf + 2 * nm:]
        u_ag, u_an = uf(tt)
        of = out(fi, xf, [0, 0, 0], pf)
        ob = out(bu, xb, [0.0, of["s_finger"]], pb)
        of = out(fi, xf, [0, ob["s_cap"], ob["v_cap"]], pf)
        ua = [u_ag, of["s_finger"] - (s0 - L0), of["v_finger"]]
        un = [u_an, (s0 + L0) - of["s_finger"], -of["v_finger"]]
        fd = out(mu, xn, un, pm)["f"] - out(mu, xa, ua, pm)["f"]
        d = [fi.f_ode(0.0, xf, [fd, ob["s_cap"], ob["v_cap"]], pf), mu.f_ode(0.0, xa, ua, pm),
             mu.f_ode(0.0, xn, un, pm)]
        if len(bu.states):
            d.append(bu.f_ode(0.0, xb, [of["f_contact"], of["s_finger"]], pb))
        return np.concatenate([np.array(e).ravel() for e in d])

    X0 = np.concatenate([np.array(f).ravel() for f in
                         (fi.f_init(pf), mu.f_init(pm), mu.f_init(pm), bu.f_init(pb))])
    r = solve_ivp(rhs, (0, 0.4), X0, method="LSODA", max_step=5e-4, rtol=1e-7, atol=1e-10,
                  dense_output=True)
    assert np.abs(r.sol(t)[0] - y["s_finger"]).max() < 1e-7
    if btn in ("Linear", "Tactile"):
        assert y["x_b"].max() > 0.0022  # the press activates the button


def test_every_connector_is_placed_and_every_component_has_an_icon():
    """What a diagram editor needs (OMEdit, Dymola): each connector declaration of the package
    (all written on one line) carries a Placement (else it is not drawn, and cannot be
    connected by hand), and each component class or the partial class it extends has an Icon."""
    import re as _re

    connector = _re.compile(r"^\s+NeuroMechanic\.Interfaces\.(Flange_[ab]|RealInput|RealOutput)\s+\w+.*;\s*$")
    unplaced = []
    for f in sorted(MODELICA.rglob("*.mo")):
        for k, line in enumerate(f.read_text().splitlines(), 1):
            if connector.match(line) and "Placement(" not in line:
                unplaced.append(f"{f.name}:{k}")
    assert not unplaced, unplaced
    text = {f.stem: f.read_text() for f in MODELICA.rglob("*.mo")}
    for pkg, classes in (("Components", ("Finger", "HillMuscle", "PartialTableButton", "MidAirButton")),
                         ("Sources", ("Force", "Position", "RectangularCommand")),
                         ("Interfaces", ("Flange_a", "Flange_b", "Fixed"))):
        for cls in classes:
            body = _re.search(r"\b(?:model|block|connector)\s+" + cls + r"\b(.*?)\bend\s+" + cls + ";", text[pkg], _re.S)
            assert body and "Icon(" in body.group(1), f"{pkg}.{cls}"


def _classes() -> dict[str, tuple[str, list[str]]]:
    """Every class of the package by its full name: (its own lines, the classes it extends)."""
    head = re.compile(r"^\s*(?:partial\s+)?(?:package|model|block|connector)\s+(\w+)\b(?!\s*=)")
    out: dict[str, tuple[str, list[str]]] = {}
    for f in sorted(MODELICA.rglob("*.mo")):
        stack: list[tuple[str, list[str]]] = []
        for line in f.read_text().splitlines():
            m = head.match(line)
            if m:
                stack.append((m.group(1), []))
                continue
            e = re.match(r"^\s*end\s+(\w+);", line)
            if e and stack and stack[-1][0] == e.group(1):
                name, lines = stack.pop()
                full = ".".join(["NeuroMechanic"] + [s[0] for s in stack if s[0] != "NeuroMechanic"] + [name])
                body = "\n".join(lines)
                out[full] = (body, re.findall(r"^\s*extends\s+(NeuroMechanic\.[\w.]+)", body, re.M))
            elif stack:
                stack[-1][1].append(line)
    return out


_PLACED = re.compile(r"^\s*(NeuroMechanic\.[\w.]+)\s+(\w+)(?:\(.*?\))?\s+\"[^\"]*\"\s+annotation\s*\(Placement\("
                     r"transformation\(extent=\{\{([-\d.]+),([-\d.]+)\},\{([-\d.]+),([-\d.]+)\}\}(?:,\s*rotation=([-\d.]+))?",
                     re.M)


def _placement(classes, cls: str, name: str):
    """(type, extent corners, rotation) of the component or connector `name` of `cls` or its bases."""
    body, bases = classes[cls]
    for m in _PLACED.finditer(body):
        if m.group(2) == name:
            x1, y1, x2, y2 = map(float, m.group(3, 4, 5, 6))
            return m.group(1), (x1, y1, x2, y2), float(m.group(7) or 0)
    for b in bases:
        found = _placement(classes, b, name)
        if found:
            return found
    return None


def test_every_connection_is_drawn_from_connector_to_connector():
    """Each connect() of the package carries a Line whose ends are where the two connectors
    sit in the diagram: the connector's place in its component's icon (-100..100) mapped
    into the component's extent and turned by its rotation (Modelica Spec. 18.6)."""
    classes = _classes()
    checked = 0
    for cls, (body, _) in classes.items():
        code = re.sub(r'"(?:[^"\\]|\\.)*"', '""', body)  # not the connect() a Documentation string shows
        for m in re.finditer(r"^\s*connect\((\w+)(?:\.(\w+))?,\s*(\w+)(?:\.(\w+))?\)(.*?);", code, re.M):
            line = re.search(r"Line\(points=(\{\{.*?\}\})", m.group(5))
            assert line, f"{cls}: {m.group(0).strip()} is not drawn (no Line annotation)"
            points = [tuple(map(float, p)) for p in re.findall(r"\{([-\d.]+),([-\d.]+)\}", line.group(1))]
            ends = []
            for comp, conn in (m.group(1, 2), m.group(3, 4)):
                ctype, (x1, y1, x2, y2), rot = _placement(classes, cls, comp)
                if conn is None:  # a connector of the class itself: where it is placed
                    ends.append(((x1 + x2) / 2, (y1 + y2) / 2))
                    continue
                _, (a1, b1, a2, b2), _ = _placement(classes, ctype, conn)
                lx, ly = (a1 + a2) / 2 * (x2 - x1) / 200, (b1 + b2) / 2 * (y2 - y1) / 200
                c, s = math.cos(math.radians(rot)), math.sin(math.radians(rot))
                ends.append(((x1 + x2) / 2 + c * lx - s * ly, (y1 + y2) / 2 + s * lx + c * ly))
            for want, got in zip(ends, (points[0], points[-1])):
                assert math.dist(want, got) < 1e-9, f"{cls}: {m.group(0).strip()} ends at {got}, its connector sits at {want}"
            checked += 1
    # the flanges' connections, and every signal connector that feeds another (36 in all)
    assert checked >= 36


def test_a_signal_connector_feeds_another_by_connect_not_by_an_equation():
    """Where a RealInput/RealOutput of a class or of one of its components is bound to another
    such connector, it is a connect() (drawn, and a Modelica tool's diagram shows the line),
    not an equation `a.u = u;` that leaves both connectors unconnected in the diagram."""
    signal = ("NeuroMechanic.Interfaces.RealInput", "NeuroMechanic.Interfaces.RealOutput")

    def connector(classes, cls, ref):
        comp, _, conn = ref.partition(".")
        found = _placement(classes, cls, comp)
        if not found:
            return False
        if not conn:
            return found[0] in signal
        inner = _placement(classes, found[0], conn) if found[0] in classes else None
        return bool(inner) and inner[0] in signal

    classes = _classes()
    seen = 0
    for cls, (body, _) in classes.items():
        code = re.sub(r'"(?:[^"\\]|\\.)*"', '""', body)
        for m in re.finditer(r"^\s*(\w+(?:\.\w+)?)\s*=\s*(\w+(?:\.\w+)?)\s*;", code, re.M):
            seen += 1
            assert not (connector(classes, cls, m.group(1)) and connector(classes, cls, m.group(2))), (
                f"{cls}: {m.group(0).strip()} binds two signal connectors; use connect({m.group(2)}, {m.group(1)})")
    assert seen >= 30  # the outputs' equations (s_finger = finger.s, ...) are read and pass


def test_a_modified_final_parameter_is_refused_with_what_to_set(tmp_path):
    """Modelica refuses a modifier of a final element (OMEdit and Dymola do); pymoca took
    press(finger(m=0.05)) and the FMU exposed press.finger.m as settable, overriding its binding
    rho*pi*radius^2*length. The build names the line, the parameter and what to set instead;
    a modifier of a parameter that is not final still builds."""
    f = tmp_path / "Fin.mo"
    f.write_text('package Fin "final"\n'
                 '  model M "extends with a final modified"\n'
                 '    extends NeuroMechanic.Examples.PressLinearSwitch(press(finger(m=0.05)));\n'
                 '  end M;\n'
                 '  model D "a component with a final modified"\n'
                 '    NeuroMechanic.Components.Finger finger(\n      k0 = 200,\n      m = 0.05);\n'
                 '  end D;\n'
                 '  model Ok "a parameter that is not final"\n'
                 '    extends NeuroMechanic.FMUs.Finger(rho = 1000);\n'
                 '  end Ok;\n'
                 'end Fin;\n')
    for cls, line, path in (("Fin.M", 3, "press.finger"), ("Fin.D", 8, "finger")):
        msg = _refused(cls, MODELICA, (f,))
        assert msg.startswith(f"{f}:{line}: {path}.m is final (bound to rho*pi*radius^2*length in "
                              f"NeuroMechanic.Components.Finger) and cannot be modified"), msg
        assert msg.endswith(f"set {path}.rho, {path}.radius, {path}.length instead") and "\n" not in msg, msg
    ir = load_model("Fin.Ok", MODELICA, (f,))
    rho = next(p for p in ir.parameters if p.name == "rho")
    assert rho.start == 1000 and "finger.m" not in {p.name for p in ir.parameters}


def test_fixed_true_on_an_algebraic_variable_is_refused(tmp_path):
    """fixed=true on a variable an equation gives (no state) over-determines the initialization:
    a standard tool says so; the build used to drop it (y started at 2*x, not 5)."""
    text = ('model Fx "fixed algebraic"\n  Real x(start = 1, fixed = true) "x";\n'
            '  Real y(start = 5, fixed = true) "y";\nequation\n  der(x) = -x;\n  y = 2*x;\nend Fx;\n')
    (tmp_path / "Fx.mo").write_text(text)
    msg = _refused("Fx", tmp_path)
    assert msg.startswith(f"{tmp_path / 'Fx.mo'}:3: fixed=true on a variable that is not a state: y "), msg
    assert "remove fixed=true" in msg and "\n" not in msg
    (tmp_path / "Fx.mo").write_text(text.replace("start = 5, fixed = true", "start = 5"))
    ir = load_model("Fx", tmp_path)
    assert [float(v) for v in np.array(ir.f_out(0.0, [1.0], [], [])).ravel()] == [2.0]


UNSUPPORTED_USES = {
    # name: (file text, class, line of the use, words of the message)
    "assert": ('model As "assert"\n  Real x(start = 1, fixed = true) "x";\nequation\n  der(x) = -x;\n'
               '  assert(x > 0, "x must be positive");\nend As;\n', "As", 5, "'assert' is not supported"),
    "assert in a function": (
        'function lim "f"\n  input Real u;\n  output Real y;\nalgorithm\n  assert(u > -10, "too low");\n'
        '  y := u;\nend lim;\nmodel Af "uses lim"\n  Real x(start = 1, fixed = true) "x";\nequation\n'
        '  der(x) = -lim(x);\nend Af;\n', "Af", 5, "'assert' is not supported"),
    "component array": ('model Ar "component arrays"\n  NeuroMechanic.Components.HillMuscle m[2](each L0=0.3);\n'
                        'end Ar;\n', "Ar", 2,
                        "arrays of model or block components (HillMuscle m[2]) are not supported by the pymoca "
                        "build (it cannot flatten their equations); write the components one by one"),
    "2-D parameter": ('model Tb "2-D"\n  parameter Real tab[4,2] = [0, 0; 1, 1; 2, 4; 3, 9];\n'
                      '  Real x(start = 1, fixed = true) "x";\nequation\n  der(x) = -tab[2,2]*x;\nend Tb;\n',
                      "Tb", 2, "arrays of more than one dimension (tab[4, 2]) are not supported by the pymoca "
                               "build (it makes scalars of 1-D arrays only); declare one 1-D array per column"),
    "enumeration": ('package En "enum"\n  model Me "uses Mode"\n    parameter Mode mode = Mode.On;\n'
                    '    Real x(start = 1, fixed = true) "x";\n  equation\n'
                    '    der(x) = if mode == Mode.On then -x else 0;\n  end Me;\n'
                    '  type Mode = enumeration(Off, On);\nend En;\n', "En.Me", 8,
                    "enumeration types (Mode) are not supported by the pymoca build; use an Integer parameter"),
    "package constant": ('package PkgConst "constants"\n  constant Real pi = 3.14159;\n  model Mc "uses pi"\n'
                         '    Real x(start = 1, fixed = true) "x";\n  equation\n    der(x) = -PkgConst.pi*x;\n'
                         '  end Mc;\nend PkgConst;\n', "PkgConst.Mc", 6,
                         "package constants (PkgConst.pi) are not visible to the pymoca build; declare the "
                         "constant in the model that uses it (constant Real pi = ...; then pi)"),
    "MSL import": ('model Ms "SI"\n  import Modelica.Units.SI;\n  parameter SI.Mass m = 1 "m";\n'
                   '  Real x(start = 1, fixed = true) "x";\nequation\n  der(x) = -x/m;\nend Ms;\n', "Ms", 2,
                   "Modelica.Units.SI is from the Modelica Standard Library, which is not available to this "
                   "build; use NeuroMechanic.Units for SI types (import SI = NeuroMechanic.Units;"),
    "MSL block": ('model Ms2 "step"\n  Real x(start = 1, fixed = true) "x";\n'
                  '  Modelica.Blocks.Sources.Step step(height = 1);\nequation\n  der(x) = -x + step.y;\n'
                  'end Ms2;\n', "Ms2", 3, "Modelica.Blocks.Sources.Step is from the Modelica Standard Library"),
}


@pytest.mark.parametrize("case", sorted(UNSUPPORTED_USES))
def test_an_unsupported_construct_is_one_line_with_its_place_and_the_way_around(tmp_path, case):
    """Each of these failed inside pymoca or CasADi with an internal error and no line ("Tried to
    look up expression before it was reached by the tree walker", "Matrix product with
    incompatible dimensions", "mismatching shape", "Type SI.Mass ... not found", or "'Mode' /
    'PkgConst' is not declared" at the wrong line); the build now refuses it before flattening,
    in one line with the file, the line and what to write instead."""
    text, cls, line, words = UNSUPPORTED_USES[case]
    f = tmp_path / "U.mo"
    f.write_text(text)
    msg = _refused(cls, MODELICA, (f,))
    assert msg.startswith(f"{f}:{line}: "), msg
    assert words in msg and "\n" not in msg, msg
    assert "pymoca cannot flatten" not in msg and "not declared" not in msg and "SX" not in msg, msg


def test_a_function_declared_in_a_package_or_a_model_builds(tmp_path):
    """CasADi refused the dotted name pymoca gives a function declared in a package or a model
    ("Function name is not valid ... Got 'Fun1.sat'"); the build names it as CasADi allows, and
    the function computes what it says."""
    (tmp_path / "Fun1.mo").write_text(
        'package Fun1 "functions"\n  function sat "saturate at 1"\n    input Real u;\n    output Real y;\n'
        '  algorithm\n    y := if u > 1 then 1 else u;\n  end sat;\n'
        '  model Mf "uses sat"\n    Real x(start = 2, fixed = true) "x";\n  equation\n    der(x) = -sat(x);\n'
        '  end Mf;\n'
        '  model Mi "declares its own function"\n    function twice "2 u"\n      input Real u;\n'
        '      output Real y;\n    algorithm\n      y := 2*u;\n    end twice;\n'
        '    Real x(start = 1, fixed = true) "x";\n  equation\n    der(x) = -twice(x);\n  end Mi;\n'
        'end Fun1;\n')
    ir = load_model("Fun1.Mf", tmp_path)
    assert [float(ir.f_ode(0.0, [x], [], [])) for x in (2.0, 0.5, -3.0)] == [-1.0, -0.5, 3.0]
    ir = load_model("Fun1.Mi", tmp_path)
    assert [float(ir.f_ode(0.0, [x], [], [])) for x in (2.0, -0.25)] == [-4.0, 0.5]
