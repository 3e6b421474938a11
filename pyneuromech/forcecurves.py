"""Measured force–displacement curves of key switches, as FD tables for a button model.

Reads the column layout of ThereminGoat's force-curve measurements (tidy copy by
jsejcksn/force-curves-tidy): ``force`` in gram-force, ``displacement`` in mm, ``judge``,
``name``; rows in measurement order, a press to bottom-out followed by the release.
The data are ThereminGoat's (https://github.com/ThereminGoat/force-curves); any figure or
table made from them must say so. pyneuromech ships none of them.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

GF = 9.80665e-3  # N per gram-force
CREDIT = "Force curves: ThereminGoat, https://github.com/ThereminGoat/force-curves"


class ForceCurveError(ValueError):
    """A force-curve file is missing, malformed or physically implausible."""


@dataclass(frozen=True)
class ForceCurve:
    """Press and release branches on one travel grid (m, N)."""

    name: str
    travel: np.ndarray  # m, increasing from 0
    press: np.ndarray  # N
    release: np.ndarray  # N

    def force(self, x: float, pressing: bool = True) -> float:
        return float(np.interp(x, self.travel, self.press if pressing else self.release))


def _branch(d: np.ndarray, f: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Median force in bins around each grid point (the raw signal has ±0.1 gf noise)."""
    half = 0.5 * (grid[1] - grid[0])
    out = np.empty_like(grid)
    for i, g in enumerate(grid):
        sel = np.abs(d - g) <= half
        out[i] = np.median(f[sel]) if sel.any() else np.nan
    ok = np.isfinite(out)
    if ok.sum() < 2:
        raise ForceCurveError("too few samples on a branch")
    return np.interp(grid, grid[ok], out[ok])


def load(path: str | Path, n: int = 81, max_travel: float | None = None) -> ForceCurve:
    """Load one measured curve and resample both branches on ``n`` travel points."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise ForceCurveError(f"{path}: cannot read ({exc.strerror}); check the path") from None
    if not rows or not {"force", "displacement"} <= set(rows[0]):
        raise ForceCurveError(f"{path}: not a force-curve CSV (needs columns force, displacement)")
    try:
        f = np.array([float(r["force"]) for r in rows]) * GF
        d = np.array([float(r["displacement"]) for r in rows]) * 1e-3
    except (TypeError, ValueError) as exc:
        raise ForceCurveError(f"{path}: a non-numeric force or displacement ({exc}); the file is corrupt") from None
    if d.size < 20 or not np.all(np.isfinite(f)) or not np.all(np.isfinite(d)):
        raise ForceCurveError(f"{path}: too few or non-finite samples; the file is corrupt")
    k = int(np.argmax(d))
    if k < 10 or d.size - k < 10:
        raise ForceCurveError(f"{path}: no press followed by a release (peak travel at row {k + 2})")
    top = d[k] if max_travel is None else min(d[k], max_travel)
    grid = np.linspace(0.0, top, n)
    press = _branch(d[: k + 1], f[: k + 1], grid)
    release = _branch(d[k:], f[k:], grid)
    name = rows[0].get("name") or path.stem
    return ForceCurve(name=name, travel=grid, press=np.maximum(press, 0.0), release=np.maximum(release, 0.0))
