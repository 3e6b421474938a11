"""One simulated press attempt, as the science modules see it.

Conventions (docs/DESIGN.md §1): time in s from the start of the press window (t = 0 is the
moment the command is issued), one vertical axis in metres, positive up; button travel and
pulp compression are positive down / positive when compressed.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

import numpy as np

_REQUIRED_ARRAYS = ("t", "s_finger", "v_finger", "delta", "f_contact", "x_b", "f_ag")
_OPTIONAL_ARRAYS = ("f_an", "a_ag", "a_an", "s_cap", "v_cap", "fc_ag", "fc_an")
_SCALARS = ("x_make", "x_break")


@dataclass(frozen=True)
class Trajectory:
    """Equally sampled signals of one press attempt.

    t: s; s_finger: m (finger pulp surface, up positive); v_finger: m/s; delta: pulp
    compression, m, >= 0; f_contact: N, >= 0; x_b: transducer signal (travel m, or contact
    area m² for touch, or fingertip travel for mid-air); f_ag / f_an: muscle tensions, N;
    a_ag / a_an: activations 0..1; fc_ag / fc_an: contractile (active) forces a·F_l·F_v, N;
    s_cap / v_cap: cap position / velocity; x_make / x_break:
    the transducer thresholds of the activation event (DESIGN.md §4).
    """

    t: np.ndarray
    s_finger: np.ndarray
    v_finger: np.ndarray
    delta: np.ndarray
    f_contact: np.ndarray
    x_b: np.ndarray
    f_ag: np.ndarray
    x_make: float
    x_break: float
    f_an: np.ndarray | None = None
    a_ag: np.ndarray | None = None
    a_an: np.ndarray | None = None
    s_cap: np.ndarray | None = None
    v_cap: np.ndarray | None = None
    fc_ag: np.ndarray | None = None
    fc_an: np.ndarray | None = None

    @property
    def muscle_force(self) -> np.ndarray:
        """The agonist's active (contractile) force a·F_l·F_v if recorded, else its tension."""
        return self.fc_ag if self.fc_ag is not None else self.f_ag

    def __post_init__(self) -> None:
        n = None
        for name in _REQUIRED_ARRAYS + _OPTIONAL_ARRAYS:
            value = getattr(self, name)
            if value is None:
                continue
            arr = np.asarray(value, dtype=float)
            if arr.ndim != 1:
                raise ValueError(f"Trajectory.{name} must be 1-D, got shape {arr.shape}")
            if n is None:
                n = arr.size
            elif arr.size != n:
                raise ValueError(f"Trajectory.{name} has {arr.size} samples, t has {n}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if n is None or n < 2:
            raise ValueError("Trajectory needs at least 2 samples")
        steps = np.diff(self.t)
        if not np.all(steps > 0) or not np.allclose(steps, steps[0], rtol=1e-6, atol=1e-12):
            raise ValueError("Trajectory.t must be strictly increasing and equally spaced")
        object.__setattr__(self, "x_make", float(self.x_make))
        object.__setattr__(self, "x_break", float(self.x_break))

    @property
    def dt(self) -> float:
        """Sample spacing, s."""
        return float(self.t[1] - self.t[0])

    @property
    def n(self) -> int:
        return int(self.t.size)

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any]) -> "Trajectory":
        """Build from any mapping holding the field names (extra keys are ignored)."""
        names = {f.name for f in fields(cls)}
        return cls(**{k: m[k] for k in names if k in m})

    def to_csv(self, path: str | Path) -> None:
        """Write one column per present array; the scalars go in a leading '#' comment."""
        cols = [c for c in _REQUIRED_ARRAYS + _OPTIONAL_ARRAYS if getattr(self, c) is not None]
        data = np.column_stack([getattr(self, c) for c in cols])
        with open(path, "w", newline="") as fh:
            fh.write(f"# x_make={self.x_make!r},x_break={self.x_break!r}\n")
            w = csv.writer(fh)
            w.writerow(cols)
            w.writerows(data.tolist())

    @classmethod
    def from_csv(cls, path: str | Path) -> "Trajectory":
        """Read what `to_csv` wrote."""
        with open(path, newline="") as fh:
            meta = fh.readline().lstrip("#").strip()
            scalars = {k: float(v) for k, v in (kv.split("=") for kv in meta.split(","))}
            rows = list(csv.reader(fh))
        header, body = rows[0], np.array(rows[1:], dtype=float)
        arrays = {name: body[:, i] for i, name in enumerate(header)}
        return cls(**arrays, **scalars)


#: The features of a press on its DV curve (paper Fig. 10): the tactile bump in the compress
#: (TBC) and release (TBR) phases, the button ground (G), and the activation (make).
DV_FEATURES = ("TBC", "TBR", "G", "make")
#: ... as a figure's legend names them
DV_FEATURE_LABELS = {"TBC": "TBC: tactile bump, compress", "TBR": "TBR: tactile bump, release",
                     "G": "G: button ground", "make": "activation (make)"}


def dv_features(tr: Trajectory, *, tbc: float | None = None, tbr: float | None = None,
                x_bottom: float | None = None, activation_time: float | None = None) -> dict[str, int]:
    """Sample indices of the paper's Fig. 10 features on one press (those it has): TBC, the
    cap first passing the press branch's bump travel ``tbc`` (m) on the way down; TBR, the cap
    passing the release branch's bump ``tbr`` on the way up after its deepest point; G, that
    deepest point, if the cap reached the bottom stop ``x_bottom``; make, the activation."""
    out: dict[str, int] = {}
    if tr.s_cap is not None:
        travel = -np.asarray(tr.s_cap, float)
        deepest = int(np.argmax(travel))
        if tbc is not None and travel[deepest] >= tbc:
            out["TBC"] = int(np.argmax(travel[:deepest + 1] >= tbc))
        if tbr is not None and travel[deepest] >= tbr:
            up = np.flatnonzero(travel[deepest:] <= tbr)
            if up.size:
                out["TBR"] = deepest + int(up[0])
        if x_bottom is not None and travel[deepest] >= x_bottom:
            out["G"] = deepest
    if activation_time is not None and np.isfinite(activation_time):
        out["make"] = min(tr.n - 1, int(np.searchsorted(tr.t, activation_time - 1e-12)))
    return out


def dv_feature_summary(trajs, features) -> dict[str, dict[str, float]]:
    """Per Fig. 10 feature (`dv_features` of each press): in how many presses it occurs, and
    the mean time (ms from the command), finger displacement from its start (mm) and finger
    velocity (m/s, down +, with its SD) there; what a DV curve of human presses is compared at."""
    out: dict[str, dict[str, float]] = {}
    for name in DV_FEATURES:
        at = [(tr, f[name]) for tr, f in zip(trajs, features) if name in f]
        if not at:
            continue
        v = np.array([-tr.v_finger[i] for tr, i in at])
        out[name] = {"presses": len(at),
                     "time_ms": float(np.mean([tr.t[i] for tr, i in at]) * 1e3),
                     "displacement_mm": float(np.mean([tr.s_finger[0] - tr.s_finger[i] for tr, i in at]) * 1e3),
                     "velocity_m_s": float(np.mean(v)),
                     "velocity_sd_m_s": float(np.std(v, ddof=1)) if v.size > 1 else float("nan")}
    return out
