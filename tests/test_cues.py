"""MLE cue integration (paper Eq. 6) and the model's own cue-variance estimates."""

import math
import time

import numpy as np
import pytest

from pyneuromech.cues import cue_variances, integrate, integrated_variance, perceive
from pyneuromech.sensing import Observation, SensoryNoise

from test_sensing import DT, T, bump_trajectory


def test_textbook_two_cue_weights():
    pcs, var = {"a": 0.0, "b": 1.0}, {"a": 1.0, "b": 4.0}   # sigma 1 and 2
    pc_o, w = integrate(pcs, var)
    assert w["a"] == pytest.approx(0.8) and w["b"] == pytest.approx(0.2)
    assert pc_o == pytest.approx(0.2)
    assert integrated_variance(pcs, var) == pytest.approx(0.8)


def test_integrated_estimate_beats_best_single_cue_monte_carlo():
    rng = np.random.default_rng(0)
    n, truth = 20000, 0.3
    c1 = truth + rng.normal(0, 1.0, n)
    c2 = truth + rng.normal(0, 2.0, n)
    est = np.array([integrate({"a": a, "b": b}, {"a": 1.0, "b": 4.0})[0] for a, b in zip(c1, c2)])
    v = est.var(ddof=1)
    assert v < c1.var(ddof=1)
    assert abs(v - 0.8) < 4 * 0.8 * math.sqrt(2 / (n - 1))   # matches 1/sum(1/var)
    assert abs(est.mean() - truth) < 4 * math.sqrt(0.8 / n)


def test_missing_cues_are_skipped():
    pcs = {"a": 0.1, "b": float("nan"), "c": None, "d": 0.5}
    var = {"a": 1.0, "b": 1.0, "c": 1.0, "d": float("nan")}
    pc_o, w = integrate(pcs, var)
    assert pc_o == pytest.approx(0.1) and w == {"a": 1.0, "b": 0.0, "c": 0.0, "d": 0.0}
    assert integrated_variance(pcs, var) == pytest.approx(1.0)
    pc_o, w = integrate({"a": float("nan")}, {"a": 1.0})
    assert math.isnan(pc_o) and w == {"a": 0.0}
    assert math.isnan(integrated_variance({}, {}))
    with pytest.raises(ValueError):
        integrate({"a": 0.1}, {"a": 0.0})


def _obs(travel, sigma_rate_signal=None):
    z = np.zeros_like(T)
    return Observation(t=T, rate=z if sigma_rate_signal is None else sigma_rate_signal,
                       travel=travel, has_indent=sigma_rate_signal is not None,
                       has_retract=sigma_rate_signal is not None, has_proprio=True,
                       audio=0.33, visual=float("nan"))


def test_bootstrap_variance_matches_monte_carlo_peak_variance():
    # a peaked signal under noise large enough to move the argmax over several samples
    y = -((T - 0.4) ** 2)                      # curvature 2 per s²: 1 ms off = 1e-6
    sigma = 2e-5
    noise = SensoryNoise(sigma_p=sigma)
    var = cue_variances(_obs(y), np.random.default_rng(1), noise, k=4000)["proprio"]
    rng = np.random.default_rng(2)
    mc = T[np.argmax(y[None, :] + rng.normal(0, sigma, (4000, T.size)), axis=1)]
    ratio = var / mc.var(ddof=1)
    assert var > DT**2 / 12
    assert 0.85 < ratio < 1.15                  # SE of a variance at n = 4000 is ~2 %


def test_variance_floor_and_latency_variances():
    noise = SensoryNoise()
    g = np.exp(-((T - 0.3) ** 2) / (2 * 0.02**2))
    var = cue_variances(_obs(4e-3 * g, np.gradient(1.5e-3 * g, DT)), np.random.default_rng(3),
                        noise)
    floor = DT**2 / 12
    assert var["mech_indent"] == floor and var["mech_retract"] == floor   # σ_m negligible
    assert var["proprio"] == pytest.approx(floor)
    assert var["audio"] == noise.sigma_a**2
    assert math.isnan(var["visual"])


def test_perceive_end_to_end_and_fast():
    tr = bump_trajectory()
    p = perceive(tr, 0.29, np.random.default_rng(4))
    assert sum(p.weights.values()) == pytest.approx(1.0)
    assert all(p.weights[k] > 0 for k in p.pcs)
    # the three sample-quantised body cues dominate the 0.5 ms-SD audio and 20 ms visual
    assert p.weights["visual"] < 1e-3 and p.weights["mech_indent"] > p.weights["audio"]
    assert p.variance < min(p.variances.values())
    none = perceive(bump_trajectory(contact=False), None, np.random.default_rng(5))
    assert none.weights["proprio"] == 1.0 and none.pc_o == none.pcs["proprio"]
    t0 = time.perf_counter()
    for i in range(20):
        perceive(tr, 0.29, np.random.default_rng(i))
    assert (time.perf_counter() - t0) / 20 < 0.02   # well under the physics' cost per press


def test_table1_variances_weight_the_cues_by_table_1():
    """variances="table1": σ_i are Table 1's values, so with contact mechanoreception takes
    (almost) all the weight, and without contact proprioception does, not audition."""
    n = SensoryNoise()
    p = perceive(bump_trajectory(), 0.29, np.random.default_rng(4), variances="table1")
    inv = {"m": 1 / n.sigma_m**2, "p": 1 / n.sigma_p**2, "a": 1 / n.sigma_a**2, "v": 1 / n.sigma_v**2}
    total = 2 * inv["m"] + inv["p"] + inv["a"] + inv["v"]
    assert p.weights["mech_indent"] == pytest.approx(inv["m"] / total, rel=1e-9)
    assert p.weights["mech_retract"] == pytest.approx(inv["m"] / total, rel=1e-9)
    assert p.weights["mech_indent"] + p.weights["mech_retract"] > 0.9999
    q = perceive(bump_trajectory(contact=False), 0.29, np.random.default_rng(4), variances="table1")
    assert q.weights["mech_indent"] == 0.0
    w = {"proprio": 1 / n.sigma_p**2, "audio": 1 / n.sigma_a**2, "visual": 1 / n.sigma_v**2}
    assert q.weights["proprio"] == pytest.approx(w["proprio"] / sum(w.values()), rel=1e-9)
    assert q.weights["proprio"] > 0.999
    with pytest.raises(ValueError):
        perceive(bump_trajectory(), 0.29, np.random.default_rng(4), variances="guess")
