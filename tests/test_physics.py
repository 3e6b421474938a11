"""Physics of the built FMUs against independent computations written here.

Every expectation is either a closed form or a scipy ``solve_ivp`` integration of the
equations of docs/DESIGN.md, written out again in this file (the ModelIR / CasADi functions
of the build are not used). Parameters are read from the FMUs' model descriptions (start
values), so a retuned Modelica parameter is followed; a changed *equation* fails here.

Drivers: the FMUs are stepped through ``pyneuromech.fmi.Slave`` with inputs held over each
communication step, as every FMI 2.0 co-simulation master does.
"""
from __future__ import annotations

import math
import re
from functools import lru_cache

import numpy as np
import pytest
from fmpy import read_model_description
from scipy.integrate import solve_ivp

from pyneuromech.cosim import CoupledPress, FusedPress
from pyneuromech.fmi import FMUError, Slave

START = {"Linear": 0.0, "Tactile": 0.0, "Touch": 0.03, "MidAir": 0.03}  # finger start heights, m
PHYSICAL = ("Linear", "Tactile", "Touch")
KEY_SWITCHES = ("Linear", "Tactile")  # a light cap rides on the pulp


# ------------------------------------------------------------------------------------ helpers

@lru_cache(maxsize=None)
def _params(path: str) -> dict[str, float]:
    md = read_model_description(path)
    return {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter" and v.start is not None}


def params(fmu) -> dict[str, float]:
    """Parameter start values of an FMU's model description."""
    return _params(str(fmu))


def table(fmu) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x_tab, f_press, f_release) of a table button, however many points it has."""
    p = params(fmu)
    n = max(int(m.group(1)) for k in p if (m := re.fullmatch(r"button\.x_tab\[(\d+)\]", k)))
    col = [np.array([p[f"button.{name}[{i}]"] for i in range(1, n + 1)]) for name in ("x_tab", "f_press", "f_release")]
    assert np.all(np.diff(col[0]) > 0) and col[0][0] == 0.0
    return col[0], col[1], col[2]


def step_slave(slave: Slave, inputs: list[str], outputs: list[str], u_of_k, n: int, h: float) -> np.ndarray:
    """n communication steps of h; inputs u_of_k(k, last outputs) held over step k.

    Returns the outputs after each step, row k+1 (row 0: after initialisation, with the inputs
    of step 0 set)."""
    pin, pout = slave.port(inputs), slave.port(outputs)
    y = slave.get(pout).copy()
    slave.set(pin, u_of_k(0, y))  # row 0 with the first inputs, not the default input values
    y = slave.get(pout).copy()
    rows = [y]
    for k in range(n):
        slave.set(pin, u_of_k(k, y))
        slave.do_step(k * h, h)
        y = slave.get(pout).copy()
        rows.append(y)
    return np.array(rows)


def pulse(n: int, dt: float, onset: float, duration: float, amplitude: float) -> np.ndarray:
    k = np.arange(n)
    k0, k1 = round(onset / dt), round((onset + duration) / dt)
    return np.where((k >= k0) & (k < k1), amplitude, 0.0)


# ------------------------------------------------------------------------------------ finger

def finger_mass(p: dict[str, float]) -> float:
    """DESIGN.md §2: rigid cylinder, m = rho pi r^2 L."""
    return p["rho"] * math.pi * p["radius"] ** 2 * p["length"]


def test_finger_free_fall(fmu_dir):
    """g = 9.81, no drive, the surface 1 m below: s = s0 - g t^2 / 2, v = -g t (RK4 is exact on
    this polynomial; tolerance 1e-12 m for 0.3 s), and no contact."""
    fmu = fmu_dir / "Finger.fmu"
    g, s0, h, n = 9.81, 0.02, 1e-3, 300
    with Slave(fmu) as sl:
        sl.start({"g": g, "s_start": s0})
        y = step_slave(sl, ["f_drive", "s_cap", "v_cap"], ["s_finger", "v_finger", "f_contact", "delta"],
                       lambda k, y: (0.0, -1.0, 0.0), n, h)
    t = np.arange(n + 1) * h
    assert np.max(np.abs(y[:, 0] - (s0 - 0.5 * g * t**2))) < 1e-12
    assert np.max(np.abs(y[:, 1] + g * t)) < 1e-12
    assert np.all(y[:, 2] == 0.0) and np.all(y[:, 3] == 0.0)


def serina_contact(delta: float, ddelta: float, k0: float, km: float, cf: float) -> float:
    """DESIGN.md §2: f = max(0, (k0/km)(exp(km delta) - 1) + c_f d(delta)/dt) if delta > 0, else 0."""
    if delta <= 0.0:
        return 0.0
    return max(0.0, k0 / km * math.expm1(km * delta) + cf * ddelta)


@pytest.mark.parametrize("f_drive", [-0.5, -2.0])
def test_finger_spring_oscillation_on_a_fixed_surface(fmu_dir, f_drive):
    """The finger starts touching a fixed surface (s_cap = v_cap = 0) and is pushed into it with a
    constant force: a damped oscillation of the pulp spring about the static compression.

    Against solve_ivp (DOP853, rtol 1e-11) of m v' = f_drive + f_contact(delta, delta') with the
    Serina law written above (k0, k_m, c_f, m from the FMU's parameters), and against the closed
    form of the static compression delta_eq = ln(1 + k_m |f_drive| / k0) / k_m.

    The FMU's fixed-step RK4 (0.1 ms) is second order here, not fourth: the damping term makes
    f_contact jump from 0 to c_f |v| when delta crosses 0 with a velocity (DESIGN.md §2), and the
    RK4 stages of the first step sample that edge. Measured: max |ds| = 4.4e-8 / 1.5e-7 m
    (f_drive = -0.5 / -2 N; amplitude 1.2 / 2.5 mm), falling 4.0x per halving of _internalStep.
    Asserted: |ds| < 2e-7 m, |dv| < 2e-4 m/s, |df| < 5e-4 N, error ratio > 3.5 when the
    internal step halves (the FMU converges to the independent solution), and delta at rest
    = delta_eq within 1e-4.
    """
    fmu = fmu_dir / "Finger.fmu"
    p = params(fmu)
    k0, km, cf, m = p["k0"], p["k_m"], p["c_f"], finger_mass(p)
    # rho pi r^2 L = 9.098 g (DESIGN.md §2 and the Modelica comment round it to "9.12 g")
    assert m == pytest.approx(9.098e-3, rel=1e-3)
    h, n = 1e-4, 3000
    t = np.arange(n + 1) * h

    def rhs(_t, x):
        s, v = x
        return [v, (f_drive + serina_contact(0.0 - s, 0.0 - v, k0, km, cf)) / m]

    sol = solve_ivp(rhs, (0.0, t[-1]), [0.0, 0.0], method="DOP853", t_eval=t, rtol=1e-11, atol=1e-14,
                    max_step=5e-4)
    assert sol.success

    def fmu_run(internal_step):
        with Slave(fmu) as sl:
            sl.start({"s_start": 0.0, "g": 0.0, "_internalStep": internal_step})
            y = step_slave(sl, ["f_drive", "s_cap", "v_cap"], ["s_finger", "v_finger", "f_contact", "delta"],
                           lambda k, y: (f_drive, 0.0, 0.0), n, h)
            assert sl.get(sl.port(["finger.m"]))[0] == pytest.approx(m, rel=1e-12)
        return y

    y = fmu_run(p["_internalStep"])
    assert p["_internalStep"] == 1e-4
    err = np.max(np.abs(y[:, 0] - sol.y[0]))
    assert err < 2e-7
    assert np.max(np.abs(y[:, 1] - sol.y[1])) < 2e-4
    f_ref = np.array([serina_contact(-s, -v, k0, km, cf) for s, v in sol.y.T])
    assert np.max(np.abs(y[:, 2] - f_ref)) < 5e-4
    err_half = np.max(np.abs(fmu_run(p["_internalStep"] / 2)[:, 0] - sol.y[0]))
    assert err / err_half > 3.5
    # it oscillates: overshoot past the static compression, then settles there
    d_eq = math.log1p(km * abs(f_drive) / k0) / km
    assert np.max(y[:, 3]) > 1.3 * d_eq
    assert y[-1, 3] == pytest.approx(d_eq, rel=1e-4)
    assert y[-1, 2] == pytest.approx(abs(f_drive), rel=1e-3)
    crossings = np.sum(np.diff(np.sign(y[:, 3] - d_eq)) != 0)
    assert crossings >= 4


# ------------------------------------------------------------------------------------ contact sign

def _aggressive(amplitude: float, n: int, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Agonist pulse, then a full antagonist pulse that tears the finger off the surface."""
    return pulse(n, dt, 0.02, 0.10, amplitude), pulse(n, dt, 0.12, 0.08, 1.0)


@pytest.mark.parametrize("kind", list(START))
def test_contact_force_never_negative(fmu_dir, kind):
    """Aggressive presses (agonist 0.2 .. 1.0, then a full antagonist pull) of each fused press:
    f_contact >= 0 and delta >= 0 at every 0.1 ms sample; the physical buttons are touched and
    left again (touch: from 0.5 on; a 0.2 pulse does not bring the finger down 30 mm against
    the agonist's passive element), including samples where the pulp is still compressed but
    the clipped law gives 0 (it would pull); the mid-air button never has a contact force."""
    duration, h = 0.35, 1e-4
    press = FusedPress(fmu_dir / f"{kind}Press.fmu")
    try:
        for amp in (0.2, 0.5, 1.0):
            u_ag, u_an = _aggressive(amp, int(duration / 1e-3))
            r = press.run(START[kind], u_ag, u_an, duration=duration, h=h)
            assert np.min(r["f_contact"]) >= 0.0 and np.min(r["delta"]) >= 0.0, (kind, amp)
            reaches = kind in ("Linear", "Tactile") or amp >= 0.5  # 0.2 stops short of a surface 30 mm down
            if kind in PHYSICAL and reaches:
                assert np.max(r["f_contact"]) > 0.1, (kind, amp)
                touched = np.nonzero(r["f_contact"] > 0)[0]
                assert np.any(r["f_contact"][touched[0]:] == 0.0), (kind, amp)  # lifted off again
                # torn off faster than the pulp recovers: compressed, yet no (pulling) force
                assert np.any((r["delta"] > 0) & (r["f_contact"] == 0.0)), (kind, amp)
            if kind == "MidAir":
                assert np.all(r["f_contact"] == 0.0) and np.all(r["delta"] == 0.0), amp
                assert np.all(r["s_cap"] == params(fmu_dir / "MidAirPress.fmu")["button.s_far"])
                if reaches:
                    assert np.max(r["x_b"]) > 0.03  # the fingertip travelled past the activation plane
    finally:
        press.close()


def test_midair_coupled_path_has_no_contact(fmu_dir):
    duration = 0.3
    cp = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", fmu_dir / "MidAirButton.fmu")
    try:
        for amp in (0.5, 1.0):
            u_ag, u_an = _aggressive(amp, int(duration / 1e-3))
            r = cp.run(START["MidAir"], u_ag, u_an, duration=duration, h=1e-4, record_every=1)
            assert np.all(r["f_contact"] == 0.0) and np.all(r["delta"] == 0.0)
            assert np.all(r["s_cap"] <= -0.5) and np.all(r["v_cap"] == 0.0)
            assert np.max(r["x_b"]) > 0.03
    finally:
        cp.close()


# ------------------------------------------------------------------------------------ buttons

def quasi_static_press(fmu, x_max: float = 4.3e-3, speed: float = 0.01, h: float = 1e-4,
                       k_drive: float = 5e3, c_drive: float = 2.0) -> dict[str, np.ndarray]:
    """Drive the cap's travel quasi-statically down to x_max and back at ``speed``.

    The test plays a stiff virtual finger: f_contact = max(0, k (x_cmd - x) + c (v_cmd - xdot)),
    k = 5 kN/m (13x the steepest negative slope of any table, so the tactile snap region is
    traced instead of jumped), so the force read at each step is the static spring force plus
    c_cap * speed (1 mN) and inertia. Returns time, travel x, applied force and phase (+1 down).
    """
    n = int(round(2 * x_max / speed / h))
    t_turn = x_max / speed
    rec = np.empty((n, 4))
    with Slave(fmu) as sl:
        sl.start()
        pin, pout = sl.port(["f_contact", "s_finger"]), sl.port(["s_cap", "v_cap"])
        for k in range(n):
            t = k * h
            down = t < t_turn
            x_cmd = speed * t if down else speed * (2 * t_turn - t)
            v_cmd = speed if down else -speed
            s, v = sl.get(pout)
            f = max(0.0, k_drive * (x_cmd - (-s)) + c_drive * (v_cmd - (-v)))
            sl.set(pin, (f, -x_cmd))
            sl.do_step(t, h)
            rec[k] = (t, -s, f, 1.0 if down else -1.0)
    return {"t": rec[:, 0], "x": rec[:, 1], "f": rec[:, 2], "phase": rec[:, 3]}


def branch(r: dict, phase: float, lo: float = 1e-4, hi: float = 3.9e-3) -> tuple[np.ndarray, np.ndarray]:
    m = (r["phase"] == phase) & (r["x"] > lo) & (r["x"] < hi)
    order = np.argsort(r["x"][m])
    return r["x"][m][order], r["f"][m][order]


@pytest.mark.parametrize("kind", ["Linear", "Tactile"])
def test_static_fd_curve_of_table_buttons(fmu_dir, kind):
    """Pressing the button FMU slowly (10 mm/s, 4.3 mm and back) reproduces the FD table of its
    own parameters: press branch on the way down, release branch on the way up, within 5 mN
    (measured ~1 mN = c_cap * speed; 3.6 mN in the tactile snap); press above release everywhere
    (hysteresis); bottom-out at 4.0 mm (+ < 0.05 mm under ~1.4 N)."""
    fmu = fmu_dir / f"{kind}Button.fmu"
    x_tab, f_press, f_release = table(fmu)
    p = params(fmu)
    r = quasi_static_press(fmu)
    xp, fp = branch(r, +1.0)
    xr, fr = branch(r, -1.0)
    assert len(xp) > 3000 and len(xr) > 3000
    assert np.max(np.abs(fp - np.interp(xp, x_tab, f_press))) < 5e-3
    assert np.max(np.abs(fr - np.interp(xr, x_tab, f_release))) < 5e-3
    # hysteresis: the measured press branch lies above the measured release branch
    grid = np.linspace(2e-4, 3.8e-3, 200)
    gap = np.interp(grid, xp, fp) - np.interp(grid, xr, fr)
    assert np.min(gap) > 0.02
    assert np.max(np.abs(gap - (np.interp(grid, x_tab, f_press) - np.interp(grid, x_tab, f_release)))) < 1e-2
    # bottom-out: the stop at x_bottom carries the extra force of the virtual finger
    x_bottom = p["button.x_bottom"]
    assert x_bottom == pytest.approx(4.0e-3)
    i = np.argmax(r["x"])
    assert x_bottom < r["x"][i] < x_bottom + 5e-5
    assert r["f"][i] > f_press[-1] + 0.5
    # released: back at rest, no force
    assert abs(r["x"][-1]) < 5e-5


def test_tactile_snap(fmu_dir):
    """MX-Blue-like: on the press branch the force peaks near 1.75 mm, then drops by more than 20 %
    (table: (0.645 - 0.47)/0.645 = 27 %) before it rises again towards the bottom."""
    fmu = fmu_dir / "TactileButton.fmu"
    x_tab, f_press, _ = table(fmu)
    xp, fp = branch(quasi_static_press(fmu), +1.0)
    sel = (xp > 1e-3) & (xp < 2.2e-3)
    ip = np.argmax(np.where(sel, fp, -np.inf))
    F_peak, x_peak = fp[ip], xp[ip]
    after = (xp > x_peak) & (xp < 3.0e-3)
    F_min = np.min(fp[after])
    x_min = xp[after][np.argmin(fp[after])]
    drop = (F_peak - F_min) / F_peak
    assert drop > 0.20
    i_tab = int(np.argmax(np.where((x_tab > 1e-3) & (x_tab < 2.2e-3), f_press, -np.inf)))
    after_tab = (x_tab > x_tab[i_tab]) & (x_tab < 3.0e-3)
    drop_tab = (f_press[i_tab] - np.min(f_press[after_tab])) / f_press[i_tab]
    assert drop == pytest.approx(drop_tab, abs=0.01)
    assert x_peak == pytest.approx(x_tab[i_tab], abs=5e-5)
    assert 1.5e-3 < x_peak < 2.0e-3 and x_min > x_peak
    assert np.interp(3.5e-3, xp, fp) > F_min + 0.05  # rises again


def test_touch_surface_fd_and_contact_area(fmu_dir):
    """Touch: a slow, smooth force excursion 0 -> 5 N -> 0 on the near-rigid surface moves it by
    the table's travel (1e5 N/m: 50 um at 5 N) on the way down and the same on the way up (no
    hysteresis): x = table^-1(f - c_cap dx/dt) within 0.2 % of the peak travel (measured 0.04 %;
    1.8e-7 m = 0.35 % without the damping term); the contact-area
    transducer is exactly pi (2 R delta - delta^2), delta = s_cap - s_finger limited to [0, R]."""
    fmu = fmu_dir / "TouchButton.fmu"
    x_tab, f_press, f_release = table(fmu)
    assert np.array_equal(f_press, f_release)
    p = params(fmu)
    R, c_cap = p["button.R"], p["button.c_cap"]
    h, n = 1e-4, 4000

    def frac(k):
        return 0.5 * (1.0 - math.cos(2.0 * math.pi * k / n))  # 0 -> 1 -> 0, smooth at both ends

    rows = []
    with Slave(fmu) as sl:
        sl.start()
        pin, pout = sl.port(["f_contact", "s_finger"]), sl.port(["s_cap", "v_cap", "x_b"])
        y = sl.get(pout).copy()
        for k in range(n):
            depth = 9e-3 * frac(k) - 1e-3  # from 1 mm above the surface to 8 mm (> R) into it
            f, s_f = 5.0 * frac(k), y[0] - depth
            sl.set(pin, (f, s_f))
            sl.do_step(k * h, h)
            y = sl.get(pout).copy()
            rows.append((f, s_f, *y))
    f, s_f, s_cap, v_cap, x_b = np.array(rows).T
    x, xdot = -s_cap, -v_cap
    x_expected = np.interp(f - c_cap * xdot, f_press, x_tab)
    assert np.max(x) == pytest.approx(5.0 / (f_press[1] / x_tab[1]), rel=1e-2)
    assert np.max(np.abs(x - x_expected)) < 2e-3 * np.max(x)
    d = np.clip(s_cap - s_f, 0.0, R)
    assert np.max(np.abs(x_b - math.pi * (2 * R * d - d**2))) < 1e-12 * math.pi * R**2
    assert np.any(s_cap - s_f > R) and np.max(x_b) == pytest.approx(math.pi * R**2, rel=1e-12)
    assert np.any(s_cap - s_f < 0) and np.min(x_b) == 0.0


def test_midair_button_has_no_surface(fmu_dir):
    fmu = fmu_dir / "MidAirButton.fmu"
    p = params(fmu)
    h, n = 1e-3, 200
    with Slave(fmu) as sl:
        sl.start({"s_finger_start": 0.025})
        y = step_slave(sl, ["f_contact", "s_finger"], ["s_cap", "v_cap", "x_b"],
                       lambda k, y: (2.0, 0.025 - 2e-4 * k), n, h)
    assert np.all(y[:, 0] == p["button.s_far"]) and np.all(y[:, 1] == 0.0)
    assert np.allclose(y[1:, 2], 2e-4 * np.arange(n), rtol=0, atol=1e-15)


# ------------------------------------------------------------------------------------ muscle

def muscle(fmu_dir):
    fmu = fmu_dir / "HillMuscle.fmu"
    return fmu, params(fmu)


def activation_ivp(u: np.ndarray, h: float, w: float, zeta: float) -> np.ndarray:
    """y'' = w^2 (u - y) - 2 zeta w y', u piecewise constant on steps of h; y at the step ends."""
    y = np.zeros((len(u) + 1, 2))
    edges = np.r_[0, np.nonzero(np.diff(u))[0] + 1, len(u)]
    state = [0.0, 0.0]
    for a, b in zip(edges[:-1], edges[1:]):
        uc = min(1.0, max(0.0, u[a]))
        sol = solve_ivp(lambda _t, x: [x[1], w * w * (uc - x[0]) - 2 * zeta * w * x[1]], (a * h, b * h), state,
                        t_eval=np.arange(a + 1, b + 1) * h, method="DOP853", rtol=1e-12, atol=1e-14)
        y[a + 1:b + 1] = sol.y.T
        state = sol.y[:, -1]
    return y[:, 0]


def test_muscle_activation_pulse_isometric(fmu_dir):
    """Isometric (l = L0, ldot = 0) with a 0.2 s excitation pulse of 0.5: a(t) is the 4 Hz,
    zeta = 0.5 filter of solve_ivp (within 1e-9), rises during the pulse (peak overshoot
    exp(-pi zeta / sqrt(1 - zeta^2)) = 16.3 % at t_p = pi / w_d = 0.144 s) and decays to 0 after
    it; the force is a k_max (L0 - l_m) (passive element at rest), f_c the same."""
    fmu, p = muscle(fmu_dir)
    w, zeta, L0 = 2 * math.pi * p["f_n"], p["zeta"], p["L0"]
    assert p["f_n"] == 4.0 and zeta == 0.5
    h, n, A, on, dur = 1e-3, 600, 0.5, 0.05, 0.2
    u = pulse(n, h, on, dur, A)
    with Slave(fmu) as sl:
        sl.start()
        y = step_slave(sl, ["u", "l", "ldot"], ["a", "f", "f_c"], lambda k, y: (u[k], L0, 0.0), n, h)
    a, f, fc = y.T
    y_ref = activation_ivp(u, h, w, zeta)
    assert np.max(np.abs(a - np.clip(y_ref, 0, 1))) < 1e-9
    F_l = p["k_max"] * (L0 - p["l_m"])
    assert np.max(np.abs(f - a * F_l)) < 1e-12 and np.max(np.abs(fc - a * F_l)) < 1e-12
    t = np.arange(n + 1) * h
    k_on, k_off = round(on / h), round((on + dur) / h)
    assert np.all(a[: k_on + 1] == 0.0)
    assert np.all(np.diff(a[k_on:k_on + 140]) > 0)  # rising
    k_peak = k_on + int(np.argmax(a[k_on:k_off + 1]))
    wd = w * math.sqrt(1 - zeta**2)
    assert t[k_peak] - on == pytest.approx(math.pi / wd, abs=1.5e-3)
    assert a[k_peak] == pytest.approx(A * (1 + math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))), rel=1e-3)
    # closed-form step response at the end of the pulse, A (1 - exp(-zeta w t) sin(w_d t + acos zeta) / sqrt(1 - zeta^2))
    T = dur
    y_end = A * (1 - math.exp(-zeta * w * T) * math.sin(wd * T + math.acos(zeta)) / math.sqrt(1 - zeta**2))
    assert a[k_off] == pytest.approx(y_end, rel=1e-6)
    assert a[k_off] == pytest.approx(A, rel=0.1)  # nearly settled
    assert np.all(np.diff(a[k_off + 1:k_off + 120]) <= 0)  # decaying (clamped at 0 in the undershoot)
    assert np.max(a[k_off + 150:]) < 0.05 * A
    assert np.min(a) >= 0.0


def test_muscle_frequency_response(fmu_dir):
    """Small sinusoidal excitation 0.5 + 0.2 sin(2 pi f t) (inside [0, 1], so no clamping):
    the steady-state gain of a is |H(j w)| = w_n^2 / sqrt((w_n^2 - w^2)^2 + (2 zeta w_n w)^2) within
    0.2 % at 1 .. 10 Hz (measured <= 0.06 %), the phase is -90 deg at f_n = 4 Hz (within 2 deg;
    the zero-order hold of the 1 ms step adds 0.7 deg), and the gain peaks at f_n sqrt(1 - 2 zeta^2) = 2.83 Hz
    (|H| = 1.155), not at f_n itself: with zeta = 0.5 the 4 Hz gain is 1.0, below the 1 Hz gain 1.03."""
    fmu, p = muscle(fmu_dir)
    wn, zeta = 2 * math.pi * p["f_n"], p["zeta"]
    f_peak = p["f_n"] * math.sqrt(1 - 2 * zeta**2)
    freqs = [1.0, 2.0, f_peak, 4.0, 6.0, 10.0]
    h, n = 1e-3, 3000
    t_start = 1.0  # transients decay as exp(-zeta w_n t): 4e-6 after 1 s
    gains, phases = [], []
    with Slave(fmu) as sl:
        for fr in freqs:
            sl.start()
            tk = np.arange(n) * h
            u = 0.5 + 0.2 * np.sin(2 * math.pi * fr * tk)
            a = step_slave(sl, ["u", "l", "ldot"], ["a"], lambda k, y: (u[k], p["L0"], 0.0), n, h)[:, 0]
            t = np.arange(n + 1) * h
            periods = math.floor((t[-1] - t_start) * fr)
            m = (t >= t_start) & (t <= t_start + periods / fr + 1e-12)
            # a(t_k) against sin / cos at t_k; the hold of u over each step delays it by h/2
            X = np.column_stack([np.ones(m.sum()), np.sin(2 * math.pi * fr * t[m]), np.cos(2 * math.pi * fr * t[m])])
            c = np.linalg.lstsq(X, a[m], rcond=None)[0]
            gains.append(math.hypot(c[1], c[2]) / 0.2)
            phases.append(math.degrees(math.atan2(c[2], c[1])))
    for fr, g in zip(freqs, gains):
        w = 2 * math.pi * fr
        H = wn**2 / math.sqrt((wn**2 - w**2) ** 2 + (2 * zeta * wn * w) ** 2)
        assert g == pytest.approx(H, rel=2e-3), fr
    assert int(np.argmax(gains)) == freqs.index(f_peak)
    assert gains[freqs.index(f_peak)] == pytest.approx(1 / (2 * zeta * math.sqrt(1 - zeta**2)), rel=2e-3)
    assert phases[freqs.index(4.0)] == pytest.approx(-90.0, abs=2.0)
    assert gains[freqs.index(10.0)] < 0.2


def test_muscle_passive_element_eq4(fmu_dir):
    """Eq. 4 (DESIGN.md §3), zero excitation: shortened (l < L0) f = -f_p with
    f_p = max(0, k_s (exp(k_c e) - 1) + k_d de/dt), e = (L0 - l)/L0, k_s = sigma_p PCSA,
    k_d = 0.1 k_s; stretched (l > L0) f = 0 exactly (the parallel element only pushes)."""
    fmu, p = muscle(fmu_dir)
    L0, k_c = p["L0"], p["k_c"]
    k_s = p["muscle.sigma_p"] * p["PCSA"]
    assert k_s == pytest.approx(3.2)
    k_d = 0.1 * k_s
    cases = [(0.24, 0.0), (0.27, 0.0), (0.29, 0.0), (0.299, 0.0), (0.27, -0.1), (0.27, 0.05),
             (0.299, 1.0), (0.31, 0.0), (0.33, 0.0), (0.36, -0.2), (0.31, 5.0)]
    with Slave(fmu) as sl:
        sl.start()
        pin, pout = sl.port(["u", "l", "ldot"]), sl.port(["f", "f_c", "a"])
        for l, ldot in cases:
            sl.set(pin, (0.0, l, ldot))  # the outputs follow the inputs directly (no step needed)
            f, fc, a = sl.get(pout)
            e, edot = (L0 - l) / L0, -ldot / L0
            f_p = max(0.0, k_s * math.expm1(k_c * e) + k_d * edot)
            assert a == 0.0 and fc == 0.0
            assert f == pytest.approx(-f_p, rel=1e-12, abs=1e-15), (l, ldot)
            if l > L0:
                assert f == 0.0, (l, ldot)
            elif ldot <= 0:
                assert f < 0.0, (l, ldot)
    assert -k_s * math.expm1(k_c * 0.1) == pytest.approx(-2.6308, abs=1e-4)  # the 10 % shortening case


def test_muscle_contractile_element(fmu_dir):
    """Eq. 5 linearised (DESIGN.md §3): f_c = a max(0, k_max (l - l_m)) max(0, 1 + min(ldot, 0)/v_m),
    for the activation a the FMU reports, at lengths and velocities around the rest pose."""
    fmu, p = muscle(fmu_dir)
    with Slave(fmu) as sl:
        sl.start()
        pin, pout = sl.port(["u", "l", "ldot"]), sl.port(["f", "f_c", "a"])
        for k in range(150):  # activate
            sl.set(pin, (1.0, p["L0"], 0.0))
            sl.do_step(k * 1e-3, 1e-3)
        for l, ldot in [(0.3, 0.0), (0.25, 0.0), (0.21, 0.0), (0.19, 0.0), (0.3, -0.5), (0.3, -2.0), (0.3, 0.7)]:
            sl.set(pin, (1.0, l, ldot))
            f, fc, a = sl.get(pout)
            assert 0.5 < a <= 1.0
            expect = a * max(0.0, p["k_max"] * (l - p["l_m"])) * max(0.0, 1 + min(ldot, 0.0) / p["v_m"])
            assert fc == pytest.approx(expect, rel=1e-12, abs=1e-15), (l, ldot)


# ------------------------------------------------------------------------------------ fused vs coupled

FC_DURATION = 0.3


def _excitation(amplitude=0.5):
    n = int(FC_DURATION / 1e-3)
    return pulse(n, 1e-3, 0.02, 0.10, amplitude), np.zeros(n)


@lru_cache(maxsize=None)
def _fused(fmu_dir, kind):
    u_ag, u_an = _excitation()
    fp = FusedPress(fmu_dir / f"{kind}Press.fmu")
    try:
        return fp.run(START[kind], u_ag, u_an, duration=FC_DURATION, h=1e-4)
    finally:
        fp.close()


def _coupled(fmu_dir, kind, hs, interpolate=True):
    u_ag, u_an = _excitation()
    cp = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", fmu_dir / f"{kind}Button.fmu")
    try:
        assert cp.interpolating  # the project's Finger.fmu takes its inputs' derivatives
        return {h: cp.run(START[kind], u_ag, u_an, duration=FC_DURATION, h=h, record_every=1,
                          interpolate=interpolate) for h in hs}
    finally:
        cp.close()


def _on_grid(ref, r, h, name):
    stride = round(h / 1e-4)
    n = min(len(r["t"]), (len(ref["t"]) - 1) // stride + 1)
    return ref[name][::stride][:n], r[name][:n], r["t"][:n]


def _contact_events(ref, rate=500.0):
    """Times at which the fused contact force jumps (impact, bottom-out, lift-off): > rate N/s."""
    jumps = ref["t"][1:][np.abs(np.diff(ref["f_contact"])) > rate * 1e-4]
    events = []
    for t in jumps:
        if not events or t - events[-1] > 2e-3:
            events.append(t)
    return np.array(events)


@pytest.mark.parametrize("kind", list(START))
def test_fused_and_coupled_share_parameters(fmu_dir, kind):
    """The fused press and the separate FMUs carry the same physics: every button.*, finger.* and
    agonist.* / antagonist.* parameter of <kind>Press.fmu has the start value of the same
    parameter of <kind>Button.fmu / Finger.fmu / HillMuscle.fmu."""
    press = params(fmu_dir / f"{kind}Press.fmu")
    parts = {"button.": params(fmu_dir / f"{kind}Button.fmu"), "finger.": params(fmu_dir / "Finger.fmu"),
             "agonist.": params(fmu_dir / "HillMuscle.fmu"), "antagonist.": params(fmu_dir / "HillMuscle.fmu")}
    compared = 0
    for name, value in press.items():
        prefix = next((q for q in parts if name.startswith(q)), None)
        if prefix is None:
            continue
        other = parts[prefix]
        rest = name[len(prefix):]
        key = name if prefix == "button." else rest if rest in other else f"muscle.{rest}"
        assert key in other, name
        assert other[key] == value, name
        compared += 1
    assert compared >= (1 if kind == "MidAir" else 80)
    for name in ("x_make", "x_break"):
        assert press[name] == parts["button."][name]
    assert press["L0"] == parts["agonist."]["L0"] and press["g"] == parts["finger."]["g"]


@pytest.mark.parametrize("kind", list(START))
def test_fused_equals_coupled(fmu_dir, kind):
    """The fused press FMU (h = 1e-4) and the separate FMUs coupled by CoupledPress agree.

    Same excitation (agonist 0.5 from 20 ms for 100 ms) and start height. The master predicts
    the muscles' inputs at the end of each step and gives the finger its inputs' derivatives
    (the cap's position and velocity extrapolated within the step, the muscles' force
    interpolated; DESIGN.md §6). Where no light cap rides on the pulp (touch, mid-air) the
    coupling is second order: max |ds_finger| at h = 1e-4 is 1.6e-7 / 2.0e-7 m and grows
    more than 3x from 1e-4 to 2e-4. On the key switches the interpolated cap brings the
    pulp-cap error from 5.8e-5 / 5.0e-5 m (inputs held, first order: doubling with h) to
    6.3e-6 m (at 2e-4: 6.0e-6 / 1.2e-5 m), and 7.2e-5 / 5.1e-5 m at 1e-3 (linear / tactile).
    Tolerances at h = 1e-4 and 2e-4: 2e-5 m (physical); at 1e-4: 2e-6 m (touch,
    mid-air), held 1.5e-4 m; 0.05 N (f_ag); 0.15 N (f_contact, outside +-1 ms of the jumps:
    impact, bottom-out, lift-off), contact impulse within 0.5 %; s_cap, x_b, a_ag within 5 % of
    their range. From 2e-4 to 1e-4 the muscle-force error outside +-10 ms of the contact jumps
    must shrink at least 1.6x (key switches) or 3x (touch, mid-air, as their
    finger error), held inputs' finger error 1.6-2.5x on the key switches, and every button
    must stay within 0.1 mm of the fused path at h = 1e-3.
    """
    ref = _fused(fmu_dir, kind)
    runs = _coupled(fmu_dir, kind, (2e-4, 1e-4))
    events = _contact_events(ref)

    def away_from(t, events, window):
        m = np.ones(len(t), bool)
        for te in events:
            m &= np.abs(t - te) > window
        return m

    def errors(runs):
        err = {}
        for h, r in runs.items():
            a, b, t = _on_grid(ref, r, h, "s_finger")
            fa, fb, _ = _on_grid(ref, r, h, "f_ag")
            # the muscle force follows the finger velocity (F_v), which jumps at an impact and rings
            # with the touch surface (130 Hz, zeta 0.2) for a few ms: its order is measured 10 ms away
            err[h] = (np.max(np.abs(a - b)), np.max(np.abs(fa - fb)[away_from(t, events, 1e-2)]),
                      np.max(np.abs(fa - fb)))
        return err

    err = errors(runs)
    r = runs[1e-4]
    assert err[1e-4][0] < (2e-5 if kind in KEY_SWITCHES else 2e-6), err
    assert err[1e-4][2] < 0.05
    for i in range(2):
        ratio = err[2e-4][i] / err[1e-4][i]
        if kind in KEY_SWITCHES:  # the finger near a floor at both steps; the muscle force at least first order
            assert err[2e-4][0] < 2e-5 if i == 0 else ratio > 1.6, (i, err)
        else:
            assert ratio > 3.0, (i, err)
    if kind in KEY_SWITCHES:  # the inputs held over the step: first order, 8-9x the error
        held = errors(_coupled(fmu_dir, kind, (2e-4, 1e-4), interpolate=False))
        assert 5e-6 < held[1e-4][0] < 1.5e-4 and held[1e-4][0] > 5 * err[1e-4][0], held
        assert 1.6 < held[2e-4][0] / held[1e-4][0] < 2.5, held
    # a 10x longer step is still within 0.1 mm (measured 7.2e-5 / 5.1e-5 / 1.5e-5 / 1.6e-5 m; held
    # inputs: 6.2e-4 / 5.1e-4 m on the key switches)
    a, b, _ = _on_grid(ref, _coupled(fmu_dir, kind, (1e-3,))[1e-3], 1e-3, "s_finger")
    assert np.max(np.abs(a - b)) < 1e-4
    fa, fb, t = _on_grid(ref, r, 1e-4, "f_contact")
    assert np.max(np.abs(fa - fb)[away_from(t, events, 1e-3)], initial=0.0) < 0.15
    impulse_f = np.trapezoid(ref["f_contact"], ref["t"])
    impulse_c = np.trapezoid(r["f_contact"], r["t"])
    if kind in PHYSICAL:
        assert impulse_f > 0.01
        assert impulse_c == pytest.approx(impulse_f, rel=5e-3)
        assert len(events) >= 1
    else:
        assert impulse_f == impulse_c == 0.0
    for name in ("s_cap", "x_b", "a_ag"):
        a, b, _ = _on_grid(ref, r, 1e-4, name)
        scale = max(np.ptp(a), 1e-300)
        assert np.max(np.abs(a - b)) < 0.05 * scale + 1e-12, name


@pytest.mark.parametrize("kind", list(START))
def test_the_coupled_loop_in_c_is_the_python_loop_bit_for_bit(fmu_dir, kind):
    """CoupledPress runs its steps in C (pnm_master.c, built with the FMUs) or in Python
    (native=False): the same FMI calls with the same values, so every recorded sample is the
    same double, at the default step with every 10th step recorded, at 1 ms with all, with
    the muscles stepping at 1 ms inside 0.1 ms steps of the finger and button (multirate), and
    with the finger's inputs held over the step instead of interpolated."""
    u_ag, u_an = _excitation()
    paths = (fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", fmu_dir / f"{kind}Button.fmu")
    c, py = CoupledPress(*paths, native=True), CoupledPress(*paths, native=False)
    try:
        assert c.native is not None and py.native is None
        assert c.interpolating and py.interpolating
        for h, every, m, ip in ((1e-4, 10, 1, True), (1e-3, 1, 1, True), (1e-4, 1, 10, True), (1e-4, 1, 1, False),
                                (1e-3, 1, 1, False)):
            a = c.run(START[kind], u_ag, u_an, duration=FC_DURATION, h=h, record_every=every, muscle_every=m,
                      interpolate=ip)
            b = py.run(START[kind], u_ag, u_an, duration=FC_DURATION, h=h, record_every=every, muscle_every=m,
                       interpolate=ip)
            assert a.keys() == b.keys()
            for name in a:
                assert np.array_equal(a[name], b[name]), (h, m, ip, name)
            assert np.ptp(a["s_finger"]) > 1e-3  # a real press, not two idle runs
    finally:
        c.close()
        py.close()


@pytest.mark.parametrize("kind", list(START))
def test_multirate_muscles_keep_the_coupled_press_on_the_fused_one(fmu_dir, kind):
    """The muscles stepping every m-th 0.1 ms step over m steps (Settings.h_muscle = m x
    h_coupled), the finger given their force interpolated linearly over that step: the error
    the muscles' step adds is second order, 3-5x from m = 5 to m = 10 (measured 3.9x on the key
    switches, whose interpolated pulp-cap error is 6.3e-6 m at m = 1, 4.0-4.2x on touch and
    mid-air), and below 0.05 mm (measured 2.3e-5 / 2.4e-5 / 1.5e-5 / 1.6e-5 m)."""
    ref = _fused(fmu_dir, kind)
    u_ag, u_an = _excitation()
    cp = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", fmu_dir / f"{kind}Button.fmu")
    try:
        runs = {m: cp.run(START[kind], u_ag, u_an, duration=FC_DURATION, h=1e-4, record_every=1, muscle_every=m)
                for m in (1, 5, 10)}
        with pytest.raises(FMUError, match="muscle_every must be a whole number >= 1 that divides the run's 3000"):
            cp.run(START[kind], u_ag, u_an, duration=FC_DURATION, h=1e-4, muscle_every=7)
    finally:
        cp.close()
    err = {m: np.max(np.abs(np.subtract(*_on_grid(ref, r, 1e-4, "s_finger")[:2]))) for m, r in runs.items()}
    assert 3.0 < err[10] / err[5] < 5.0 and err[10] < 5e-5, err
    assert np.ptp(runs[10]["s_finger"]) > 1e-3


def test_touch_impact_is_on_time(fmu_dir):
    """The coupled finger reaches the touch surface when the fused one does.

    The pulp is a Kelvin-Voigt contact (DESIGN.md §2): at the first instant of contact its damping
    term makes f_contact jump from 0 to c_f |v_impact| (0.39 N in this press). With the
    first-order coupling of earlier versions the coupled finger arrived one communication step
    early, so one sample on the common grid saw the jump in one path and not yet in the other
    (a pointwise error of the full jump, at any h). With the end-of-step prediction of the
    muscles' inputs the impact time (interpolated from the gap s_finger - s_cap) agrees within
    1 % of a step (measured 0.1 % at 1e-4, 0.4 % at 2e-4), and the contact forces agree within
    0.01 N at every sample, the impact included (measured 1e-4 N).
    """
    ref = _fused(fmu_dir, "Touch")
    runs = _coupled(fmu_dir, "Touch", (2e-4, 1e-4))
    cf = params(fmu_dir / "Finger.fmu")["c_f"]

    def impact(r):
        gap = r["s_finger"] - r["s_cap"]
        i = int(np.nonzero(gap <= 0)[0][0])
        t = r["t"][i - 1] + (r["t"][i] - r["t"][i - 1]) * gap[i - 1] / (gap[i - 1] - gap[i])
        return t, r["v_finger"][i - 1]

    t_f, v_f = impact(ref)
    assert 0.3 < cf * abs(v_f) < 0.5  # the jump that a step's lead would show
    for h, r in runs.items():
        fa, fb, t = _on_grid(ref, r, h, "f_contact")
        t_c, _ = impact(r)
        assert abs(t_c - t_f) < 0.01 * h, (h, t_c - t_f)
        assert np.max(np.abs(fa - fb)) < 0.01
        # the first coupled contact sample is still the damping jump at its own impact velocity
        i = int(np.nonzero(r["f_contact"] > 0)[0][0])
        assert r["f_contact"][i] == pytest.approx(cf * abs(r["v_finger"][i - 1]), rel=0.05)


# ------------------------------------------------------------------------------------ reach

def _min_contact_force(sim: FusedPress, s0: float, sigma: float, onset: float = 0.0,
                       parameters: dict | None = None) -> tuple[float, float]:
    """Bisect the amplitude of a rectangular agonist pulse of duration sigma for the weakest
    that brings the pulp onto the touch surface from s0; (its peak active force, tau)."""
    t = np.arange(1000) * 1e-3

    def press(tau):
        u = np.where((t >= onset) & (t < onset + sigma), tau, 0.0)
        out = sim.run(s0, u, np.zeros_like(t), duration=1.0, dt_neural=1e-3, h=1e-3, parameters=parameters)
        return bool(np.max(out["delta"]) > 0.0), float(np.max(out["fc_ag"]))

    lo, hi = 0.0, 1.0
    hit, f_hi = press(hi)
    assert hit, f"full excitation for {sigma} s does not reach the surface from {s0} m"
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        hit, f = press(mid)
        if hit:
            hi, f_hi = mid, f
        else:
            lo = mid
    return f_hi, hi


@pytest.mark.parametrize("s0", [0.025, 0.037])
def test_touch_reach_costs_the_passive_force_of_eq4_at_the_start_height(fmu_dir, s0):
    """The finger is quasi-static (9 g against the muscle's 64 N/m and ~1 N.s/m): to bring the
    pulp down by s0 onto the touch surface, the agonist's peak active force must reach the
    passive force of Eq. 4 at strain s0/L0, k_s (exp(k_c s0 / L0) - 1), whatever the pulse:
    a long (quasi-static) pulse needs it within 5 %, a short hard one (momentum) not 5 % less.
    This is the floor under touch's peak force in Table 2 (docs/DESIGN.md §7)."""
    fmu = fmu_dir / "TouchPress.fmu"
    p = params(fmu)
    k_s = p["agonist.sigma_p"] * p["agonist.PCSA"]
    floor = k_s * (math.exp(p["agonist.k_c"] * s0 / p["L0"]) - 1.0)
    sim = FusedPress(fmu)
    try:
        f_slow, _ = _min_contact_force(sim, s0, 0.3)
        f_fast, tau_fast = _min_contact_force(sim, s0, 0.08)
    finally:
        sim.close()
    assert f_slow == pytest.approx(floor, rel=0.05)
    assert f_fast >= 0.95 * floor, (f_fast, tau_fast, floor)


@pytest.mark.parametrize("s0", [0.023, 0.037])
def test_rest_pose_fixed_in_space_pulls_the_finger_home_and_fixes_the_reach_cost(fmu_dir, s0):
    """Settings(rest_pose="nominal"): both muscles at rest 30 mm above the surface, whatever
    the start height s0 (parameter s_rest_offset = 0.03 - s0). Without a command Eq. 4's
    passive forces pull the finger to the rest pose (within 0.1 mm by 150 ms); reaching the
    surface then costs the passive force at 30 mm, k_s (exp(k_c 0.03 / L0) - 1), from any s0
    (slow pulse from 200 ms: within 5 %); and the separate FMUs, whose muscle lengths the
    master computes from the same offset, give the same press as the fused FMU."""
    fmu = fmu_dir / "TouchPress.fmu"
    p = params(fmu)
    k_s = p["agonist.sigma_p"] * p["agonist.PCSA"]
    floor = k_s * (math.exp(p["agonist.k_c"] * 0.03 / p["L0"]) - 1.0)
    off = {"s_rest_offset": 0.03 - s0}
    t = np.arange(1000) * 1e-3
    u = np.where((t >= 0.02) & (t < 0.12), 0.5, 0.0)
    sim = FusedPress(fmu)
    try:
        idle = sim.run(s0, 0 * t, 0 * t, duration=0.3, dt_neural=1e-3, h=1e-3, parameters=off)
        f_reach, _ = _min_contact_force(sim, s0, 0.3, onset=0.2, parameters=off)
        fused = sim.run(s0, u, 0 * u, duration=0.3, dt_neural=1e-3, h=1e-4, parameters=off)
    finally:
        sim.close()
    home = idle["t"] >= 0.15
    assert np.max(np.abs(idle["s_finger"][home] - 0.03)) < 1e-4
    assert abs(idle["s_finger"][0] - s0) < 1e-12
    assert f_reach == pytest.approx(floor, rel=0.05)
    cp = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", fmu_dir / "TouchButton.fmu")
    try:
        coupled = cp.run(s0, u, 0 * u, duration=0.3, dt_neural=1e-3, h=1e-4, parameters=off, record_every=1)
    finally:
        cp.close()
    n = min(len(fused["t"]), len(coupled["t"]))
    assert np.max(np.abs(fused["s_finger"][:n] - coupled["s_finger"][:n])) < 1.5e-4
    assert np.max(np.abs(fused["f_ag"][:n] - coupled["f_ag"][:n])) < 0.05


def test_a_master_library_from_before_the_multirate_loop_is_not_used(tmp_path):
    """A pnm_master.so whose pnm_coupled_loop takes no muscle_every (no pnm_multirate) would
    read a 16th argument that is not there, and one whose pnm_fmu has no input derivatives (no
    pnm_interpolating) would read the finger's struct short: CoupledPress loads neither (and
    runs its Python loop), while one that has both is loaded."""
    import subprocess

    from pyneuromech.cosim import _load_native

    for name, symbols in (("old", ("pnm_coupled_loop", "pnm3_do_step")),
                          ("multirate", ("pnm_coupled_loop", "pnm3_do_step", "pnm_multirate")),
                          ("new", ("pnm_coupled_loop", "pnm3_do_step", "pnm_multirate", "pnm_interpolating"))):
        d = tmp_path / name
        d.mkdir()
        src = d / "stub.c"
        src.write_text("".join(f"int {s}(void) {{ return 0; }}\n" for s in symbols))
        subprocess.run(["gcc", "-shared", "-fPIC", "-o", str(d / "pnm_master.so"), str(src)], check=True)
        fn, lib = _load_native(d)
        assert (fn is None and lib is None) if name != "new" else (fn is not None and lib is not None), name


def test_a_finger_that_refuses_its_input_derivatives_fails_the_press_in_one_line(fmu_dir):
    """A finger FMU that declares canInterpolateInputs but refuses the call (here the project's
    finger asked for an order it does not take, as an exporter's runtime might refuse order 2):
    the press fails at its first step, in the C loop and the Python loop alike, with one line
    naming the call, the finger's own message and the setting that holds the inputs instead;
    with that setting the same instance presses."""
    u_ag, u_an = _excitation()
    messages = []
    for native in (True, False):
        cp = CoupledPress(fmu_dir / "Finger.fmu", fmu_dir / "HillMuscle.fmu", fmu_dir / "LinearButton.fmu",
                          native=native)
        try:
            assert cp.interpolating
            cp._f_der._order[2] = 4  # v_cap's derivative of order 4: refused by the runtime
            with pytest.raises(FMUError) as e:
                cp.run(0.0, u_ag, u_an, duration=FC_DURATION, h=1e-4)
            messages.append(str(e.value))
            r = cp.run(0.0, u_ag, u_an, duration=FC_DURATION, h=1e-4, interpolate=False)
            assert np.ptp(r["s_finger"]) > 1e-3
        finally:
            cp.close()
    msg = messages[0]
    assert "\n" not in msg and msg == messages[1], messages
    assert msg.startswith("finger (Finger.fmu): fmi2SetRealInputDerivatives of f_drive, s_cap, v_cap failed"), msg
    assert 'order 4 of "v_cap" is not supported' in msg and "--set interpolate_inputs=false" in msg, msg
