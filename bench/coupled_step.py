"""Largest stable communication step of the coupled (separate-FMU) press path.

For each button, one press (agonist pulse of amplitude ``--amplitude`` from 20 ms for 100 ms,
no antagonist, 0.3 s) is simulated with the fused FMU at h = 1e-4 s (the reference) and with
`CoupledPress` at each communication step h. For every h it prints the largest deviation from
the fused path of the finger position, the contact force and the agonist force, two
oscillation measures, and a verdict:

- ``diverged``: the run failed (an FMU reported a non-finite state) or produced non-finite values;
- ``UNSTABLE``: finite, but with a spurious oscillation: the total variation of the finger
  velocity or of the cap position, or the peak finger speed, exceeds 1.5 x that of the fused
  path sampled on the same grid;
- ``stable``: otherwise. ``accurate`` is added when the finger also stays within ``--max-ds``
  (default 0.1 mm) of the fused path.

It then prints, per button, the largest step for which that step and every smaller one were
stable, and the largest accurate one. The contact-force error is the pointwise maximum over the
run, so on the key switches it includes the sample at impact and does not shrink with h
(their impact comes a fraction of a step early; on touch it is on time, see
tests/test_physics.py::test_touch_impact_is_on_time).

``--held`` holds the finger's inputs over each step instead of interpolating them (the
master before input interpolation, ``--set interpolate_inputs=false``; docs/DESIGN.md §6).

    PYNEUROMECH_FMU_DIR=/tmp/fmus PYTHONPATH=. python bench/coupled_step.py [--amplitude 0.5] [--held] [--fmu-dir DIR]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from pyneuromech.cosim import CoupledPress, FusedPress
from pyneuromech.fmi import FMUError
from pyneuromech.paths import ensure_fmus

BUTTONS = {"linear": ("Linear", 0.0), "tactile": ("Tactile", 0.0), "touch": ("Touch", 0.03),
           "midair": ("MidAir", 0.03)}
STEPS = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
H_FUSED = 1e-4


def excitation(duration: float, amplitude: float, dt: float = 1e-3) -> np.ndarray:
    t = np.arange(int(round(duration / dt))) * dt
    return np.where((t >= 0.02 - 1e-12) & (t < 0.12 - 1e-12), amplitude, 0.0)


def _tv(x: np.ndarray) -> float:
    return float(np.sum(np.abs(np.diff(x))))


def run(amplitude: float = 0.5, duration: float = 0.3, steps=STEPS, max_ds: float = 1e-4, out=print,
        fmu_dir: Path | None = None, interpolate: bool = True) -> dict:
    """Print the table; return {button: (largest stable step, largest accurate step)} (None: none)."""
    d = Path(fmu_dir) if fmu_dir else ensure_fmus(progress=lambda s: None)
    u = excitation(duration, amplitude)
    z = np.zeros_like(u)
    largest = {}
    out(f"press: agonist pulse {amplitude} from 20 ms for 100 ms, {duration} s; reference: fused path, "
        f"h = {H_FUSED:g} s; the finger's inputs {'interpolated' if interpolate else 'held'} over each step")
    out(f"{'button':8s} {'h [s]':>7s} {'max|ds| [m]':>11s} {'max|df_c| [N]':>13s} {'max|df_ag| [N]':>14s} "
        f"{'TV(v) ratio':>11s} {'TV(s_cap) ratio':>15s} {'peak|v| ratio':>13s} {'run [s]':>7s}  verdict")
    for kind, (stem, s0) in BUTTONS.items():
        fused = FusedPress(d / f"{stem}Press.fmu")
        try:
            ref = fused.run(s0, u, z, duration=duration, h=H_FUSED)
        finally:
            fused.close()
        cp = CoupledPress(d / "Finger.fmu", d / "HillMuscle.fmu", d / f"{stem}Button.fmu")
        stable_so_far, accurate_so_far, best, best_acc = True, True, None, None
        try:
            for h in steps:
                t0 = time.perf_counter()
                try:
                    r = cp.run(s0, u, z, duration=duration, h=h, record_every=1, interpolate=interpolate)
                    finite = True
                except FMUError as exc:
                    finite, why = False, str(exc)
                dt_run = time.perf_counter() - t0
                if not finite:
                    out(f"{kind:8s} {h:7.0e} {'-':>11s} {'-':>13s} {'-':>14s} {'-':>11s} {'-':>15s} {'-':>13s} "
                        f"{dt_run:7.2f}  diverged: {why[:70]}")
                    stable_so_far = accurate_so_far = False
                    continue
                stride = int(round(h / H_FUSED))
                n = min(len(r["t"]), (len(ref["t"]) - 1) // stride + 1)
                fr = {k: ref[k][::stride][:n] for k in ("s_finger", "f_contact", "f_ag", "v_finger", "s_cap")}
                err = {k: float(np.max(np.abs(fr[k] - r[k][:n]))) for k in ("s_finger", "f_contact", "f_ag")}
                tv_v = _tv(r["v_finger"][:n]) / max(_tv(fr["v_finger"]), 1e-300)
                tv_cap = _tv(r["s_cap"][:n]) / _tv(fr["s_cap"]) if _tv(fr["s_cap"]) > 0 else 1.0
                peak_v = float(np.max(np.abs(r["v_finger"]))) / max(float(np.max(np.abs(fr["v_finger"]))), 1e-300)
                stable = max(tv_v, tv_cap, peak_v) <= 1.5
                accurate = stable and err["s_finger"] <= max_ds
                stable_so_far = stable_so_far and stable
                accurate_so_far = accurate_so_far and accurate
                if stable_so_far:
                    best = h
                if accurate_so_far:
                    best_acc = h
                verdict = ("stable, accurate" if accurate else "stable") if stable else "UNSTABLE (oscillates)"
                out(f"{kind:8s} {h:7.0e} {err['s_finger']:11.3g} {err['f_contact']:13.3g} {err['f_ag']:14.3g} "
                    f"{tv_v:11.2f} {tv_cap:15.2f} {peak_v:13.2f} {dt_run:7.2f}  {verdict}")
        finally:
            cp.close()
        largest[kind] = (best, best_acc)
    out(f"largest stable step (it and every smaller step stable) / largest accurate step (max|ds| <= {max_ds:g} m):")
    for kind, (h, ha) in largest.items():
        out(f"  {kind:8s} {'none' if h is None else f'{h:g} s':>8s} / {'none' if ha is None else f'{ha:g} s'}")
    return largest


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--amplitude", type=float, default=0.5, help="agonist excitation of the pulse (0..1)")
    ap.add_argument("--duration", type=float, default=0.3, help="simulated time, s")
    ap.add_argument("--max-ds", type=float, default=1e-4, help="largest finger deviation still called accurate, m")
    ap.add_argument("--steps", type=float, nargs="+", default=list(STEPS), help="communication steps to try, s")
    ap.add_argument("--held", action="store_true", help="hold the finger's inputs over each step (no interpolation)")
    ap.add_argument("--fmu-dir", type=Path, default=None,
                    help="use the FMUs in this folder as they are (default: build them if the sources changed)")
    a = ap.parse_args(argv)
    run(a.amplitude, a.duration, a.steps, max_ds=a.max_ds, fmu_dir=a.fmu_dir, interpolate=not a.held)


if __name__ == "__main__":
    main()
