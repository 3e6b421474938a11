"""Prototypes of leaner master loops, for measuring only (the library does not use them).

`lean_fused_run` and `lean_coupled_run` make exactly the FMI calls of `FusedPress.run` and
`CoupledPress.run`, with the same arguments in the same order, so their results must equal
the library's bit for bit; they differ only in how the Python side makes those calls:

- the raw ctypes function pointers fmpy keeps in `FMU2Slave._functions` are called directly
  and their status code compared with 1 (fmi2Warning) — no fmpy `_call` wrapper, no `Slave`
  method, no per-call record count;
- inputs are written element by element into the ports' preallocated ctypes arrays and
  outputs read from them as Python floats (no numpy view assignment, no `.copy()`);
- the held neural inputs are indexed for every step up front with numpy, with the same
  float operations as `cosim._held` (``int(k * h / dt_neural + 1e-9)``, clipped to the last
  sample).

Error messages are cruder than the library's (a real version would call the `Slave`'s
failure path after a bad status to get the FMU's log line).  Run this file to check bit
identity on every button and print the speed-up:

    PYNEUROMECH_FMU_DIR=/tmp/fmus PYTHONPATH=. python bench/lean_loops.py [--repeats 3]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from pyneuromech.cosim import SIGNALS, CoupledPress, FusedPress, _check_run, _held
from pyneuromech.fmi import FMUError


def _held_all(u, n: int, h: float, dt_neural: float) -> list[float]:
    tk = np.arange(n) * h  # k * h, as the loops compute t
    idx = (tk / dt_neural + 1e-9).astype(np.int64)  # int() truncates toward 0 too (t >= 0)
    return np.asarray(u, dtype=float)[np.minimum(idx, len(u) - 1)].tolist()


def _raw(slave, pin, pout):
    fmu = slave._fmu
    F = fmu._functions
    return (fmu.component, F["fmi2SetReal"], F["fmi2DoStep"], F["fmi2GetReal"],
            pin._vr, pin._val, pin._n, pout._vr, pout._val, pout._n)


def lean_fused_run(fp: FusedPress, s_start, u_ag, u_an, *, duration, dt_neural=1e-3, h=1e-3,
                   parameters=None) -> dict:
    """`FusedPress.run`, leaner."""
    n = _check_run(duration, h, dt_neural, u_ag, u_an)
    params = {"s_start": s_start, **(parameters or {})}
    sl = fp.slave
    sl.start(params)
    sl.set(fp._in, (float(u_ag[0]), float(u_an[0])))
    rec = np.empty((n + 1, len(SIGNALS)))
    rec[0] = sl.get(fp._out)
    ua, un = _held_all(u_ag, n, h, dt_neural), _held_all(u_an, n, h, dt_neural)
    comp, f_set, f_step, f_get, ivr, ival, ni, ovr, oval, no = _raw(sl, fp._in, fp._out)
    oview = fp._out._view
    for k, t in enumerate((np.arange(n) * h).tolist()):
        ival[0] = ua[k]
        ival[1] = un[k]
        if f_set(comp, ivr, ni, ival) > 1 or f_step(comp, t, h, 1) > 1 or f_get(comp, ovr, no, oval) > 1:
            raise FMUError(f"{sl.path.name}: an FMI call failed in the step from t = {t:.6g} s")
        rec[k + 1] = oview
    if not np.all(np.isfinite(rec)):
        raise FMUError(f"{sl.path.name}: the simulation produced non-finite values")
    out = {name: rec[:, i].copy() for i, name in enumerate(SIGNALS)}
    out["t"] = np.arange(n + 1) * h
    out["x_make"] = float(params.get("x_make", fp.x_make))
    out["x_break"] = float(params.get("x_break", fp.x_break))
    return out


def lean_coupled_run(cp: CoupledPress, s_start, u_ag, u_an, *, duration, dt_neural=1e-3, h=1e-4,
                     record_every=10, parameters=None) -> dict:
    """`CoupledPress.run`, leaner (same Gauss-Seidel order: muscles -> finger -> button)."""
    n = _check_run(duration, h, dt_neural, u_ag, u_an)
    if record_every < 1:
        raise FMUError(f"record_every must be >= 1 (got {record_every})")
    p = dict(parameters or {})
    bparams = {k: p.pop(k) for k in list(p) if cp.button.has(k)}
    if cp._has_start:
        bparams["s_finger_start"] = s_start
    cp.finger.start({"s_start": s_start, **p})
    cp.agonist.start()
    cp.antagonist.start()
    cp.button.start(bparams)
    L0 = cp.L0
    # the consistent start exactly as CoupledPress.run does it
    cp.button.set(cp._b_in, (0.0, s_start))
    bo = cp.button.get(cp._b_out).copy()
    cp.finger.set(cp._f_in, (0.0, bo[0], bo[1]))
    fo = cp.finger.get(cp._f_out).copy()
    cp.button.set(cp._b_in, (fo[2], fo[0]))
    bo = cp.button.get(cp._b_out).copy()
    for i, m in enumerate((cp.agonist, cp.antagonist)):
        m.set(cp._m_in[i], (_held((u_ag, u_an)[i], dt_neural, 0.0), L0, 0.0))
    mo = [m.get(cp._m_out[i]).copy() for i, m in enumerate((cp.agonist, cp.antagonist))]
    rows = [(fo[0], fo[1], fo[2], fo[3], bo[0], bo[1], bo[2],
             mo[0][0], mo[1][0], mo[0][1], mo[1][1], mo[0][2], mo[1][2])]
    ca, sa, da, ga, aivr, aiv, ani, aovr, aov, ano = _raw(cp.agonist, cp._m_in[0], cp._m_out[0])
    cn, sn, dn, gn, nivr, niv, nni, novr, nov, nno = _raw(cp.antagonist, cp._m_in[1], cp._m_out[1])
    cf, sf, df, gf, fivr, fiv, fni, fovr, fov, fno = _raw(cp.finger, cp._f_in, cp._f_out)
    cb, sb, db, gb, bivr, biv, bni, bovr, bov, bno = _raw(cp.button, cp._b_in, cp._b_out)
    ua, un = _held_all(u_ag, n, h, dt_neural), _held_all(u_an, n, h, dt_neural)
    s, v = float(fo[0]), float(fo[1])
    b0, b1 = float(bo[0]), float(bo[1])
    for k, t in enumerate((np.arange(n) * h).tolist()):
        disp = s - s_start
        aiv[0] = ua[k]
        aiv[1] = L0 + disp
        aiv[2] = v
        if sa(ca, aivr, ani, aiv) > 1 or da(ca, t, h, 1) > 1 or ga(ca, aovr, ano, aov) > 1:
            raise FMUError(f"agonist: an FMI call failed in the step from t = {t:.6g} s")
        niv[0] = un[k]
        niv[1] = L0 - disp
        niv[2] = -v
        if sn(cn, nivr, nni, niv) > 1 or dn(cn, t, h, 1) > 1 or gn(cn, novr, nno, nov) > 1:
            raise FMUError(f"antagonist: an FMI call failed in the step from t = {t:.6g} s")
        fiv[0] = -aov[0] + nov[0]
        fiv[1] = b0
        fiv[2] = b1
        if sf(cf, fivr, fni, fiv) > 1 or df(cf, t, h, 1) > 1 or gf(cf, fovr, fno, fov) > 1:
            raise FMUError(f"finger: an FMI call failed in the step from t = {t:.6g} s")
        s = fov[0]
        v = fov[1]
        biv[0] = fov[2]
        biv[1] = s
        if sb(cb, bivr, bni, biv) > 1 or db(cb, t, h, 1) > 1 or gb(cb, bovr, bno, bov) > 1:
            raise FMUError(f"button: an FMI call failed in the step from t = {t:.6g} s")
        b0 = bov[0]
        b1 = bov[1]
        if (k + 1) % record_every == 0:
            rows.append((s, v, fov[2], fov[3], b0, b1, bov[2], aov[0], nov[0], aov[1], nov[1], aov[2], nov[2]))
    rec = np.asarray(rows)
    if not np.all(np.isfinite(rec)):
        raise FMUError("the coupled simulation produced non-finite values; lower the communication step")
    out = {name: rec[:, i] for i, name in enumerate(SIGNALS)}
    out["t"] = np.arange(len(rows)) * h * record_every
    out["x_make"] = float(bparams.get("x_make", cp.x_make))
    out["x_break"] = float(bparams.get("x_break", cp.x_break))
    return out


def compare(presser, repeats: int = 3, seed: int = 3) -> tuple[float, float, bool]:
    """(library run s, lean run s, bit-identical) for one press of `presser`'s command input."""
    from pyneuromech.neural import Command, excitation
    from pyneuromech.protocol import DEFAULT_COMMAND
    from pyneuromech.sensing import draw_start_height

    st = presser.settings
    rng = np.random.default_rng(seed)
    s0 = draw_start_height(presser.kind, rng, sd_on_cap=st.start_sd_on_cap, sd_hover=st.start_sd_hover)
    exc = excitation(Command(*DEFAULT_COMMAND), presser.t_neural, rng, st.sigma_n, presser.pacemaker, st.noise_model)
    kw = dict(duration=st.window, dt_neural=st.dt_neural, h=presser.h, parameters=presser.parameters,
              **presser.extra)
    lib, lean = (FusedPress.run, lean_fused_run) if presser.path == "fused" else (CoupledPress.run, lean_coupled_run)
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


def main(argv=None) -> None:
    from pyneuromech.protocol import BUTTONS, Presser

    ap = argparse.ArgumentParser(description="bit identity and speed of the lean loop prototypes")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    print(f"{'button':8s} {'path':8s} {'library ms':>10s} {'lean ms':>8s} {'speed-up':>8s}  bit-identical")
    for b in BUTTONS:
        for path in ("fused", "coupled"):
            pr = Presser(b, path=path)
            try:
                ta, tb, same = compare(pr, a.repeats)
            finally:
                pr.close()
            print(f"{b:8s} {path:8s} {ta * 1e3:10.1f} {tb * 1e3:8.1f} {ta / tb:8.2f}  {same}")


if __name__ == "__main__":
    main()
