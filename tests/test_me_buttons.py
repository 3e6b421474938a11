"""Model Exchange buttons (`fmi.SlaveME`, `fmi.SlaveME3`): an FMI 2.0 or 3.0 FMU without a
solver of its own, which the master integrates with the co-simulation runtime's fixed-step RK4
(pnm_master.c's pnm_me_* adapters), events by event indicators.

The ME toys (tests/toy_me.py, hand-written C) are the mass-spring-damper of the co-simulation
toy button (tests/toy_fmus.py `button_ir`, built by this project's runtime): the same
equations integrated by the same method at the same step press alike, bit for bit. Every test
taking `me_toys` runs on the FMI 2.0 toys (me_button.c) and on the FMI 3.0 ones (me_button3.c:
the same C model behind FMI 3.0 entry points, its event indicators also Float64 variables).
The stop toy (an end stop switched by a relation frozen between events, as a Modelica tool
exports it) checks that the master locates a state event within its RK4 step."""
from __future__ import annotations

import re

import numpy as np
import pytest

from pyneuromech.contract import button_notes, check_button_file
from pyneuromech.cosim import SIGNALS, CoupledPress
from fmpy.validation import validate_fmu

from pyneuromech.fmi import FMUError, Slave, SlaveME, SlaveME3, describe
from pyneuromech.sensing import ActivationDetector
from toy_fmus import K, M, X_BREAK, X_MAKE, edited_copy
from toy_me import build_me_button

D = 2.0  # N.s/m: the toys' damping (damping ratio 0.5 at K and M)
X_STOP, K_STOP = 1.5e-3, 1e5  # the stop toy's end stop: travel it begins at (m), spring rate (N/m)


class MeToys(dict):
    """The ME toys of one FMI version by variant ("real", "switch", "stop"), with that version's
    `Slave` class and the FMI function names its errors use (`SlaveME.ME_CALLS`, by role)."""

    def __init__(self, fmi_version: str, fmus: dict):
        super().__init__(fmus)
        self.fmi_version = fmi_version
        self.cls = SlaveME3 if fmi_version == "3.0" else SlaveME
        self.calls = self.cls.ME_CALLS


@pytest.fixture(scope="module", params=["2.0", "3.0"], ids=["fmi2", "fmi3"])
def me_toys(request, tmp_path_factory):
    d = tmp_path_factory.mktemp("me")
    return MeToys(request.param, {v: build_me_button(d / f"Me_{v}.fmu", v, fmi_version=request.param)
                                  for v in ("real", "switch", "stop")})


def _press(fmu_dir, button, native=None, amplitude=0.5, duration=0.6, h=1e-4, parameters=None):
    n = int(round(duration / 1e-3))
    t = np.arange(n) * 1e-3
    u_ag = np.where((t >= 0.05) & (t < 0.3), amplitude, 0.0)
    sim = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", button, native=native)
    try:
        out = sim.run(0.0, u_ag, np.zeros(n), duration=duration, h=h, parameters=parameters)
        return out, sim.button
    finally:
        sim.close()


def test_a_model_exchange_button_presses_as_its_co_simulation_twin(me_toys, toy_fmus, fmu_dir):
    """Two paths to one press: the ME toy (hand-written C) integrated by the master and the
    co-simulation toy (CasADi-generated, integrated inside its FMU; the same RK4 at the same
    0.1 ms step) give the same press, every signal bit for bit, through the C loop and through
    the Python loop; the press makes and releases, so the comparison is not of a button at rest."""
    ref, b = _press(fmu_dir, toy_fmus["button"])
    assert type(b) is Slave
    ev = ActivationDetector(ref["x_make"], ref["x_break"]).events(ref["t"], ref["x_b"])
    assert ev and ev[0][1] is not None
    for native in (None, False):
        out, b = _press(fmu_dir, me_toys["real"], native)
        assert type(b) is me_toys.cls
        for name in SIGNALS:
            np.testing.assert_array_equal(out[name], ref[name], err_msg=f"{name}, native={native}")


def test_the_static_deflection_of_the_integrated_button_is_f_over_k(me_toys):
    """Physics through the Slave methods alone: 1 N held on the ME toy settles at
    s_cap = -1 N / k (its damping ratio 0.5 decays in well under 0.2 s), v_cap at 0."""
    with Slave(me_toys["real"], "b") as b:
        b.start()
        pin, pout = b.port(["f_contact", "s_finger"]), b.port(["s_cap", "v_cap"])
        h = 1e-4
        for k in range(3000):
            b.set(pin, (1.0, 0.01))
            b.do_step(k * h, h)
        s, v = b.get(pout)
    assert s == pytest.approx(-1.0 / K, rel=1e-6) and abs(v) < 1e-8


def test_a_switch_with_event_indicators_makes_and_breaks_at_its_travel(me_toys):
    """The Boolean contact of the switch toy changes only in event mode, found by its event
    indicators: driven by a slow force ramp (0 -> 1.6 N -> 0 over 0.8 s), it closes where the
    travel reaches x_make = 2 mm and opens where it falls to x_break = 1.2 mm, each at most one
    0.1 ms RK4 step after the crossing of the integrated travel, and the master counts the two
    events."""
    h = 1e-4
    n = 8000
    t = np.arange(n) * h
    force = 1.6 * np.minimum(t, 0.8 - t).clip(0) / 0.4
    travel, closed = [], []
    with Slave(me_toys["switch"], "b") as b:
        b.start()
        assert type(b) is me_toys.cls
        pin, pout, pxb = b.port(["f_contact", "s_finger"]), b.port(["s_cap"]), b.typed_port(["x_b"])
        for k in range(n):
            b.set(pin, (force[k], 0.01))
            b.do_step(t[k], h)
            travel.append(-float(b.get(pout)[0]))
            closed.append(b.get_typed(pxb)[0] == 1.0)
        events = b.events
    travel, closed, t_end = np.array(travel), np.array(closed), t + h
    make = np.flatnonzero(closed)[0]
    brk = make + np.flatnonzero(~closed[make:])[0]
    first_over = np.flatnonzero(travel >= X_MAKE)[0]
    first_under = first_over + np.flatnonzero(travel[first_over:] <= X_BREAK)[0]
    assert make == first_over and brk == first_under  # seen at the end of the step that crosses
    assert t_end[make] - t_end[first_over] <= h and travel[make - 1] < X_MAKE <= travel[make]
    assert closed[make:brk].all() and not closed[:make].any() and not closed[brk:].any()
    assert events == 2
    # the hysteresis is the FMU's: between break and make travel the contact stays as it was
    between = (travel > X_BREAK) & (travel < X_MAKE)
    assert closed[between & (t_end > t_end[make])].any() and not closed[between & (t_end < t_end[make])].any()


def test_a_time_event_cuts_the_rk4_step_where_it_falls(me_toys):
    """The ME toy's spring doubles at t_stiffen = 50.03 ms, between two 0.1 ms steps, a time
    event it announces as nextEventTime: the master integrates up to it, handles it, and goes
    on, so a 1 N press follows the exact piecewise solution (scipy, rtol 1e-12) within 2e-9 m
    at every step, where taking the event at the end of its step instead would be 3e-8 m off
    (the premise, from the same reference); one event is counted, and the cap settles at the
    stiffer spring's -1 N / 2k."""
    from scipy.integrate import solve_ivp

    t_ev, h, n = 0.05003, 1e-4, 1500

    def exact(t_switch, t_out):
        def rhs(k):
            return lambda t, y: [y[1], (-1.0 - k * y[0] - 2.0 * y[1]) / M]
        a = solve_ivp(rhs(K), (0, t_switch), [0, 0], rtol=1e-12, atol=1e-15, dense_output=True)
        b = solve_ivp(rhs(2 * K), (t_switch, t_out[-1]), a.y[:, -1], rtol=1e-12, atol=1e-15, dense_output=True)
        return np.where(t_out < t_switch, a.sol(np.minimum(t_out, t_switch))[0], b.sol(np.maximum(t_out, t_switch))[0])

    t_end = (np.arange(n) + 1) * h
    ref, late = exact(t_ev, t_end), exact(0.0501, t_end)
    assert np.max(np.abs(late - ref)) > 3e-8
    s = []
    with Slave(me_toys["real"], "b") as b:
        b.start({"t_stiffen": t_ev})
        pin, pout = b.port(["f_contact", "s_finger"]), b.port(["s_cap"])
        for k in range(n):
            b.set(pin, (1.0, 0.01))
            b.do_step(k * h, h)
            s.append(float(b.get(pout)[0]))
        events = b.events
    assert np.max(np.abs(np.array(s) - ref)) < 2e-9
    assert events == 1
    assert s[-1] == pytest.approx(-1.0 / (2 * K), rel=1e-4)


def test_a_step_event_is_handled_and_an_endless_event_iteration_is_named(me_toys):
    """fmi2CompletedIntegratorStep (fmi3CompletedIntegratorStep) asks for event mode once at
    30 ms (a step event that changes nothing): the master handles it (one event) and the press
    is the one without it, bit for bit. An event iteration that never settles, or a time event
    announced at the current time (from 30 ms on), ends the step in one line."""
    def run(params):
        with Slave(me_toys["real"], "b") as b:
            b.start(params)
            pin, pout = b.port(["f_contact", "s_finger"]), b.port(["s_cap", "v_cap"])
            out = []
            for k in range(600):
                b.set(pin, (1.0, 0.01))
                b.do_step(k * 1e-4, 1e-4)
                out.append(b.get(pout).copy())
            return np.array(out), b.events

    plain, n0 = run({})
    stepped, n1 = run({"t_step_event": 0.03})
    assert (n0, n1) == (0, 1)
    np.testing.assert_array_equal(stepped, plain)
    with pytest.raises(FMUError) as e:
        run({"t_chatter": 0.03, "t_step_event": 0.03})
    assert f"did not settle in 100 calls of {me_toys.calls['new_discrete']}" in str(e.value)
    assert "\n" not in str(e.value)
    with pytest.raises(FMUError) as e:  # a time event announced at the current time would never be passed
        run({"t_past_event": 0.03, "t_step_event": 0.03})
    assert "next time event at or before the current time" in str(e.value) and "at t = 0.03" in str(e.value)


def test_a_switch_presses_like_the_real_transducer_within_one_sample(me_toys, fmu_dir):
    """The press of the switch toy makes where the Real toy's interpolated x_b reaches x_make,
    within the 1 ms at which a Boolean contact is recorded (fmus/README.md)."""
    real, _ = _press(fmu_dir, me_toys["real"])
    switch, _ = _press(fmu_dir, me_toys["switch"])
    ev_r = ActivationDetector(real["x_make"], real["x_break"]).events(real["t"], real["x_b"])
    ev_s = ActivationDetector(switch["x_make"], switch["x_break"]).events(switch["t"], switch["x_b"])
    assert ev_r and ev_s and ev_s[0][1] is not None
    assert 0 <= ev_s[0][0] - ev_r[0][0] <= 1e-3 + 1e-12
    np.testing.assert_allclose(switch["s_finger"], real["s_finger"], rtol=0, atol=1e-12)


def test_an_me_button_meets_the_contract_and_says_how_it_is_integrated(me_toys):
    for v, fmu in me_toys.items():
        assert validate_fmu(str(fmu)) == [], v
        assert check_button_file(fmu) == [], v
        notes = button_notes(describe(fmu))
        assert any(n.startswith("Model Exchange only: the master integrates it with fixed-step RK4 at 0.1 ms")
                   for n in notes), notes
    assert any("2 event indicators" in n for n in button_notes(describe(me_toys["switch"])))


# {get_dx}: fmi2GetDerivatives, or fmi3GetContinuousStateDerivatives (the ME_CALLS of the version)
@pytest.mark.parametrize("param, words", [("t_fail", "{get_dx}"),
                                          ("t_terminate", "asked to end the simulation")])
def test_a_failure_inside_the_integration_is_one_line_naming_the_call_and_time(me_toys, fmu_dir, param, words):
    """The ME toy fails its derivatives, or asks to terminate, from t = 0.2 s: the press stops
    with one line naming the FMU, the failing call (in its FMI version's name) and the time, and
    the instance is usable again for the next press (reset)."""
    words = words.format(**me_toys.calls)
    with pytest.raises(FMUError) as e:
        _press(fmu_dir, me_toys["real"], parameters={param: 0.2})
    msg = str(e.value)
    assert "\n" not in msg and words in msg and "Me_real.fmu" in msg and "t = 0.2" in msg, msg
    sim = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", me_toys["real"])
    try:
        n = 600
        u = np.where((np.arange(n) >= 50) & (np.arange(n) < 300), 0.5, 0.0)
        with pytest.raises(FMUError, match=words):
            sim.run(0.0, u, np.zeros(n), duration=0.6, parameters={param: 0.2})
        out = sim.run(0.0, u, np.zeros(n), duration=0.6)  # the same instance, after fmi2Reset / fmi3Reset
        assert np.all(np.isfinite(out["s_finger"])) and out["x_b"].max() > X_MAKE
    finally:
        sim.close()


def test_an_unstable_rk4_step_is_named(me_toys):
    """A button too stiff for the 0.1 ms RK4 step (k 1e8 N/m on a 10 g cap: omega h = 10, past
    RK4's stability limit of 2.8) blows up within a few hundred steps: one line saying the state
    became non-finite and what to change, not a NaN carried on."""
    assert (1e8 / M) ** 0.5 * 1e-4 > 2.8
    with Slave(me_toys["real"], "b") as b:
        b.start({"k": 1e8})
        pin = b.port(["f_contact", "s_finger"])
        with pytest.raises(FMUError) as e:
            for k in range(2000):
                b.set(pin, (1.0, 0.01))
                b.do_step(k * 1e-4, 1e-4)
    msg = str(e.value)
    assert "became NaN or infinite" in msg and "RK4 step (0.1 ms)" in msg and "--set me_step" in msg and "\n" not in msg, msg


def test_check_button_and_train_take_a_model_exchange_fmu(me_toys, fmu_dir, tmp_path):
    """The CLI, as a user runs it: check-button says the FMU is Model Exchange and how it is
    integrated, then presses it (makes and releases); train learns on it and writes its result."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]), PYNEUROMECH_FMU_DIR=str(fmu_dir),
               PYNEUROMECH_NO_BUILD="1")

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "pyneuromech.cli", *map(str, args)], env=env, cwd=tmp_path,
                              capture_output=True, text=True, timeout=300)

    r = cli("check-button", me_toys["switch"])
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"(FMI {me_toys.fmi_version} model exchange)" in r.stdout and "2 event indicators" in r.stdout
    assert "activates at" in r.stdout and "releases at" in r.stdout and "Traceback" not in r.stderr
    r = cli("train", "--button-fmu", me_toys["real"], "--trials", 2, "--set", "test_presses=3", "--out", "me",
            "--no-animations")
    assert r.returncode == 0, r.stdout + r.stderr
    res = json.loads((tmp_path / "me" / "result.json").read_text())
    assert res["trials"] == 2 and 0.0 <= res["activation_success"] <= 1.0 and res["peak_muscle_force_n"] > 0


@pytest.mark.parametrize("h", [0.0, -1e-4, float("nan")])
def test_a_step_that_is_no_step_is_refused(me_toys, h):
    with Slave(me_toys["real"], "b") as b:
        b.start()
        with pytest.raises(FMUError, match="not a positive number of RK4 steps"):
            b.do_step(0.0, h)


def test_a_stiff_button_presses_with_a_smaller_rk4_step(me_toys, fmu_dir, tmp_path):
    """The same 1e8 N/m toy with me_step = 1 us (omega h = 0.1): the coupled press runs, the cap
    deflects by the quasi-static contact force over k within 1 % once it is pressed (it barely
    moves, as a touch surface), and the train CLI takes the step as --set me_step, its
    exercise press included; a step above 1 ms is refused in one line."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    from pyneuromech.protocol import ProtocolError, Settings

    n = 600
    u = np.where((np.arange(n) >= 50) & (np.arange(n) < 300), 0.5, 0.0)
    sim = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", me_toys["real"], me_step=1e-6)
    try:
        out = sim.run(0.0, u, np.zeros(n), duration=0.6, parameters={"k": 1e8})
    finally:
        sim.close()
    pressed = out["f_contact"] > 0.5
    assert pressed.sum() > 50
    np.testing.assert_allclose(out["s_cap"][pressed], -out["f_contact"][pressed] / 1e8, rtol=0.01)
    with pytest.raises(ProtocolError, match="me_step"):
        Settings(me_step=2e-3)
    with pytest.raises(ProtocolError, match="RK4 steps per press"):
        Settings(me_step=1e-9)
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]), PYNEUROMECH_FMU_DIR=str(fmu_dir),
               PYNEUROMECH_NO_BUILD="1")
    r = subprocess.run([sys.executable, "-m", "pyneuromech.cli", "train", "--button-fmu", str(me_toys["real"]),
                        "--trials", "1", "--set", "test_presses=2", "--set", "model.k=1e8", "--set", "me_step=1e-6",
                        "--out", "stiff", "--no-animations"], env=env, cwd=tmp_path, capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert json.loads((tmp_path / "stiff" / "result.json").read_text())["settings"]["me_step"] == 1e-6


def test_the_fmi3_and_fmi2_model_exchange_toys_press_alike_events_and_all(fmu_dir, tmp_path):
    """One C model behind two FMI versions (me_button.c, and me_button3.c around it): the switch
    toys press alike through the C loop and the Python loop, every signal bit for bit, with a
    time event inside the press (t_stiffen, announced by fmi3UpdateDiscreteStates' nextEventTime
    and cutting the RK4 step there), a step event (fmi3CompletedIntegratorStep's enterEventMode)
    and the make and the break found by the FMI 3.0 toy's event indicators; each toy handles the
    same four events. Without the time event the press is another one (the premise)."""
    toys = {ver: build_me_button(tmp_path / f"Me{ver[0]}_switch.fmu", "switch", fmi_version=ver)
            for ver in ("2.0", "3.0")}
    n = 600
    u = np.where((np.arange(n) >= 50) & (np.arange(n) < 300), 0.5, 0.0)
    events = {"t_stiffen": 0.20003, "t_step_event": 0.15}

    def press(fmu, native, parameters):
        sim = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", fmu, native=native)
        try:
            out = sim.run(0.0, u, np.zeros(n), duration=0.6, parameters=parameters)
            return out, type(sim.button), sim.button.events
        finally:
            sim.close()

    for native in (None, False):
        ref, cls2, n2 = press(toys["2.0"], native, events)
        out, cls3, n3 = press(toys["3.0"], native, events)
        assert (cls2, cls3) == (SlaveME, SlaveME3)
        for name in SIGNALS:
            np.testing.assert_array_equal(out[name], ref[name], err_msg=f"{name}, native={native}")
        assert n3 == n2 == 4, (n2, n3, native)  # make, break, the time event, the step event
        ev = ActivationDetector(out["x_make"], out["x_break"]).events(out["t"], out["x_b"])
        assert ev and ev[0][1] is not None and ev[0][0] < events["t_stiffen"] < ev[0][1]
    plain, _, n0 = press(toys["3.0"], None, {})
    assert n0 == 2 and not np.array_equal(plain["s_cap"], out["s_cap"])


def _stop_reference(t_out: np.ndarray, force: float = 1.0):
    """The stop toy's s_cap at the times t_out under a constant force from rest, exact:
    scipy's DOP853 (rtol 1e-12, atol 1e-15) segment by segment, each segment ended by the
    crossing of the travel through x_stop (a terminal event, in the direction that leaves the
    segment's side) and the next started there with on_stop switched. Returns (s_cap,
    crossing times)."""
    from scipy.integrate import solve_ivp

    def rhs(on):
        return lambda t, y: [y[1], (-force - K * y[0] - D * y[1] + (K_STOP * (-y[0] - X_STOP) if on else 0.0)) / M]

    def past_stop(t, y):
        return -y[0] - X_STOP

    t0, y0, on, segments, crossings = 0.0, [0.0, 0.0], False, [], []
    while True:
        past_stop.terminal, past_stop.direction = True, -1.0 if on else 1.0
        r = solve_ivp(rhs(on), (t0, t_out[-1]), y0, method="DOP853", rtol=1e-12, atol=1e-15, events=past_stop,
                      dense_output=True)
        assert r.success, r.message
        segments.append((t0, r.t[-1], r.sol))
        if r.status != 1:  # the end of t_out, not a crossing
            break
        t0, y0, on = r.t_events[0][0], r.y_events[0][0], not on
        crossings.append(t0)
    s = np.full(len(t_out), np.nan)
    for a, b, sol in segments:
        inside = (t_out >= a) & (t_out <= b)
        s[inside] = sol(t_out[inside])[0]
    assert np.isfinite(s).all()
    return s, np.array(crossings)


def _stop_press(fmu, locate: bool, h: float = 1e-4, me_step: float | None = None, duration: float = 0.2):
    """1 N on the stop toy from t = 0 through the Slave methods, communication step h: s_cap
    after every step, the events the master handled, and the times at which the toy changed
    on_stop (from its logEvents messages: the times of the events it was given)."""
    with Slave(fmu, "b", logging_on=True) as b:
        assert isinstance(b, SlaveME)
        if me_step is not None:
            b.set_step(me_step)
        b.locate_events = locate
        b.start()
        pin, pout = b.port(["f_contact", "s_finger"]), b.port(["s_cap"])
        s = []
        for k in range(int(round(duration / h))):
            b.set(pin, (1.0, 0.01))
            b.do_step(k * h, h)
            s.append(float(b.get(pout)[0]))
        said = [re.search(r"end stop (?:engaged|released) at t = (\S+)", m) for _, _, m in b.records]
        return np.array(s), b.events, np.array([float(m.group(1)) for m in said if m])


def test_an_end_stop_is_met_where_the_cap_reaches_it(me_toys):
    """The stop toy's end stop (1e5 N/m from 1.5 mm of travel) acts through on_stop, a relation
    frozen between events, as a Modelica tool exports `if travel > x_stop`: its force starts
    only at the event. 1 N from rest overshoots into the stop (damping ratio 0.5 on the 400
    N/m spring), bounces off it and on again, 21 crossings in 45 ms, and comes to rest on it.
    Against the exact piecewise solution (scipy, the switch at the exact crossings, both
    ways), sampled every 0.1 ms for 0.2 s:

    - located (the default), the press is within 1e-7 m at every sample (measured 2.4e-8 m,
      both FMI versions), and that is the RK4 error of the stiff stop (omega h = 0.32), not the
      event's: at half the RK4 step it falls to 1.3e-9 m (bound 5e-9), fourth order. The master
      handles one event per crossing (21), the first at the exact crossing time within 1e-10 s
      (measured 2e-12 s), every one within 5e-6 s (measured 1.1e-6 s: the RK4 phase drift on
      the stop, 6e-8 s at half the step);
    - taken at the end of its RK4 step (locate_events = False), the cap runs into the stop
      without its force for up to 0.1 ms: 2.3e-5 m off (asserted > 10 times the located
      error and > 1e-5 m), the first event late by less than one step (measured 99.6 us)."""
    h = 1e-4
    t = (np.arange(2000) + 1) * h
    ref, crossings = _stop_reference(t)
    assert len(crossings) == 21 and crossings[-1] < 0.05  # the premise: it bounces, then rests on the stop
    assert -ref[-1] == pytest.approx((1.0 + K_STOP * X_STOP) / (K + K_STOP), rel=1e-6)
    fmu = me_toys["stop"]

    s, events, times = _stop_press(fmu, True)
    err = np.max(np.abs(s - ref))
    assert err < 1e-7, err
    assert events == len(times) == len(crossings), (events, len(times))
    assert abs(times[0] - crossings[0]) < 1e-10, times[0] - crossings[0]
    assert np.max(np.abs(times - crossings)) < 5e-6
    s_half, events_half, _ = _stop_press(fmu, True, me_step=h / 2)
    assert np.max(np.abs(s_half - ref)) < 5e-9 and events_half == len(crossings)

    s_late, _, times_late = _stop_press(fmu, False)
    err_late = np.max(np.abs(s_late - ref))
    assert err_late > 10 * err and err_late > 1e-5, (err_late, err)
    assert 0 < times_late[0] - crossings[0] <= h


def test_a_located_event_does_not_depend_on_the_communication_step(me_toys):
    """The stop toy's 1 N press of 0.2 s with communication steps of 0.1 ms and 0.5 ms (five
    RK4 steps each): the events are located inside the RK4 steps, not at the communication
    points, so s_cap agrees at the common times within 1e-13 m (measured 2e-18 m: rounding),
    with the same 21 events."""
    s1, n1, _ = _stop_press(me_toys["stop"], True, h=1e-4)
    s5, n5, _ = _stop_press(me_toys["stop"], True, h=5e-4)
    assert len(s5) * 5 == len(s1)
    assert np.max(np.abs(s5 - s1[4::5])) < 1e-13
    assert n1 == n5 == 21


def test_the_stop_toy_presses_alike_through_both_loops(me_toys, fmu_dir):
    """The finger presses the stop toy onto its end stop (0.5 activation: 1.55 mm of travel, 8
    events): the C loop and the Python loop give the same press, every signal bit for bit and
    the same events, with the events located and without; located or not, the presses differ
    (the setting reaches both loops).

    (Its peak contact force does not tell the two apart: recorded every 1 ms through the
    finger pulp, it is the same within 1e-8 N, since the finger meets the stop slowly.)"""
    presses = {}
    for locate in (True, False):
        for native in (None, False):
            sim = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", me_toys["stop"], native=native)
            try:
                sim.button.locate_events = locate
                n = 600
                u = np.where((np.arange(n) >= 50) & (np.arange(n) < 300), 0.5, 0.0)
                presses[locate, native] = sim.run(0.0, u, np.zeros(n), duration=0.6), sim.button.events
            finally:
                sim.close()
        (c_out, c_events), (py_out, py_events) = presses[locate, None], presses[locate, False]
        for name in SIGNALS:
            np.testing.assert_array_equal(py_out[name], c_out[name], err_msg=f"{name}, locate={locate}")
        assert c_events == py_events > 2, (c_events, py_events)
        assert -c_out["s_cap"].min() > X_STOP
    assert not np.array_equal(presses[True, None][0]["s_cap"], presses[False, None][0]["s_cap"])


# -- the real toy's Enumeration parameter spring_law (1 linear, 2 stiffening) -------------------

def _held(fmu, parameters=None, force=1.0, n=3000, h=1e-4):
    """(s_cap, v_cap) every step of ``force`` held on the toy from rest through the Slave methods."""
    out = []
    with Slave(fmu, "b") as b:
        b.start(parameters)
        pin, pout = b.port(["f_contact", "s_finger"]), b.port(["s_cap", "v_cap"])
        for k in range(n):
            b.set(pin, (force, 0.01))
            b.do_step(k * h, h)
            out.append(tuple(b.get(pout)))
    return np.array(out)


def test_an_enumeration_parameter_sets_the_spring_law(me_toys):
    """spring_law is an FMI Enumeration (FMI 2.0: an <Enumeration> SimpleType, set with
    fmi2SetInteger; FMI 3.0: an EnumerationType, Int64-valued, set with fmi3SetInt64) that the
    master passes through `Slave.start`: 1 (linear) gives the default press bit for bit; 2
    (stiffening, k s (1 + (s / 2 mm)^2)) settles under 1 N at the root of that law, 1.5568 mm
    instead of 1 N / k = 2.5 mm (measured 4e-14 relative after 0.3 s), less travel under the
    same force, every step of the way."""
    from scipy.optimize import brentq

    from toy_me import X_REF

    md = describe(me_toys["real"])
    v = next(v for v in md.modelVariables if v.name == "spring_law")
    assert (v.type, v.causality, v.variability, v.start) == ("Enumeration", "parameter", "fixed", "1")
    assert [(i.name, i.value) for i in v.declaredType.items] == [("linear", "1"), ("stiffening", "2")]
    for other in ("switch", "stop"):
        assert "spring_law" not in {v.name for v in describe(me_toys[other]).modelVariables}
    default, linear, stiff = _held(me_toys["real"]), _held(me_toys["real"], {"spring_law": 1}), \
        _held(me_toys["real"], {"spring_law": 2})
    np.testing.assert_array_equal(linear, default)
    assert default[-1, 0] == pytest.approx(-1.0 / K, rel=1e-12)
    root = brentq(lambda x: K * x * (1 + (x / X_REF) ** 2) - 1.0, 0.0, 1.0 / K, xtol=1e-18, rtol=1e-15)
    assert root == pytest.approx(1.5568e-3, abs=1e-7)
    assert -stiff[-1, 0] == pytest.approx(root, rel=1e-12) and abs(stiff[-1, 1]) < 1e-8
    pressed = default[:, 0] < -1e-5
    assert np.all(-stiff[pressed, 0] < -default[pressed, 0])  # less travel wherever the cap has moved


def test_the_spring_law_reaches_the_coupled_press(me_toys, fmu_dir):
    """Through CoupledPress (the master's own path for a button FMU): spring_law 1 is the default
    press, every signal bit for bit; 2 presses the cap less deep under the finger."""
    ref, _ = _press(fmu_dir, me_toys["real"])
    lin, _ = _press(fmu_dir, me_toys["real"], parameters={"spring_law": 1})
    stiff, _ = _press(fmu_dir, me_toys["real"], parameters={"spring_law": 2})
    for name in SIGNALS:
        np.testing.assert_array_equal(lin[name], ref[name], err_msg=name)
    assert ref["x_b"].max() > X_MAKE and stiff["x_b"].max() < ref["x_b"].max()


@pytest.mark.parametrize("value", [3, 0, -1])
def test_a_spring_law_that_is_no_item_is_refused_in_one_line(me_toys, value):
    """A value that is no item of SpringLaw (1 = linear, 2 = stiffening) stops `start` with one
    line naming the parameter, the value and the items, before the FMU is asked (fmpy reads no
    min/max for an Enumeration without them: the master checks its declared type's items); a
    fraction is refused as not a whole number; the instance starts afterwards."""
    with Slave(me_toys["real"], "b") as b:
        n = len(b.records)
        with pytest.raises(FMUError) as e:
            b.start({"spring_law": value})
        msg = str(e.value)
        assert "\n" not in msg and f"parameter 'spring_law' = {value} is no item of its enumeration" in msg, msg
        assert "1 = linear, 2 = stiffening" in msg and len(b.records) == n, (msg, b.records[n:])
        with pytest.raises(FMUError, match=r"parameter 'spring_law' = 1\.5 is not a whole number") as e:
            b.start({"spring_law": 1.5})
        assert "\n" not in str(e.value) and len(b.records) == n  # refused before the FMU was asked
        b.start({"spring_law": 2})  # usable again


def test_the_toys_take_spring_law_with_its_own_calls_only(me_toys):
    """The FMU side, with fmpy alone: spring_law reads back what was set (fmi2GetInteger /
    fmi3GetInt64), is fixed after initialization, and the FMI 3.0 toy answers only vr 27 with
    fmi3GetInt64 / fmi3SetInt64 (every other Int64 call and an Int32 call on 27 are refused)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model
    from fmpy.fmi1 import FMICallException  # fmpy's error status of every FMI version
    from fmpy.fmi3 import FMU3Model

    fmu = str(me_toys["real"])
    md, d = read_model_description(fmu), extract(fmu)
    three = me_toys.fmi_version == "3.0"
    cls = FMU3Model if three else FMU2Model
    m = cls(guid=md.guid, unzipDirectory=d, modelIdentifier=md.modelExchange.modelIdentifier, instanceName="e")
    set_, get = (m.setInt64, m.getInt64) if three else (m.setInteger, m.getInteger)

    def init():
        m.enterInitializationMode() if three else (m.setupExperiment(startTime=0.0), m.enterInitializationMode())

    try:
        m.instantiate()
        set_([27], [2])
        init()
        assert list(get([27])) == [2]
        m.exitInitializationMode()
        assert list(get([27])) == [2]
        with pytest.raises(FMICallException):
            set_([27], [1])  # fixed: not after initialization
        refused = [lambda: set_([27], [3]), lambda: set_([0], [1])]
        if three:
            refused += [lambda: m.setInt32([27], [1]), lambda: m.getInt64([0]), lambda: m.getInt32([27])]
        for call in refused:
            m.reset()
            with pytest.raises(FMICallException):
                call()
        m.reset()
        init()
        assert list(get([27])) == [1]  # the start value after a reset
    finally:
        m.freeInstance()


def test_the_cli_lists_and_sets_spring_law(me_toys, fmu_dir, tmp_path):
    """`pyneuromech parameters --button-fmu TOY` lists spring_law as an Enumeration, and
    `press --button-fmu TOY --set model.spring_law=2` presses (the cap less deep than with 1);
    --set model.spring_law=3 is one line, no traceback."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]), PYNEUROMECH_FMU_DIR=str(fmu_dir),
               PYNEUROMECH_NO_BUILD="1")

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "pyneuromech.cli", *map(str, args)], env=env, cwd=tmp_path,
                              capture_output=True, text=True, timeout=300)

    r = cli("parameters", "--button-fmu", me_toys["real"])
    assert r.returncode == 0, r.stdout + r.stderr
    row = next((line for line in r.stdout.splitlines() if line.split()[:1] == ["spring_law"]), None)
    assert row is not None and row.split()[1:5] == ["1", "Enumeration", "1=linear", "2=stiffening"], r.stdout
    peak = {}
    for law in (1, 2):
        r = cli("press", "--button-fmu", me_toys["real"], "--set", f"model.spring_law={law}", "--out", f"p{law}",
                "--no-animations")
        assert r.returncode == 0 and "Traceback" not in r.stderr, r.stdout + r.stderr
        lines = [ln for ln in (tmp_path / f"p{law}" / "press_linear.csv").read_text().splitlines()
                 if not ln.startswith("#")]
        col = lines[0].split(",").index("x_b")
        peak[law] = max(float(ln.split(",")[col]) for ln in lines[1:])
    assert peak[2] < peak[1], peak
    r = cli("press", "--button-fmu", me_toys["real"], "--set", "model.spring_law=3", "--out", "p3",
            "--no-animations")
    err = r.stderr.strip()
    assert r.returncode == 2 and "Traceback" not in err and "\n" not in err and "spring_law" in err, err
    assert "is no item of its enumeration (1 = linear, 2 = stiffening)" in err, err
    assert not (tmp_path / "p3").exists() or not list((tmp_path / "p3").glob("*.csv"))  # refused before pressing


def _without_state_derivatives(text: str) -> str:
    """The model description with its ModelStructure's state derivatives deleted (FMI 2.0: the
    <Derivatives> block; FMI 3.0: every <ContinuousStateDerivative>), the variables as they were:
    der(cap.s) and der(cap.v) still declare themselves the derivatives of cap.s and cap.v."""
    out = re.sub(r"\s*<Derivatives>.*?</Derivatives>", "", text, flags=re.S)
    out = re.sub(r"\s*<ContinuousStateDerivative [^>]*/>", "", out)
    assert out != text
    return out


def test_an_me_button_whose_model_structure_lists_no_state_is_refused_in_one_line(me_toys, fmu_dir, tmp_path):
    """The ME toy without its listed state derivatives: fmpy counts the states by that listing,
    so the master would integrate none (with no state it calls no state function, so no runtime
    sees a wrong nx: the cap never moves, 'not activated', exit 0). check-button,
    the load of press / train / compare / sweep (check_button, CoupledPress) and the Slave itself
    refuse it, in one line that names the listing, the declared derivatives and what to do;
    `press` exits 2 with that line and no traceback."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    from pyneuromech.contract import check_button

    f = edited_copy(me_toys["real"], tmp_path / "NoStates.fmu", _without_state_derivatives)
    where = ("ModelStructure/ContinuousStateDerivative" if me_toys.fmi_version == "3.0"
             else "ModelStructure/Derivatives")
    said = f"whose {where} lists no state derivative"
    ours = [p for p in check_button_file(f) if said in p]
    assert len(ours) == 1, check_button_file(f)
    assert "der(cap.s), der(cap.v)" in ours[0] and "cap.s, cap.v" in ours[0] and "re-export" in ours[0], ours
    with pytest.raises(FMUError) as e:
        check_button(f, f.name)
    msg = str(e.value)
    assert msg.startswith("NoStates.fmu does not meet the button contract: ") and said in msg and "\n" not in msg
    with pytest.raises(FMUError, match=said):
        CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", f)
    with pytest.raises(FMUError, match=said):  # any Model Exchange FMU the master would integrate
        Slave(f)
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]), PYNEUROMECH_FMU_DIR=str(fmu_dir),
               PYNEUROMECH_NO_BUILD="1")
    r = subprocess.run([sys.executable, "-m", "pyneuromech.cli", "press", "--no-animations", "--button-fmu", str(f),
                        "--out", "p"], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    err = r.stderr.strip()
    assert r.returncode == 2 and "Traceback" not in err and "\n" not in err and said in err, r.stdout + err
    assert not (tmp_path / "p").exists() or not list((tmp_path / "p").glob("*.csv"))  # refused before pressing


def _v_cap_marked_as_derivative(text: str) -> str:
    """v_cap marked as the derivative of s_cap (which it is, though neither is a state): a
    derivative attribute on a variable its ModelStructure does not list as a state derivative,
    which tools write too and FMI allows."""
    import xml.etree.ElementTree as ET

    variables = list(ET.fromstring(text).find("ModelVariables"))
    if ET.fromstring(text).get("fmiVersion") == "3.0":  # by value reference
        ref = next(v.get("valueReference") for v in variables if v.get("name") == "s_cap")
        out = re.sub(r'(<Float64 name="v_cap"[^>]*?)\s*/>', rf'\1 derivative="{ref}"/>', text)
    else:  # by index
        ref = 1 + next(i for i, v in enumerate(variables) if v.get("name") == "s_cap")
        out = re.sub(r'(<ScalarVariable name="v_cap".*?<Real[^>]*?)\s*/>', rf'\1 derivative="{ref}"/>', text,
                     flags=re.S)
    assert out != text
    return out


def test_a_derivative_attribute_on_a_variable_that_is_no_state_is_no_problem(me_toys, fmu_dir, tmp_path):
    """Only a listing of no state derivative at all is refused: the toy with v_cap also marked as
    the derivative of s_cap (unlisted; its two states listed as before) passes fmpy's validation
    and the contract, and presses as the toy, bit for bit."""
    f = edited_copy(me_toys["real"], tmp_path / "MarkedVcap.fmu", _v_cap_marked_as_derivative)
    md = describe(f)
    assert next(v for v in md.modelVariables if v.name == "v_cap").derivative.name == "s_cap"
    assert validate_fmu(str(f)) == [] and check_button_file(f) == []
    ref, _ = _press(fmu_dir, me_toys["real"], duration=0.4)
    out, _ = _press(fmu_dir, f, duration=0.4)
    for name in SIGNALS:
        np.testing.assert_array_equal(out[name], ref[name], err_msg=name)
