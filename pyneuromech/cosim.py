"""Co-simulation master: one press of finger + agonist + antagonist + button.

Two paths give the same press (DESIGN.md §6):

- `FusedPress`: the composite Modelica model (`Examples.<Kind>Press`) exported as one FMU;
  the fast path used for learning.
- `CoupledPress`: the separate FMUs (finger, two instances of the Hill muscle, a button —
  ours or any FMU meeting the contract in `fmus/README.md`) coupled by this master at a
  fixed communication step, Gauss–Seidel order muscles -> finger -> button.

Both take the excitation of each muscle as samples on a neural grid (`dt_neural`, held
constant between samples) and return a dict of equally spaced arrays on the recording grid.
Instances are created once and re-initialised with `fmi2Reset` between presses.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .fmi import FMUError, Slave

#: Signals recorded for every press (names as in the composite FMUs and fmus/README.md).
SIGNALS = ("s_finger", "v_finger", "f_contact", "delta", "s_cap", "v_cap", "x_b",
           "f_ag", "f_an", "a_ag", "a_an", "fc_ag", "fc_an")

BUTTON_INPUTS = ("f_contact", "s_finger")
BUTTON_OUTPUTS = ("s_cap", "v_cap", "x_b")
BUTTON_PARAMETERS = ("x_make", "x_break")


def _check_run(duration: float, h: float, dt_neural: float, u_ag, u_an) -> int:
    if not (h > 0 and duration > 0 and dt_neural > 0):
        raise FMUError(f"duration ({duration}), step ({h}) and neural step ({dt_neural}) must be > 0")
    if len(u_ag) == 0 or len(u_an) == 0:
        raise FMUError("the excitation signals are empty; give at least one sample per muscle")
    return int(round(duration / h))


def _held(samples: np.ndarray, dt_neural: float, t: float) -> float:
    k = min(int(t / dt_neural + 1e-9), len(samples) - 1)
    return float(samples[k])


class FusedPress:
    """The composite press system as one FMU (the fast path)."""

    def __init__(self, fmu: str | Path):
        self.slave = Slave(fmu, "press")
        self._in = self.slave.port(["u_ag", "u_an"])
        self._out = self.slave.port(list(SIGNALS))
        self.x_make = self.slave.start_value("x_make")
        self.x_break = self.slave.start_value("x_break")

    def run(self, s_start: float, u_ag: np.ndarray, u_an: np.ndarray, *, duration: float,
            dt_neural: float = 1e-3, h: float = 1e-3, parameters: dict | None = None) -> dict:
        n = _check_run(duration, h, dt_neural, u_ag, u_an)
        params = {"s_start": s_start, **(parameters or {})}
        self.slave.start(params)
        self.slave.set(self._in, (float(u_ag[0]), float(u_an[0])))
        rec = np.empty((n + 1, len(SIGNALS)))
        rec[0] = self.slave.get(self._out)
        for k in range(n):
            t = k * h
            self.slave.set(self._in, (_held(u_ag, dt_neural, t), _held(u_an, dt_neural, t)))
            self.slave.do_step(t, h)
            rec[k + 1] = self.slave.get(self._out)
        if not np.all(np.isfinite(rec)):
            raise FMUError(f"{self.slave.path.name}: the simulation produced non-finite values; "
                           f"lower the command amplitude or the step")
        out = {name: rec[:, i].copy() for i, name in enumerate(SIGNALS)}
        out["t"] = np.arange(n + 1) * h
        out["x_make"] = float(params.get("x_make", self.x_make))
        out["x_break"] = float(params.get("x_break", self.x_break))
        return out

    def close(self) -> None:
        self.slave.close()


class CoupledPress:
    """Separate finger, muscle (x2) and button FMUs coupled at a fixed communication step."""

    def __init__(self, finger: str | Path, muscle: str | Path, button: str | Path):
        from .contract import check_button

        check_button(button, str(button))  # before any instance exists: nothing to leak
        self.finger = self.agonist = self.antagonist = self.button = None
        try:
            self.finger = Slave(finger, "finger")
            self.agonist = Slave(muscle, "agonist")
            self.antagonist = Slave(muscle, "antagonist")
            self.button = Slave(button, "button")
        except Exception:
            self.close()
            raise
        L0 = self.agonist.start_value("L0")
        if L0 is None or not L0 > 0:
            self.close()
            raise FMUError(f"{Path(muscle).name}: the muscle FMU has no positive parameter 'L0' (rest length)")
        self.L0 = L0
        self._f_in = self.finger.port(["f_drive", "s_cap", "v_cap"])
        self._f_out = self.finger.port(["s_finger", "v_finger", "f_contact", "delta"])
        self._m_in = [m.port(["u", "l", "ldot"]) for m in (self.agonist, self.antagonist)]
        self._m_out = [m.port(["f", "a", "f_c"]) for m in (self.agonist, self.antagonist)]
        self._b_in = self.button.port(list(BUTTON_INPUTS))
        self._b_out = self.button.port(list(BUTTON_OUTPUTS))
        self.x_make = self.button.start_value("x_make")
        self.x_break = self.button.start_value("x_break")
        self._has_start = self.button.has("s_finger_start")

    def run(self, s_start: float, u_ag: np.ndarray, u_an: np.ndarray, *, duration: float,
            dt_neural: float = 1e-3, h: float = 1e-4, record_every: int = 10,
            parameters: dict | None = None) -> dict:
        n = _check_run(duration, h, dt_neural, u_ag, u_an)
        if record_every < 1:
            raise FMUError(f"record_every must be >= 1 (got {record_every})")
        p = dict(parameters or {})
        bparams = {k: p.pop(k) for k in list(p) if self.button.has(k)}
        if self._has_start:
            bparams.setdefault("s_finger_start", s_start)
        self.finger.start({"s_start": s_start, **p})
        self.agonist.start()
        self.antagonist.start()
        self.button.start(bparams)
        rows = []
        L0 = self.L0
        # consistent inputs at t = 0 before the first record (no default-input artefacts)
        self.button.set(self._b_in, (0.0, s_start))
        bo = self.button.get(self._b_out).copy()
        self.finger.set(self._f_in, (0.0, bo[0], bo[1]))
        fo = self.finger.get(self._f_out).copy()
        self.button.set(self._b_in, (fo[2], fo[0]))
        bo = self.button.get(self._b_out).copy()
        mo = [np.zeros(3), np.zeros(3)]
        for i, m in enumerate((self.agonist, self.antagonist)):
            m.set(self._m_in[i], (_held((u_ag, u_an)[i], dt_neural, 0.0), L0, 0.0))

        def record():
            rows.append((fo[0], fo[1], fo[2], fo[3], bo[0], bo[1], bo[2],
                         mo[0][0], mo[1][0], mo[0][1], mo[1][1], mo[0][2], mo[1][2]))

        for i, m in enumerate((self.agonist, self.antagonist)):
            mo[i] = m.get(self._m_out[i]).copy()
        record()
        for k in range(n):
            t = k * h
            s, v = fo[0], fo[1]
            disp = s - s_start
            # agonist anchored L0 below the start pose, antagonist L0 above (DESIGN.md §3)
            lengths = ((L0 + disp, v), (L0 - disp, -v))
            for i, (m, u) in enumerate(((self.agonist, u_ag), (self.antagonist, u_an))):
                m.set(self._m_in[i], (_held(u, dt_neural, t), lengths[i][0], lengths[i][1]))
                m.do_step(t, h)
                mo[i] = m.get(self._m_out[i]).copy()
            self.finger.set(self._f_in, (-mo[0][0] + mo[1][0], bo[0], bo[1]))
            self.finger.do_step(t, h)
            fo = self.finger.get(self._f_out).copy()
            self.button.set(self._b_in, (fo[2], fo[0]))
            self.button.do_step(t, h)
            bo = self.button.get(self._b_out).copy()
            if (k + 1) % record_every == 0:
                record()
        rec = np.asarray(rows)
        if not np.all(np.isfinite(rec)):
            raise FMUError("the coupled simulation produced non-finite values; lower the communication step")
        out = {name: rec[:, i] for i, name in enumerate(SIGNALS)}
        out["t"] = np.arange(len(rows)) * h * record_every
        out["x_make"] = float(bparams.get("x_make", self.x_make))
        out["x_break"] = float(bparams.get("x_break", self.x_break))
        return out

    def close(self) -> None:
        for s in (self.finger, self.agonist, self.antagonist, self.button):
            if s is not None:
                s.close()
