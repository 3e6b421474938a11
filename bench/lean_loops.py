"""The library's inner loops against the plain ones they replaced: bit identity and speed-up.

`FusedPress.run` and `CoupledPress.run` make their per-step FMI calls through the bare
ctypes functions of `Slave.raw_calls` and the ports' ctypes buffers. `plain_fused_run` and
`plain_coupled_run` here are the loops as first written, through `Slave.set`, `do_step` and
`get` (numpy views, a method call and a status check in Python per call): the same FMI
calls with the same arguments in the same order, so the results must be equal bit for bit.
`CoupledPress.run` runs its loop in C (pnm_master.c) when it was built with the FMUs; the
second table sets that against its bare-call Python loop (`native=None`), bit for bit too.
Run this file to check that on every button and print the speed-ups:

    PYNEUROMECH_FMU_DIR=/tmp/fmus PYTHONPATH=. python bench/lean_loops.py [--repeats 3]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from pyneuromech.cosim import SIGNALS, CoupledPress, FusedPress, _check_run, _held
from pyneuromech.fmi import FMUError


def plain_fused_run(fp: FusedPress, s_start, u_ag, u_an, *, duration, dt_neural=1e-3, h=1e-3,
                    parameters=None) -> dict:
    """`FusedPress.run` through the Slave methods."""
    n = _check_run(duration, h, dt_neural, u_ag, u_an)
    params = {"s_start": s_start, **(parameters or {})}
    sl = fp.slave
    sl.start(params)
    sl.set(fp._in, (float(u_ag[0]), float(u_an[0])))
    rec = np.empty((n + 1, len(SIGNALS)))
    rec[0] = sl.get(fp._out)
    for k in range(n):
        t = k * h
        sl.set(fp._in, (_held(u_ag, dt_neural, t), _held(u_an, dt_neural, t)))
        sl.do_step(t, h)
        rec[k + 1] = sl.get(fp._out)
    out = {name: rec[:, i].copy() for i, name in enumerate(SIGNALS)}
    out["t"] = np.arange(n + 1) * h
    out["x_make"] = float(params.get("x_make", fp.x_make))
    out["x_break"] = float(params.get("x_break", fp.x_break))
    return out


def plain_coupled_run(cp: CoupledPress, s_start, u_ag, u_an, *, duration, dt_neural=1e-3, h=1e-4,
                      record_every=10, parameters=None, interpolate=True) -> dict:
    """`CoupledPress.run` through the Slave methods (Gauss-Seidel: muscles -> finger -> button,
    the muscles given the finger state predicted at the end of the step, the finger the muscle
    force and the cap's state with their derivatives (fmpy's setRealInputDerivatives) when it
    interpolates, else the trapezoid mean of the force, the button the trapezoid mean of the
    contact force; DESIGN.md §6)."""
    n = _check_run(duration, h, dt_neural, u_ag, u_an)
    if record_every < 1:
        raise FMUError(f"record_every must be >= 1 (got {record_every})")
    p = dict(parameters or {})
    s_rest = s_start + float(p.pop("s_rest_offset", 0.0))
    bparams = {k: p.pop(k) for k in list(p) if cp.button.has(k)}
    if cp._has_start:
        bparams.setdefault("s_finger_start", s_start)
    cp.finger.start({"s_start": s_start, **p})
    cp.agonist.start()
    cp.antagonist.start()
    cp.button.start(bparams)
    L0 = cp.L0
    cp.button.set(cp._b_in, (0.0, s_start))
    bo = cp.button.get(cp._b_out).copy()
    cp.finger.set(cp._f_in, (0.0, bo[0], bo[1]))
    fo = cp.finger.get(cp._f_out).copy()
    cp.button.set(cp._b_in, (fo[2], fo[0]))
    bo = cp.button.get(cp._b_out).copy()
    d0 = s_start - s_rest
    for i, m in enumerate((cp.agonist, cp.antagonist)):
        m.set(cp._m_in[i], (_held((u_ag, u_an)[i], dt_neural, 0.0), (L0 + d0, L0 - d0)[i], 0.0))
    mo = [m.get(cp._m_out[i]).copy() for i, m in enumerate((cp.agonist, cp.antagonist))]
    rows = [(fo[0], fo[1], fo[2], fo[3], bo[0], bo[1], bo[2],
             mo[0][0], mo[1][0], mo[0][1], mo[1][1], mo[0][2], mo[1][2])]
    f_drive, v_last = -float(mo[0][0]) + float(mo[1][0]), float(fo[1])
    ders = interpolate and cp.interpolating
    vr_der = [cp.finger.vr(x) for x in ("f_drive", "s_cap", "v_cap")]
    b1_prev = float(bo[1])
    for k in range(n):
        t = k * h
        s, v, fc = float(fo[0]), float(fo[1]), float(fo[2])
        dv = v - v_last
        disp = s + (v + 0.5 * dv) * h - s_rest  # the finger predicted at t + h
        ends = ((L0 + disp, v + dv), (L0 - disp, -(v + dv)))
        for i, (m, u) in enumerate(((cp.agonist, u_ag), (cp.antagonist, u_an))):
            m.set(cp._m_in[i], (_held(u, dt_neural, t), ends[i][0], ends[i][1]))
            m.do_step(t, h)
            mo[i] = m.get(cp._m_out[i]).copy()
        f_end = -float(mo[0][0]) + float(mo[1][0])
        if ders:
            cp.finger.set(cp._f_in, (f_drive, bo[0], bo[1]))
            cp.finger._fmu.setRealInputDerivatives(vr_der, [1, 1, 1], [(f_end - f_drive) / h, float(bo[1]),
                                                                     (float(bo[1]) - b1_prev) / h])
        else:
            cp.finger.set(cp._f_in, (0.5 * (f_drive + f_end), bo[0], bo[1]))
        f_drive = f_end
        b1_prev = float(bo[1])
        cp.finger.do_step(t, h)
        fo = cp.finger.get(cp._f_out).copy()
        v_last = v
        cp.button.set(cp._b_in, (0.5 * (fc + float(fo[2])), fo[0]))
        cp.button.do_step(t, h)
        bo = cp.button.get(cp._b_out).copy()
        if (k + 1) % record_every == 0:
            rows.append((fo[0], fo[1], fo[2], fo[3], bo[0], bo[1], bo[2],
                         mo[0][0], mo[1][0], mo[0][1], mo[1][1], mo[0][2], mo[1][2]))
    rec = np.asarray(rows)
    out = {name: rec[:, i] for i, name in enumerate(SIGNALS)}
    out["t"] = np.arange(len(rows)) * h * record_every
    out["x_make"] = float(bparams.get("x_make", cp.x_make))
    out["x_break"] = float(bparams.get("x_break", cp.x_break))
    return out


def compare(presser, repeats: int = 3, seed: int = 3) -> tuple[float, float, bool]:
    """(plain loop s, library loop s, bit-identical) for one press of `presser`'s command input."""
    from pyneuromech.neural import Command, excitation
    from pyneuromech.protocol import DEFAULT_COMMAND
    from pyneuromech.sensing import draw_start_height

    st = presser.settings
    rng = np.random.default_rng(seed)
    s0 = draw_start_height(presser.kind, rng, sd_on_cap=st.start_sd_on_cap, sd_hover=st.start_sd_hover)
    exc = excitation(Command(*DEFAULT_COMMAND), presser.t_neural, rng, st.sigma_n, presser.pacemaker, st.noise_model)
    extra = dict(presser.extra)
    if extra.pop("muscle_every", 1) != 1:
        raise ValueError("the plain coupled loop is single-rate: compare a presser with muscle_steps=1")
    kw = dict(duration=st.window, dt_neural=st.dt_neural, h=presser.h, parameters=presser.parameters, **extra)
    lib, lean = (plain_fused_run, FusedPress.run) if presser.path == "fused" else (plain_coupled_run, CoupledPress.run)
    ta, tb, same = [], [], True
    for _ in range(repeats + 1):  # the first pair is a warm-up
        t0 = time.perf_counter()
        a = lib(presser.sim, s0, exc.u_ag, exc.u_an, **kw)
        ta.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        b = lean(presser.sim, s0, exc.u_ag, exc.u_an, **kw)
        tb.append(time.perf_counter() - t0)
        same = same and all(np.array_equal(a[k], b[k]) for k in a)
    return float(np.median(ta[1:])), float(np.median(tb[1:])), same


def compare_native(presser, repeats: int = 3, seed: int = 3) -> tuple[float, float, bool]:
    """(bare-call Python loop s, C loop s, bit-identical) for one coupled press of `presser`."""
    sim = presser.sim
    native = sim.native
    if native is None:
        raise SystemExit("no pnm_master.so beside the FMUs: build them with 'pyneuromech build-fmus'")
    from pyneuromech.neural import Command, excitation
    from pyneuromech.protocol import DEFAULT_COMMAND
    from pyneuromech.sensing import draw_start_height

    st = presser.settings
    rng = np.random.default_rng(seed)
    s0 = draw_start_height(presser.kind, rng, sd_on_cap=st.start_sd_on_cap, sd_hover=st.start_sd_hover)
    exc = excitation(Command(*DEFAULT_COMMAND), presser.t_neural, rng, st.sigma_n, presser.pacemaker, st.noise_model)
    kw = dict(duration=st.window, dt_neural=st.dt_neural, h=presser.h, parameters=presser.parameters,
              **presser.extra)
    tp, tc, same = [], [], True
    try:
        for _ in range(repeats + 1):
            sim.native = None
            t0 = time.perf_counter()
            a = sim.run(s0, exc.u_ag, exc.u_an, **kw)
            tp.append(time.perf_counter() - t0)
            sim.native = native
            t0 = time.perf_counter()
            b = sim.run(s0, exc.u_ag, exc.u_an, **kw)
            tc.append(time.perf_counter() - t0)
            same = same and all(np.array_equal(a[k], b[k]) for k in a)
    finally:
        sim.native = native
    return float(np.median(tp[1:])), float(np.median(tc[1:])), same


def main(argv=None) -> None:
    from pyneuromech.protocol import BUTTONS, Presser

    ap = argparse.ArgumentParser(description="bit identity and speed of the library's loops against the plain ones")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    print(f"{'button':8s} {'path':8s} {'plain ms':>10s} {'library ms':>10s} {'speed-up':>8s}  bit-identical")
    for b in BUTTONS:
        for path in ("fused", "coupled"):
            pr = Presser(b, path=path)
            try:
                ta, tb, same = compare(pr, a.repeats)
            finally:
                pr.close()
            print(f"{b:8s} {path:8s} {ta * 1e3:10.1f} {tb * 1e3:10.1f} {ta / tb:8.2f}  {same}")
    print("\nthe coupled loop in C (pnm_master.c) against the bare-call Python loop, h = 0.1 ms:")
    print(f"{'button':8s} {'python ms':>10s} {'C ms':>10s} {'speed-up':>8s}  bit-identical")
    for b in BUTTONS:
        pr = Presser(b, path="coupled")
        try:
            tp, tc, same = compare_native(pr, a.repeats)
        finally:
            pr.close()
        print(f"{b:8s} {tp * 1e3:10.1f} {tc * 1e3:10.1f} {tp / tc:8.2f}  {same}")


if __name__ == "__main__":
    main()
