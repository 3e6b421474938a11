"""Where the key switches' coupling error comes from: three ways of coupling the finger and
the button, each against the fused press, measured in one run.

The separate path's finger strays from the fused one by 5.8e-5 m (linear) at the default
0.1 ms communication step, first order in the step (docs/DESIGN.md section 6): a 2 g cap rides
on the stiff pulp, which lives in the finger FMU. Three couplings of that pair, the muscles
coupled as the master couples them (each given the finger state predicted at the step's end,
the finger the trapezoid of their force):

- "shipped": the master's Gauss-Seidel step as it was before the finger interpolated its
  inputs (finger given the cap's state at the step's start, held, button the trapezoid of the
  contact force and the finger's end position; `interpolate=False` today);
- "iterated": the same step repeated with rollback (fmi2GetFMUstate / fmi2SetFMUstate) until
  the cap's end position stops changing (at most 5 passes), the finger given the cap's
  mid-step state: the implicit (strong) coupling of the pair;
- "interpolated": each FMU's inputs extrapolated within the step from what is known at its
  start (the cap's position to second order from its velocity and last acceleration, the
  contact force to first order from its last slope), emulated by master sub-steps of 0.1 ms
  with no exchange between the FMUs inside the step: what FMI 2.0's
  fmi2SetRealInputDerivatives (canInterpolateInputs) would give.

Python loops over the Slave methods (slow; accuracy, not speed, is measured here).

    PYTHONPATH=. python bench/coupling_variants.py [--steps 1e-4 2e-4 5e-4 1e-3]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from coupled_step import H_FUSED, excitation  # noqa: E402
from pyneuromech.cosim import CoupledPress, FusedPress  # noqa: E402
from pyneuromech.fmi import FMUError  # noqa: E402
from pyneuromech.paths import ensure_fmus  # noqa: E402

DURATION = 0.3
H_INT = 1e-4  # the FMUs' internal RK4 step


def press(cp: CoupledPress, u: np.ndarray, h: float, variant: str, max_passes: int = 5) -> tuple[np.ndarray, float]:
    """The finger's position at every communication point, and the mean passes per step."""
    n, m = int(round(DURATION / h)), max(1, int(round(h / H_INT)))
    fi, bu, ag, an, L0 = cp.finger, cp.button, cp.agonist, cp.antagonist, cp.L0
    fi.start({"s_start": 0.0})
    ag.start({})
    an.start({})
    bu.start({})
    bu.set(cp._b_in, (0.0, 0.0))
    bo = bu.get(cp._b_out).copy()
    fi.set(cp._f_in, (0.0, bo[0], bo[1]))
    fo = fi.get(cp._f_out).copy()
    bu.set(cp._b_in, (fo[2], fo[0]))
    bo = bu.get(cp._b_out).copy()
    ua = np.repeat(u, int(round(1e-3 / h)))
    s, v, fc = fo[0], fo[1], fo[2]
    v_last, fc_prev, b0, b1 = v, fc, bo[0], bo[1]
    b1_prev = b1
    ag.set(cp._m_in[0], (ua[0], L0, 0.0))
    an.set(cp._m_in[1], (0.0, L0, 0.0))
    f_drive = -ag.get(cp._m_out[0])[0] + an.get(cp._m_out[1])[0]
    out, passes = [s], []
    for k in range(n):
        t = k * h
        dv = v - v_last
        v_last, v_end = v, v + dv
        disp = s + (v + 0.5 * dv) * h
        ag.set(cp._m_in[0], (ua[k], L0 + disp, v_end))
        ag.do_step(t, h)
        an.set(cp._m_in[1], (0.0, L0 - disp, -v_end))
        an.do_step(t, h)
        f_end = -ag.get(cp._m_out[0])[0] + an.get(cp._m_out[1])[0]
        if variant == "interpolated":
            a_cap, dfc, hs = (b1 - b1_prev) / h, (fc - fc_prev) / h, h / m
            for j in range(m):  # a held input at the sub-step's midpoint: linear interpolation
                tau = (j + 0.5) * hs
                fi.set(cp._f_in, (f_drive + (f_end - f_drive) * ((j + 0.5) / m),
                                  b0 + b1 * tau + 0.5 * a_cap * tau * tau, b1 + a_cap * tau))
                fi.do_step(t + j * hs, hs)
            s0, v0 = s, v
            for j in range(m):
                tau = (j + 0.5) * hs
                bu.set(cp._b_in, (fc + dfc * tau, s0 + v0 * tau))
                bu.do_step(t + j * hs, hs)
            fo, bo = fi.get(cp._f_out).copy(), bu.get(cp._b_out).copy()
            passes.append(1)
        else:
            fm = 0.5 * (f_drive + f_end)
            states = (fi._fmu.getFMUstate(), bu._fmu.getFMUstate()) if variant == "iterated" else None
            cap_end = (b0, b1)
            for p in range(max_passes if variant == "iterated" else 1):
                if p:
                    fi._fmu.setFMUstate(states[0])
                    bu._fmu.setFMUstate(states[1])
                cap = (0.5 * (b0 + cap_end[0]), 0.5 * (b1 + cap_end[1])) if p else (b0, b1)
                fi.set(cp._f_in, (fm, *cap))
                fi.do_step(t, h)
                fo = fi.get(cp._f_out).copy()
                bu.set(cp._b_in, (0.5 * (fc + fo[2]), fo[0]))
                bu.do_step(t, h)
                bo = bu.get(cp._b_out).copy()
                moved, cap_end = abs(bo[0] - cap_end[0]), (bo[0], bo[1])
                if p and moved <= 1e-12:
                    break
            passes.append(p + 1)
            if states:
                fi._fmu.freeFMUstate(states[0])
                bu._fmu.freeFMUstate(states[1])
        f_drive = f_end
        fc_prev, fc, s, v = fc, fo[2], fo[0], fo[1]
        b1_prev, b0, b1 = b1, bo[0], bo[1]
        out.append(s)
    return np.array(out), float(np.mean(passes))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=float, nargs="+", default=[1e-4, 2e-4, 5e-4, 1e-3])
    a = ap.parse_args(argv)
    d = ensure_fmus(progress=lambda s: None)
    u = excitation(DURATION, 0.5)
    z = np.zeros_like(u)
    print(f"coupling_variants  {time.strftime('%Y-%m-%d %H:%M:%S')}: agonist 0.5 from 20 ms for 100 ms; "
          f"max |s_finger - fused| (m) over {DURATION} s, and passes per step")
    print(f"{'button':8s} {'h [s]':>7s} {'shipped':>10s} {'iterated':>10s} {'passes':>6s} {'interpolated':>12s}")
    for kind, stem in (("linear", "Linear"), ("tactile", "Tactile")):
        fp = FusedPress(d / f"{stem}Press.fmu")
        try:
            ref = fp.run(0.0, u, z, duration=DURATION, h=H_FUSED)["s_finger"]
        finally:
            fp.close()
        cp = CoupledPress(d / "Finger.fmu", d / "HillMuscle.fmu", d / f"{stem}Button.fmu", native=False)
        try:
            for h in a.steps:
                stride = int(round(h / H_FUSED))
                cells = {}
                for variant in ("shipped", "iterated", "interpolated"):
                    try:
                        s, p = press(cp, u, h, variant)
                        n = min(len(s), (len(ref) - 1) // stride + 1)
                        err = float(np.max(np.abs(s[:n] - ref[::stride][:n])))
                        cells[variant] = (f"{err:.3g}" if err < 1e-2 else "unstable", p)
                    except FMUError:
                        cells[variant] = ("diverged", float("nan"))
                print(f"{kind:8s} {h:7.0e} {cells['shipped'][0]:>10s} {cells['iterated'][0]:>10s} "
                      f"{cells['iterated'][1]:6.2f} {cells['interpolated'][0]:>12s}", flush=True)
        finally:
            cp.close()


if __name__ == "__main__":
    main()
