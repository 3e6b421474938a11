"""MLE cue integration of the single-cue p-centers (paper "Probabilistic Cue Integration
with MLE", Eq. 6): pc_o = Σ w_i pc_i, w_i = (1/σ_i²) / Σ_j (1/σ_j²), Var(pc_o) = 1/Σ(1/σ_i²).

Where σ_i² comes from (the paper does not say; it must be something the model can know):
- σ_i² is the variance of cue i's timing *given the stimulus*, caused by that sensor's own
  noise (as in Ernst & Banks' cue integration, the paper's refs [17, 18]); it is NOT the
  across-press spread of pc_i, which the perceiver cannot observe within one press.
- Mechanoreception / proprioception: the sensor model estimates it itself, by a parametric
  bootstrap: re-draw that modality's noise (σ_m resp. σ_p per sample) K times (default 32)
  on the signal it actually observed, take the peak time of each re-draw and their sample
  variance (ddof=1).  A receptor system knows its own noise level and its signal, so this is
  knowable; indentation and retraction are each re-drawn K times on the one rate signal.
- The estimate is floored at the quantisation variance dt²/12 (a peak located to one sample
  is uncertain by ±dt/2 uniformly); so weights depend on the communication step when the
  sensor noise is small against the signal (true for Table 1's σ_m, σ_p at dt = 1 ms).
- Audio / visual: the known latency variances σ_a², σ_v² (the onset is a single event).
- Speed: noise is re-drawn only on the samples that can win the argmax, those within 12 σ of
  the observed peak (a re-draw exceeds 6 σ with probability ~1e-9), as one K×m array.
- Missing cues (NaN / None p-center, or NaN variance) get weight 0 and are skipped; with no
  cue at all pc_o is NaN (the objective then charges its documented penalty).
- `variances="table1"` instead uses Table 1's noise values themselves as σ_i (mixing units:
  m/s, m and s), one literal reading of Eq. 6: mechanoreception then dominates wherever there
  is contact, and proprioception (not audition) wherever there is none (mid-air).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .sensing import CUE_NAMES, Observation, SensoryNoise, observe
from .trajectory import Trajectory

#: Default number of bootstrap re-draws per cue.
K_REDRAWS: int = 32
_WIN_SIGMAS: float = 12.0


def _present(pc: float | None, var: float | None) -> bool:
    return (
        pc is not None
        and var is not None
        and math.isfinite(pc)
        and math.isfinite(var)
    )


def integrate(
    pcs: Mapping[str, float | None], variances: Mapping[str, float | None]
) -> tuple[float, dict[str, float]]:
    """MLE integrated p-center (Eq. 6) and the weights (0 for missing cues); NaN if none."""
    keys = [k for k in pcs if _present(pcs[k], variances.get(k))]
    for k in keys:
        if variances[k] <= 0.0:
            raise ValueError(f"variance of cue {k!r} must be > 0, got {variances[k]}")
    weights = {k: 0.0 for k in pcs}
    if not keys:
        return float("nan"), weights
    prec = np.array([1.0 / variances[k] for k in keys])
    w = prec / prec.sum()
    for k, wk in zip(keys, w):
        weights[k] = float(wk)
    pc_o = float(np.dot(w, [pcs[k] for k in keys]))
    return pc_o, weights


def integrated_variance(
    pcs: Mapping[str, float | None], variances: Mapping[str, float | None]
) -> float:
    """Variance of the MLE estimate, 1 / Σ(1/σ_i²) over the present cues; NaN if none."""
    prec = [1.0 / variances[k] for k in pcs if _present(pcs[k], variances.get(k))]
    return float(1.0 / sum(prec)) if prec else float("nan")


def _peak_time_variances(
    y: np.ndarray,
    t: np.ndarray,
    sigma: float,
    rng: np.random.Generator,
    k: int,
    floor: float,
    modes: tuple[str, ...],
) -> dict[str, float]:
    """Bootstrap variance of argmax ('max') and/or argmin ('min') time of y + N(0, σ)."""
    out: dict[str, float] = {}
    for mode in modes:
        z = y if mode == "max" else -y
        cand = np.flatnonzero(z >= z.max() - _WIN_SIGMAS * sigma)
        if cand.size == 1 or sigma == 0.0:
            out[mode] = floor
            continue
        draws = z[cand][None, :] + rng.normal(0.0, sigma, (k, cand.size))
        times = t[cand][np.argmax(draws, axis=1)]
        out[mode] = max(floor, float(np.var(times, ddof=1)))
    return out


def cue_variances(
    obs: Observation,
    rng: np.random.Generator,
    noise: SensoryNoise = SensoryNoise(),
    k: int = K_REDRAWS,
) -> dict[str, float]:
    """σ_i² (s²) of each cue of one observed press, NaN for a missing cue (see module doc)."""
    floor = obs.dt**2 / 12.0
    nan = float("nan")
    out = dict.fromkeys(CUE_NAMES, nan)
    mech_modes = tuple(m for m, h in (("max", obs.has_indent), ("min", obs.has_retract)) if h)
    if mech_modes:
        v = _peak_time_variances(obs.rate, obs.t, noise.sigma_m, rng, k, floor, mech_modes)
        out["mech_indent"] = v.get("max", nan)
        out["mech_retract"] = v.get("min", nan)
    if obs.has_proprio:
        v = _peak_time_variances(obs.travel, obs.t, noise.sigma_p, rng, k, floor, ("max",))
        out["proprio"] = v["max"]
    if math.isfinite(obs.audio):
        out["audio"] = noise.sigma_a**2
    if math.isfinite(obs.visual):
        out["visual"] = noise.sigma_v**2
    return out


@dataclass(frozen=True)
class Percept:
    """Everything the perceiver concludes from one press (paper: "Sensory Feedback and
    Computation of p-Centers", Eq. 6), times in s from the start of the press window:

    - ``pcs``: each cue's p-center (``mech_indent``, ``mech_retract``: the peaks of the
      rectified pulp compression's indentation and retraction; ``proprio``: of the finger's
      displacement; ``audio``, ``visual``: the feedback onsets), NaN where the cue is missing;
    - ``variances``: the variance (s²) the perceiver gives each cue (NaN if missing; how it
      is obtained: the module doc), ``weights`` its MLE weight (Eq. 6: 0 for a missing cue,
      the present ones summing to 1);
    - ``pc_o``: the integrated p-center, NaN if no cue is present; ``variance``: its variance.
    """

    pcs: dict[str, float]
    variances: dict[str, float]
    weights: dict[str, float]
    pc_o: float
    variance: float


def perceive(
    traj: Trajectory,
    activation_time: float | None,
    rng: np.random.Generator,
    noise: SensoryNoise = SensoryNoise(),
    k: int = K_REDRAWS,
    variances: str = "sensor",
) -> Percept:
    """Sense one press, estimate each cue's variance, and integrate (Eq. 6)."""
    obs = observe(traj, activation_time, rng, noise)
    pcs = obs.p_centers()
    if variances == "sensor":
        var = cue_variances(obs, rng, noise, k)
    elif variances == "table1":
        var = {"mech_indent": noise.sigma_m**2, "mech_retract": noise.sigma_m**2,
               "proprio": noise.sigma_p**2, "audio": noise.sigma_a**2, "visual": noise.sigma_v**2}
    else:
        raise ValueError(f"unknown cue-variance model {variances!r}; use 'sensor' or 'table1'")
    pc_o, w = integrate(pcs, var)
    return Percept(pcs, var, w, pc_o, integrated_variance(pcs, var))
