"""The experiment protocol end to end on the real FMUs: path agreement, determinism, the
noise-free limit, and the ergonomics weight ω (paper "Results: Muscle Forces", Fig. 9)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from pyneuromech.protocol import Settings, simulate_press, train
from pyneuromech.sensing import SensoryNoise



@pytest.mark.parametrize("button", ["linear", "tactile", "touch", "midair"])
def test_fused_and_separate_fmus_give_the_same_press(fmu_dir, button):
    """Same seed, same command: the composite FMU and the four FMUs coupled by the master
    agree. At h = 0.1 ms (the default of the separate path): activation within 2 ms, finger
    position within 0.3 mm, pulp compression within 0.15 mm, proprioceptive/audio/visual
    p-centers within 3 ms, peak active muscle force within 3 %. The coupling converges: on the
    key switches, with the finger's inputs interpolated (the default, DESIGN.md §6), both steps
    are within 10 um of the fused path (measured 0.6-5.5 um), and with them held (first order)
    halving h to 0.05 ms must shrink the position and compression errors by >= 1.6x (measured
    47-60 um at 0.1 ms); on touch and mid-air (second order) both steps are within 2 um.
    (The mechanoreceptive p-center is not compared: on the tactile button impact and snap
    give two near-equal rate peaks, and which one is the larger may flip between paths.)"""
    cmd = (0.08, 0.9 if button in ("touch", "midair") else 0.3, 0.15)
    a = simulate_press(button, cmd, seed=3, path="fused")
    b = simulate_press(button, cmd, seed=3, path="coupled")
    c = simulate_press(button, cmd, seed=3, path="coupled", settings=Settings(h_coupled=5e-5))
    held = [simulate_press(button, cmd, seed=3, path="coupled", settings=Settings(h_coupled=h, interpolate_inputs=False))
            for h in (1e-4, 5e-5)] if button in ("linear", "tactile") else None
    assert a.start_height == b.start_height and a.onset == b.onset
    assert a.activation_time is not None and b.activation_time is not None
    assert abs(a.activation_time - b.activation_time) < 2e-3
    ta, tb, tc = a.trajectory, b.trajectory, c.trajectory
    assert ta.t.shape == tb.t.shape == tc.t.shape
    for name, tol in (("s_finger", 3e-4), ("delta", 1.5e-4)):
        e1 = np.max(np.abs(getattr(ta, name) - getattr(tb, name)))
        e2 = np.max(np.abs(getattr(ta, name) - getattr(tc, name)))
        assert e1 < tol, name
        if button in ("linear", "tactile"):
            assert e1 < 1e-5 and e2 < 1e-5, (name, e1, e2)
            h1, h2 = (np.max(np.abs(getattr(ta, name) - getattr(p.trajectory, name))) for p in held)
            assert 1e-5 < h1 < tol and h2 < h1 / 1.6, (name, h1, h2)
        else:  # second order: both steps agree within 2 um (measured <= 0.4 um), near the
            # fused path's own accuracy, so the error no longer halves with the step
            assert e1 < 2e-6 and e2 < 2e-6, name
    fa, fb = ta.muscle_force.max(), tb.muscle_force.max()
    assert abs(fa - fb) < 0.03 * fa
    for k in ("proprio", "audio", "visual"):
        pa, pb = a.percept.pcs[k], b.percept.pcs[k]
        assert math.isnan(pa) == math.isnan(pb), k
        if not math.isnan(pa):
            assert abs(pa - pb) < 3e-3, k


def test_training_is_bit_for_bit_repeatable(fmu_dir, tmp_path):
    r1 = train("linear", trials=12, seed=5, out=tmp_path / "a", progress=None, figures=False,
               settings=Settings(test_presses=10))
    r2 = train("linear", trials=12, seed=5, out=tmp_path / "b", progress=None, figures=False,
               settings=Settings(test_presses=10))
    j1 = json.loads((tmp_path / "a" / "result.json").read_text())
    j2 = json.loads((tmp_path / "b" / "result.json").read_text())
    for j in (j1, j2):
        j.pop("seconds")
    assert j1 == j2
    r3 = train("linear", trials=12, seed=6, progress=None, figures=False, settings=Settings(test_presses=10))
    assert r3["command"] != r1["command"]
    assert r1["history"] == r2["history"]
    # without hindsight points too (the default has them); the trials of the initial design
    # are the same either way
    h = [train("linear", trials=12, seed=5, progress=None, figures=False,
               settings=Settings(test_presses=10, hindsight=False)) for _ in range(2)]
    assert h[0]["command"] == h[1]["command"] and h[0]["history"] == h[1]["history"]
    def told(hist):
        return [{k: v for k, v in e.items() if k not in ("hindsight_score", "hindsight_x")} for e in hist]

    assert told(h[0]["history"])[:10] == told(r1["history"])[:10] and told(h[0]["history"]) != told(r1["history"])
    assert 10 <= r1["learner"]["hindsight_points"] <= 12 and h[0]["learner"]["hindsight_points"] == 0
    assert all(e["hindsight_score"] is None for e in h[0]["history"])
    # the median p-center minimises Eq. 3 over a trial's attempts: never above the trial's score
    hs = [(e["score"], e["hindsight_score"]) for e in r1["history"] if e["hindsight_score"] is not None]
    assert len(hs) == r1["learner"]["hindsight_points"] and all(b <= a + 1e-12 for a, b in hs)


def _scaled(scale: float) -> Settings:
    """Every noise source of the model (neural, four senses, start height) times `scale`."""
    n = SensoryNoise()
    return Settings(sigma_n=0.05 * scale, start_sd_on_cap=1e-3 * scale, start_sd_hover=7e-3 * scale,
                    noise=SensoryNoise(sigma_m=n.sigma_m * scale, sigma_p=n.sigma_p * scale,
                                       sigma_a=n.sigma_a * scale, sigma_v=n.sigma_v * scale))


@pytest.mark.parametrize("button", ["tactile", "midair"])
def test_perceptual_error_falls_toward_zero_with_the_noise(fmu_dir, button):
    """Paper "Future Work": "without noise, a button can be activated with arbitrary
    precision ... lowering sensory noise parameters to 1e-9 reduces perceptual error to the
    order of 1.5e-6 s". One command, 24 presses per noise level, pc_e set where a converged
    learner puts it (the median integrated p-center): the mean perceptual error falls with
    every tenfold cut of all noise sources and is below 10 us at 1e-9 of the nominal noise."""
    from pyneuromech.protocol import Presser
    from pyneuromech.neural import Command

    cmd = Command(0.1, 0.6 if button == "midair" else 0.3, 0.15)
    errors = []
    for scale in (1.0, 0.1, 0.01, 1e-9):
        p = Presser(button, settings=_scaled(scale))
        try:
            pco = np.array([p.press(cmd, 0.0, np.random.default_rng([7, i])).percept.pc_o for i in range(24)])
        finally:
            p.close()
        assert np.all(np.isfinite(pco))
        errors.append(float(np.mean(np.abs(pco - np.median(pco)))))
    assert all(a > b for a, b in zip(errors, errors[1:])), errors
    assert errors[0] > 5e-3  # nominal noise: milliseconds to tens of milliseconds
    assert errors[-1] < 1e-5, errors


def test_learning_without_noise_gives_deterministic_presses(fmu_dir):
    """With every noise source at 1e-9 the learned command's 40 test presses are the same
    press: no spread of perceptual error or activation time; with nominal noise and the same
    budget and seed the spread is tens of milliseconds."""
    noisy = train("tactile", trials=20, seed=2, progress=None, figures=False, settings=Settings(test_presses=40))
    quiet = train("tactile", trials=20, seed=2, progress=None, figures=False,
                  settings=_scaled(1e-9).with_(test_presses=40))
    assert quiet["perceptual_error_sd_ms"] < 1e-2
    assert quiet["activation_time_sd_ms"] < 1e-2 or math.isnan(quiet["activation_time_sd_ms"])
    assert quiet["activation_success"] in (0.0, 1.0)
    assert noisy["perceptual_error_sd_ms"] > 5.0 and noisy["activation_time_sd_ms"] > 10.0
    # the realised objective of the test presses: in the quiet run exactly E_P + E_A + E_C +
    # ω F of the one repeated press
    assert quiet["test_score"] == pytest.approx(
        quiet["perceptual_error_ms"] / 1e3 + (1.0 - quiet["activation_success"])
        + (1.0 - quiet["contact_rate"]) + 0.33 * quiet["peak_muscle_force_n"], abs=1e-9)


def test_lower_omega_raises_force_and_velocity(fmu_dir):
    """Paper: ω = 0 raises the tactile button's peak force (2.45 N vs 1.41 N at ω = 0.33),
    and a lower ω raises peak velocity (Fig. 9). Measured here (40 trials, seeds 1-3):
    1.3-1.7 N at ω = 0.33 against 4.3-9.2 N at ω = 0, and 0.12-0.15 against 0.28-0.43 m/s."""
    st = Settings(test_presses=30)
    hi = train("tactile", trials=40, omega=0.33, seed=1, progress=None, figures=False, settings=st)
    lo = train("tactile", trials=40, omega=0.0, seed=1, progress=None, figures=False, settings=st)
    assert lo["peak_muscle_force_n"] > 1.5 * hi["peak_muscle_force_n"]
    assert lo["peak_velocity_m_s"] > hi["peak_velocity_m_s"]


def test_an_active_antagonist_pulls_the_finger_back_up(fmu_dir):
    """Paper "Objective Function": "more determinate pull-up motion can be achieved by adding
    similar parameters for the antagonist muscle (A-)". Same agonist command and seed, plus an
    antagonist pulse after it: the antagonist's active force rises from 0, and the finger
    lifts off the cap sooner and comes up faster than with a passive antagonist."""
    from pyneuromech.neural import Command

    quiet = _scaled(1e-9)
    passive = simulate_press("linear", Command(0.07, 0.3, 0.1), seed=1, settings=quiet)
    active = simulate_press("linear", Command(0.07, 0.3, 0.1, 0.14, 0.5, 0.1), seed=1, settings=quiet)
    tp, ta = passive.trajectory, active.trajectory
    assert np.max(tp.fc_an) == 0.0 and np.max(ta.fc_an) > 1.0
    assert np.max(ta.v_finger) > 1.5 * np.max(tp.v_finger)  # upward speed on the way back
    def lift_off(tr):  # first sample after the deepest compression where the pulp is free
        k = int(np.argmax(tr.delta))
        free = np.nonzero(tr.delta[k:] <= 1e-9)[0]
        return tr.t[k + free[0]] if free.size else np.inf
    assert lift_off(ta) < lift_off(tp) - 0.02


def test_table2_in_worker_processes_gives_the_same_table(fmu_dir, tmp_path):
    """--jobs trains buttons in parallel processes; every press has its own seeded stream,
    so the table is the same bit for bit as the sequential one."""
    from pyneuromech.experiments import table2

    st = Settings(test_presses=8)
    one = table2(trials=6, seed=3, out=tmp_path / "one", buttons=("linear", "midair"), settings=st, progress=None)
    two = table2(trials=6, seed=3, out=tmp_path / "two", buttons=("linear", "midair"), settings=st, progress=None,
                 jobs=2)
    for t in (one, two):
        for r in t["buttons"].values():
            r.pop("seconds")
    assert one == two
    assert (tmp_path / "two" / "midair" / "result.json").is_file()


def test_the_error_figure_draws_the_errors_the_table_reports(fmu_dir, tmp_path):
    """table2 draws table2.png and p_center_errors.png; the signed errors pc_o − pc_e that the
    second one histograms are those Table 2 summarises: their absolute values' mean and SD are
    the table's perceptual error and its SD."""
    from pyneuromech import plots
    from pyneuromech.protocol import nan_for_null
    from pyneuromech.experiments import table2

    table2(trials=3, seed=2, out=tmp_path, buttons=("tactile", "midair"), settings=Settings(test_presses=12),
           progress=None)
    for name in ("table2.png", "p_center_errors.png"):
        assert (tmp_path / name).stat().st_size > 10_000, name
    md = (tmp_path / "table2.md").read_text()  # its links open the figures it names
    links = [line for line in md.splitlines() if line.startswith("Figures: ")]
    assert len(links) == 1 and "[p_center_errors.png](p_center_errors.png)" in links[0]
    for name in ("table2.png", "p_center_errors.png", "dv_curves.png", "fd_curves.png"):
        assert f"({name})" in links[0] and (tmp_path / name).is_file()
    for b in ("tactile", "midair"):
        r = nan_for_null(json.loads((tmp_path / b / "result.json").read_text()))
        e = plots.signed_errors_ms(r)
        assert e.size == r["presses_with_p_center"] > 1
        np.testing.assert_allclose([np.mean(np.abs(e)), np.std(np.abs(e), ddof=1)],
                                   [r["perceptual_error_ms"], r["perceptual_error_sd_ms"]], rtol=1e-9)


def test_parallel_jobs_write_whole_lines():
    """A worker (and the parent) of a parallel table flush at every newline, so that each
    progress line is one write and two jobs' lines never merge on a piped stdout, where Python
    buffers blocks (checked on a pipe, in a fresh interpreter)."""
    import subprocess
    import sys

    code = ("import sys; b = sys.stdout.line_buffering; from pyneuromech.protocol import _worker_init; "
            "_worker_init(None); print(b, sys.stdout.line_buffering, sys.stderr.line_buffering)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "True", "True"]  # piped: block-buffered until the worker sets it


def test_table2_over_seeds_summarises_the_per_seed_tables(fmu_dir, tmp_path):
    from pyneuromech.protocol import METRICS
    from pyneuromech.experiments import table2_seeds

    data = table2_seeds([1, 2], trials=3, out=tmp_path, settings=Settings(test_presses=5), progress=None, jobs=2)
    per = {s: json.loads((tmp_path / f"seed-{s}" / "table2.json").read_text())["buttons"] for s in (1, 2)}
    per = {s: {b: {m: math.nan if r[m] is None else r[m] for m in METRICS} for b, r in t.items()}
           for s, t in per.items()}  # table2.json holds a missing measure as null
    for b, row in data["buttons"].items():
        for m in METRICS:
            vals = np.array([per[1][b][m], per[2][b][m]], dtype=float)
            np.testing.assert_equal(row[m]["values"], vals)
            ok = vals[np.isfinite(vals)]
            want_mean = ok.mean() if ok.size else math.nan
            want_sd = ok.std(ddof=1) if ok.size > 1 else math.nan
            np.testing.assert_allclose([row[m]["mean"], row[m]["sd"]], [want_mean, want_sd], rtol=1e-12)
    md = (tmp_path / "table2_seeds.md").read_text()
    finite_sds = sum(math.isfinite(row[m]["sd"]) for row in data["buttons"].values() for m in METRICS)
    assert md.count(" ± ") == 1 + finite_sds and "nan" not in md  # header + the cells with an SD
    # Table 2's criteria compare buttons: each against linear, paired by seed
    for b in ("tactile", "touch", "midair"):
        for m in METRICS:
            want = [per[s][b][m] - per[s]["linear"][m] for s in (1, 2)
                    if math.isfinite(per[s][b][m]) and math.isfinite(per[s]["linear"][m])]
            assert data["paired_vs_linear"][b][m]["differences"] == want
    assert "Against linear, paired by seed" in md and "(paper -7)" in md
    assert (tmp_path / "table2_seeds.png").stat().st_size > 0


def test_table2_over_one_seed_shows_means_without_a_spread(fmu_dir, tmp_path):
    from pyneuromech.protocol import METRICS
    from pyneuromech.experiments import table2_seeds

    data = table2_seeds([3], trials=2, out=tmp_path, settings=Settings(test_presses=3), progress=None, jobs=2)
    assert all(math.isnan(row[m]["sd"]) for row in data["buttons"].values() for m in METRICS)
    md = (tmp_path / "table2_seeds.md").read_text()
    assert md.count(" ± ") == 1 and "nan" not in md
    f = data["buttons"]["linear"]["peak_muscle_force_n"]["mean"]
    assert f"| {f:.2f} N (1.65)" in md
    absent = sum(math.isnan(row[m]["mean"]) for row in data["buttons"].values() for m in METRICS)
    assert md.count("n/a") == absent  # e.g. no SD of activation time without two activations


def test_a_press_with_proprioception_alone_has_its_p_center_at_the_window_start_if_read_so(fmu_dir):
    """Settings.proprio_alone = "window_start" (a reading, DESIGN.md §7): a touch press short
    of the surface has only the proprioceptive cue, so no p-center, and pc_o falls at t = 0
    (E_P = pc_e); a press that reaches the surface is the same press under either reading."""
    from pyneuromech.neural import Command
    from pyneuromech.protocol import Presser

    pc_e = 0.35
    out = {}
    for reading in ("cue", "window_start"):
        p = Presser("touch", settings=Settings(proprio_alone=reading))
        try:
            out[reading] = [p.press(Command(0.2, tau, 0.15), pc_e, np.random.default_rng([3, i]))
                            for i, tau in enumerate((0.05, 0.9))]
        finally:
            p.close()
    for reading, (short, reached) in out.items():
        assert short.activation_time is None and short.cost.e_c == 1.0  # never touched the surface
        assert reached.activation_time is not None and reached.cost.e_c == 0.0
    short_cue, short_ws = out["cue"][0], out["window_start"][0]
    assert 0.2 < short_cue.percept.pc_o < 1.0  # the proprioceptive peak, after the onset
    assert short_ws.percept.pc_o == 0.0 and short_ws.cost.e_p == pytest.approx(pc_e)
    assert out["cue"][1].percept == out["window_start"][1].percept
    assert out["cue"][1].cost == out["window_start"][1].cost


def test_midair_basins_not_pressing_twitching_and_pressing_half_the_time(fmu_dir):
    """Mid-air's objective landscape (docs/DESIGN.md §7), each command with the best pc_e for
    it (the median of its p-centers), 200 presses:
    - idle (τ = 0.021): the noisy τ often clips to 0, nothing moves, no cue exists, and E_P
      is the 1 s penalty: the worst (measured 1.45);
    - a twitch (τ = 0.1): moves the finger a few cm short of the plane, never activates, but
      its proprioceptive p-center is precise and it costs under 1 N;
    - pressing half the time (seed 1's learned command, ~2.9 N).
    The twitch is not worse than pressing (measured 1.32 against 1.40) and the two differ by
    less than one trial's noise: with F_M in newtons at ω = 0.33, activating mid-air does not
    pay, and a 60-trial learner ends in either basin."""
    from pyneuromech.neural import Command
    from pyneuromech.protocol import Presser

    presser = Presser("midair")
    try:
        def totals(cmd):
            atts = [presser.press(cmd, 0.0, np.random.default_rng([21, i])) for i in range(200)]
            pco = np.array([a.percept.pc_o for a in atts])
            ok = np.isfinite(pco)
            e_p = np.where(ok, np.abs(pco - np.median(pco[ok])), 1.0)  # 1 s: no cue at all
            e_a = np.array([a.cost.e_a for a in atts])
            f_m = np.array([a.cost.f_m for a in atts])
            return e_p, e_a, f_m, e_p + e_a + 0.33 * f_m

        idle = totals(Command(0.186, 0.021, 0.282))
        twitch = totals(Command(0.2, 0.1, 0.1))
        half = totals(Command(0.058, 0.378, 0.188))
    finally:
        presser.close()
    assert idle[0].mean() > 0.25 and twitch[0].mean() < 0.12       # missing cues vs a precise one
    assert idle[1].mean() > 0.95 and twitch[1].mean() > 0.95        # neither activates
    assert 0.3 < half[1].mean() < 0.7 and 2.0 < half[2].mean() < 3.5
    mean = {k: v[3].mean() for k, v in (("idle", idle), ("twitch", twitch), ("half", half))}
    se = math.hypot(twitch[3].std(ddof=1), half[3].std(ddof=1)) / math.sqrt(200)
    assert mean["idle"] > mean["twitch"] + 2 * se and mean["idle"] > mean["half"]
    assert mean["twitch"] < mean["half"] + 2 * se, mean
    trial_sd = half[3].std(ddof=1) / math.sqrt(10)                  # a trial: the mean of 10 attempts
    assert abs(mean["twitch"] - mean["half"]) < trial_sd, (mean, trial_sd)


@pytest.mark.parametrize("kw, words", [
    (dict(best="median"), ["Settings.best", "'median'", "uci"]),
    (dict(midair_plane="floating"), ["Settings.midair_plane", "fixed, start"]),
    (dict(noise_model="pink"), ["Settings.noise_model", "command"]),
    (dict(cue_variances="guess"), ["Settings.cue_variances", "sensor, table1"]),
    (dict(rest_pose="relaxed"), ["Settings.rest_pose", "start, nominal"]),
    (dict(pc_e_search="relative"), ["Settings.pc_e_search", "lag, absolute"]),
    (dict(h=0.0), ["Settings.h", "positive"]),
    (dict(h_coupled=2.0), ["Settings.h_coupled", "press window", "smaller step"]),
    (dict(test_presses=0), ["Settings.test_presses", "in 1..1,000,000"]),
    (dict(retest_presses=0), ["Settings.retest_presses", "in 1..1,000,000"]),
    (dict(retest_candidates=2.5), ["Settings.retest_candidates", "whole number"]),
    (dict(mu_min=0.3), ["Settings.mu_min", "[0, 0.3)", "latest onset"]),
    (dict(mu_min=-0.1), ["Settings.mu_min", "[0, 0.3)"]),
    (dict(muscle_steps=0), ["Settings.muscle_steps", "whole number >= 1"]),
    (dict(muscle_steps=20), ["Settings.muscle_steps = 20", "0.002 s", "dt_neural = 0.001 s", "at most 10"]),
    (dict(muscle_steps=3), ["Settings.muscle_steps = 3", "10000 steps", "divisor"]),
])
def test_a_bad_setting_is_refused_before_anything_runs(kw, words):
    from pyneuromech.protocol import ProtocolError

    with pytest.raises(ProtocolError) as e:
        Settings().with_(**kw)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_device_latency_delays_the_reported_activation_and_the_feedback_only(fmu_dir):
    """A latency-only device (no scan, no reading noise) draws no random numbers: the same
    press, its activation reported exactly L later, audio and visual p-centers L later, the
    body's own cues (mechanoreception, proprioception) unchanged."""
    L = 0.05
    base = simulate_press("tactile", (0.1, 0.35, 0.12), seed=4)
    late = simulate_press("tactile", (0.1, 0.35, 0.12), seed=4,
                          settings=Settings.from_assignments([f"device.latency={L}"]))
    assert base.activation_time is not None
    assert late.activation_time == pytest.approx(base.activation_time + L, abs=1e-12)
    for k in ("audio", "visual"):
        assert late.percept.pcs[k] == pytest.approx(base.percept.pcs[k] + L, abs=1e-12)
    for k in ("mech_indent", "mech_retract", "proprio"):
        assert late.percept.pcs[k] == base.percept.pcs[k]
    assert np.array_equal(late.trajectory.s_finger, base.trajectory.s_finger)


@pytest.mark.parametrize("button", ["tactile", "touch"])
def test_multirate_muscles_on_the_separate_path_press_as_the_single_rate_master(fmu_dir, button):
    """--set muscle_steps=10 (muscles at 1 ms, finger and button at 0.1 ms): the same start,
    onset and activation within 0.2 ms, the finger within 0.05 mm and the peak active force
    within 1 % of the single-rate separate path; the fused path ignores the setting."""
    cmd = (0.2, 0.9 if button == "touch" else 0.3, 0.15)
    st = Settings.from_assignments(["muscle_steps=10"])
    one = simulate_press(button, cmd, seed=3, path="coupled")
    ten = simulate_press(button, cmd, seed=3, path="coupled", settings=st)
    assert one.start_height == ten.start_height and one.onset == ten.onset
    assert one.activation_time is not None and abs(one.activation_time - ten.activation_time) < 2e-4
    assert np.max(np.abs(one.trajectory.s_finger - ten.trajectory.s_finger)) < 5e-5
    assert not np.array_equal(one.trajectory.f_ag, ten.trajectory.f_ag)  # the setting reached the master
    f1, f10 = one.trajectory.muscle_force.max(), ten.trajectory.muscle_force.max()
    assert f10 == pytest.approx(f1, rel=0.01)
    fused = simulate_press(button, cmd, seed=3), simulate_press(button, cmd, seed=3, settings=st)
    assert np.array_equal(fused[0].trajectory.s_finger, fused[1].trajectory.s_finger)


def test_the_fingers_interpolated_inputs_bring_a_key_switch_press_onto_the_fused_one(fmu_dir):
    """--set interpolate_inputs=false holds the finger's inputs over each 0.1 ms step, as the
    master did before: the separate path's linear-switch press then strays from the fused one
    several times further than with the default interpolation (in this press 53 against
    4.2 µm; DESIGN.md §6), and activates 0.21 ms early where the interpolated one activates
    within 1 µs of the fused press; the fused path ignores the setting."""
    cmd = (0.2, 0.3, 0.15)
    held = Settings.from_assignments(["interpolate_inputs=false"])
    assert held.interpolate_inputs is False and Settings().interpolate_inputs is True
    fused = simulate_press("linear", cmd, seed=3)
    on = simulate_press("linear", cmd, seed=3, path="coupled")
    off = simulate_press("linear", cmd, seed=3, path="coupled", settings=held)
    assert on.start_height == off.start_height == fused.start_height and on.onset == off.onset
    n = min(len(fused.trajectory.s_finger), len(on.trajectory.s_finger))
    err = {k: float(np.max(np.abs(p.trajectory.s_finger[:n] - fused.trajectory.s_finger[:n])))
           for k, p in (("on", on), ("off", off))}
    assert err["on"] < 2e-5 and err["off"] > 3 * err["on"], err
    assert abs(on.activation_time - fused.activation_time) < 1e-5 < 1e-4 < abs(off.activation_time - fused.activation_time)
    again = simulate_press("linear", cmd, seed=3, settings=held)
    assert np.array_equal(again.trajectory.s_finger, fused.trajectory.s_finger)


def test_a_device_behind_mid_air_only_leaves_the_other_buttons_presses_as_they_were(fmu_dir):
    """device.buttons=midair: a tactile or touch press is the ideal device's, bit for bit;
    mid-air's goes through the tracker (its activation reported the latency later). Without
    it, the tracker's 0.5 mm noise on touch's micrometre compression is warned of (it would
    activate a touch button at rest), and with it, not."""
    from pyneuromech.protocol import Presser, _warn_false_activations

    tracker = ["device.latency=0.03", "device.noise=0.0005", "device.scan_rate=120"]
    only = Settings.from_assignments([*tracker, "device.buttons=midair"])
    for b, cmd in (("tactile", (0.2, 0.35, 0.12)), ("touch", (0.2, 0.6, 0.2))):
        base, got = simulate_press(b, cmd, seed=4), simulate_press(b, cmd, seed=4, settings=only)
        assert base.activation_time is not None and got.activation_time == base.activation_time
        assert got.percept.pcs == base.percept.pcs and got.cost == base.cost
    cmd = (0.2, 0.6, 0.2)
    base = simulate_press("midair", cmd, seed=4)
    late = simulate_press("midair", cmd, seed=4, settings=Settings.from_assignments(
        ["device.latency=0.03", "device.buttons=midair"]))
    assert base.activation_time is not None
    assert late.activation_time == pytest.approx(base.activation_time + 0.03, abs=1e-12)
    said = {}
    for name, st in (("all", Settings.from_assignments(tracker)), ("midair", only)):
        lines = []
        p = Presser("touch", settings=st)
        try:
            _warn_false_activations(p, lines.append)
        finally:
            p.close()
        said[name] = lines
    assert len(said["all"]) == 1 and "[touch] warning: device.noise = 0.0005" in said["all"][0]
    assert "100%" in said["all"][0] and "device.buttons=midair" in said["all"][0]
    assert said["midair"] == []
    lines = []  # one press says it too, and activates at once on the noise (the warning's 100 %)
    a = simulate_press("touch", cmd, seed=4, settings=Settings.from_assignments(tracker), warn=lines.append)
    ideal = simulate_press("touch", cmd, seed=4)
    assert lines == said["all"] and a.activation_time is not None and a.activation_time < ideal.activation_time
    with pytest.raises(Exception, match="'keyboard', not a button kind"):
        Settings.from_assignments(["device.buttons=keyboard"])


@pytest.mark.parametrize("path", ["fused", "coupled"])
def test_rest_pose_nominal_starts_off_rest_and_settles_at_the_mean_start_height(fmu_dir, path):
    """Settings(rest_pose="nominal"), both paths: the same start height is drawn, the touch
    press starts there, and by the (gated, noisy) onset of the command, >= 140 ms, Eq. 4's
    passive forces have pulled the finger to 30 mm; with the default "start" it stays where
    it began."""
    cmd = (0.2, 0.6, 0.2)
    for seed in range(5, 40):  # the first seed whose noisy onset is late and start height off 30 mm
        a = simulate_press("touch", cmd, seed=seed, path=path)
        if a.onset >= 0.14 and abs(a.start_height - 0.03) > 2e-3:
            break
    b = simulate_press("touch", cmd, seed=seed, path=path, settings=Settings(rest_pose="nominal"))
    assert a.start_height == b.start_height and a.onset == b.onset
    ta, tb = a.trajectory, b.trajectory
    k = int(np.searchsorted(ta.t, a.onset))
    assert ta.a_ag[k] < 0.01 and tb.a_ag[k] < 0.01
    assert tb.s_finger[0] == pytest.approx(a.start_height, abs=1e-9)
    assert abs(ta.s_finger[k] - a.start_height) < 1e-5
    assert abs(tb.s_finger[k] - 0.03) < 2e-4


def test_force_reference_scales_the_effort_term_only(fmu_dir):
    """Settings.f_ref divides F_M (Eq. 2): the same press, E_P / E_A / E_C unchanged, ω F_M
    ten times smaller at f_ref = 10 N."""
    a = simulate_press("linear", (0.1, 0.35, 0.12), seed=0)
    b = simulate_press("linear", (0.1, 0.35, 0.12), seed=0, settings=Settings(f_ref=10.0))
    assert (a.cost.e_p, a.cost.e_a, a.cost.e_c) == (b.cost.e_p, b.cost.e_a, b.cost.e_c)
    assert a.cost.f_m > 0.5 and b.cost.f_m == pytest.approx(a.cost.f_m / 10.0, rel=1e-12)


_CURVES = Path(__file__).resolve().parents[2] / "shared" / "data" / "force-curves"


@pytest.mark.skipif(not _CURVES.is_dir(), reason="the measured force curves (../shared/data/force-curves) are absent")
def test_a_batch_keeps_the_trajectories_of_its_first_cases_only(fmu_dir, tmp_path, monkeypatch):
    """A comparison keeps each design's test-press rows but the trajectories (~10 MB a
    design) of the first `MAX_PANELS` designs only, which its DV and FD panels draw (here 1
    of 3): test_presses.csv still holds every press of every design, row for row what each
    design's own folder holds; dv_curves.png has one panel, and its heading says so."""
    import csv

    import matplotlib.image as mpimg

    from pyneuromech import experiments
    from pyneuromech.experiments import Design, compare

    monkeypatch.setattr(experiments, "MAX_PANELS", 1)
    st = Settings(test_presses=4)
    compare([Design("linear"), Design("tactile"), Design("touch", "touch")], trials=2, seed=2, out=tmp_path,
            settings=st, progress=None, animations=False)
    with open(tmp_path / "test_presses.csv") as fh:
        table = list(csv.reader(fh))
    for name in ("linear", "tactile", "touch"):
        with open(tmp_path / name / "test_presses.csv") as fh:
            own = list(csv.reader(fh))[1:]
        assert [r[1:] for r in table[1:] if r[0] == name] == own and len(own) == 4
    h, w = mpimg.imread(tmp_path / "dv_curves.png").shape[:2]
    assert w == round(3.2 * 110) and h == round(3.2 * 110)  # one panel, not three
    kept = []
    real = experiments._curve_figures
    monkeypatch.setattr(experiments, "_curve_figures", lambda out, tests, *a, **k: kept.append(list(tests))
                        or real(out, tests, *a, **k))
    compare([Design("linear"), Design("tactile"), Design("touch", "touch")], trials=2, seed=2, out=tmp_path,
            settings=st, progress=None, animations=False, resume=True)
    assert kept == [["linear"]]


def test_compare_gives_each_design_the_result_train_gives_it(fmu_dir, tmp_path):
    """`compare` is `train` per design with the same seed streams: its rows equal separate
    train() runs bit for bit (a measured curve included), and the curve's credit is carried
    into compare.md; the measured MX Blue curve on the table button changes the presses."""
    from pyneuromech import forcecurves
    from pyneuromech.protocol import METRICS
    from pyneuromech.experiments import Design, compare

    params = forcecurves.button_parameters(forcecurves.load(_CURVES / "cherry-mx-blue.csv",
                                                            n=forcecurves.LOAD_POINTS),
                                           x_make=2.0e-3, x_break=1.9e-3)
    st = Settings(test_presses=12)
    designs = [Design("linear"), Design("mx-blue", button_parameters=params, credit=forcecurves.CREDIT)]
    table = compare(designs, trials=4, seed=3, out=tmp_path / "cmp", settings=st, progress=None)
    alone = {"linear": train("linear", trials=4, seed=3, settings=st, figures=False, progress=None),
             "mx-blue": train("linear", trials=4, seed=3, settings=st, figures=False, progress=None,
                              button_parameters=params, credit=forcecurves.CREDIT)}
    for name, r in alone.items():
        row = table["designs"][name]
        assert row["command"] == r["command"]
        for m in (*METRICS, "test_score", "peak_contact_force_n"):
            assert row[m] == r[m] or (math.isnan(row[m]) and math.isnan(r[m])), (name, m)
    assert table["designs"]["mx-blue"]["peak_contact_force_n"] != table["designs"]["linear"]["peak_contact_force_n"]
    md = (tmp_path / "cmp" / "compare.md").read_text()
    assert forcecurves.CREDIT in md and "| mx-blue |" in md
    assert "4 trials x 10 attempts each, 12 test presses, seed 3" in md
    for f in ("compare.json", "compare.csv", "compare.png", "dv_curves.png", "fd_curves.png", "compare.gif"):
        assert (tmp_path / "cmp" / f).stat().st_size > 0
    # every design's test presses in one table, a first column naming the design: each
    # design's rows are its own folder's test_presses.csv
    both = (tmp_path / "cmp" / "test_presses.csv").read_text().splitlines()
    assert both[0].startswith("design,press,start_height_mm,")
    for name in ("linear", "mx-blue"):
        own = (tmp_path / "cmp" / name / "test_presses.csv").read_text().splitlines()
        assert own[0] == both[0].partition(",")[2] and len(own) == 13
        assert [row.partition(",")[2] for row in both if row.startswith(f"{name},")] == own[1:]


def test_sweep_gives_each_value_the_result_train_gives_it(fmu_dir, tmp_path):
    """`sweep` is `train` per value with the same seed streams: over ω its rows equal separate
    train() runs bit for bit, and ω = 0 (effort free) presses harder than ω = 0.33 (the
    paper's "Adapting use of force"); over a --set field the value reaches the settings."""
    from pyneuromech.protocol import METRICS
    from pyneuromech.experiments import sweep

    st = Settings(test_presses=12)
    table = sweep("tactile", "omega", [0, "0.33"], trials=4, seed=3, out=tmp_path / "sw", settings=st, progress=None)
    assert table["values"] == [0.0, 0.33] and list(table["rows"]) == ["omega=0", "omega=0.33"]
    for w, label in ((0.0, "omega=0"), (0.33, "omega=0.33")):
        r = train("tactile", trials=4, omega=w, seed=3, settings=st, figures=False, progress=None)
        row = table["rows"][label]
        assert row["command"] == r["command"] and row["settings"]["omega"] == w
        for m in (*METRICS, "test_score", "peak_velocity_m_s"):
            assert row[m] == r[m] or (math.isnan(row[m]) and math.isnan(r[m])), (label, m)
    rows = table["rows"]
    assert rows["omega=0"]["peak_muscle_force_n"] > rows["omega=0.33"]["peak_muscle_force_n"]
    md = (tmp_path / "sw" / "sweep.md").read_text()
    assert "tactile for each value of omega: 4 trials x 10 attempts, 12 test presses, seed 3" in md
    assert md.count("\n| 0") == 2
    csv_rows = (tmp_path / "sw" / "sweep.csv").read_text().splitlines()
    assert csv_rows[0].startswith("omega,perceptual_error_ms") and len(csv_rows) == 3
    presses = (tmp_path / "sw" / "test_presses.csv").read_text().splitlines()
    assert presses[0].startswith("omega,press,") and len(presses) == 1 + 2 * 12
    assert [r.partition(",")[0] for r in presses[1:]] == ["0"] * 12 + ["0.33"] * 12
    for f in ("sweep.json", "sweep.png", "dv_curves.png", "fd_curves.png", "omega=0/result.json",
              "omega=0.33/p_centers.png", "sweep.gif"):
        assert (tmp_path / "sw" / f).stat().st_size > 0
    cat = sweep("touch", "rest_pose", ["start", "nominal"], trials=2, seed=3, out=tmp_path / "rp",
                settings=Settings(test_presses=3), progress=None)
    assert [r["settings"]["rest_pose"] for r in cat["rows"].values()] == ["start", "nominal"]
    assert (tmp_path / "rp" / "sweep.png").stat().st_size > 0


@pytest.mark.parametrize("name, values, words", [
    ("omega", ["-1"], ["omega='-1'", "0..1000"]),
    ("omega", ["0.1", "0.1"], ["distinct values"]),
    ("colour", ["1"], ["sweep colour=1: ", "known:"]),
    ("noise.sigma_v", ["lots"], ["noise.sigma_v", "lots"]),
    ("rest_pose", ["start", "floating"], ["Settings.rest_pose", "start, nominal"]),
])
def test_a_bad_sweep_is_refused_before_anything_trains(tmp_path, name, values, words):
    from pyneuromech.protocol import ProtocolError
    from pyneuromech.experiments import sweep

    with pytest.raises(ProtocolError) as e:
        sweep("linear", name, values, trials=2, out=tmp_path / "sw", progress=None)
    for w in words:
        assert w in str(e.value), (w, str(e.value))
    assert not (tmp_path / "sw").exists()


def test_training_a_button_fmu_presses_it_first(toy_fmus, tmp_path):
    """A third-party button whose exercise press shows it meaningless (its cap rises when
    pushed) is refused in one line before any trial; one that only never releases within the
    window is trained, with the exercise's finding as a warning line."""
    from pyneuromech.protocol import ProtocolError

    with pytest.raises(ProtocolError) as e:
        train("linear", trials=2, button_fmu=toy_fmus["rises"], out=tmp_path / "r", figures=False, progress=None)
    msg = str(e.value)
    assert "CapRises.fmu: s_cap rises" in msg and "check-button" in msg and "\n" not in msg
    assert not (tmp_path / "r" / "history.json").exists()
    lines: list[str] = []
    r = train("linear", trials=1, button_fmu=toy_fmus["sticky"], settings=Settings(test_presses=2), figures=False,
              progress=lines.append)
    warnings = [ln for ln in lines if "warning:" in ln]
    assert len(warnings) == 1 and "Sticky.fmu: x_b is still" in warnings[0] and "never releases" in warnings[0]
    assert r["trials"] == 1 and r["presses"] == 2


def test_hindsight_scores_the_trial_at_the_median_p_center(fmu_dir):
    """protocol._hindsight re-scores a trial's presses at pc_e = the median pc_o (Eq. 3 at
    another pc_e; E_A, E_C and F_M unchanged): the lag moves there, the score equals Eq. 2
    evaluated term by term at the new pc_e and is never above the trial's own score."""
    from pyneuromech.objective import trial_score
    from pyneuromech.optimizer import command_space
    from pyneuromech.protocol import Presser, _command, _hindsight

    names = [d.name for d in command_space()]
    p = Presser("midair", fmu_dir=fmu_dir)
    try:
        for k, x in enumerate([[0.05, 0.40, 0.18, 0.45], [0.10, 0.25, 0.10, 0.0], [0.02, 0.0, 0.05, 0.2]]):
            cmd, pc_e = _command(names, x)
            atts = [p.press(cmd, pc_e, np.random.default_rng([11, k, a])) for a in range(10)]
            score = trial_score([a.cost for a in atts])
            pcs = np.array([a.percept.pc_o for a in atts])
            got = _hindsight(names, x, cmd, atts)
            if not np.isfinite(pcs).any():  # a command that moves nothing: no cue to re-score
                assert got == []
                continue
            ((xh, sh),) = got
            lag = float(np.clip(np.median(pcs[np.isfinite(pcs)]) - cmd.mu, 0.0, 0.5))
            assert xh[:3] == x[:3] and xh[3] == pytest.approx(lag, abs=1e-12)
            e_p = [abs(cmd.mu + lag - a.percept.pc_o) if np.isfinite(a.percept.pc_o) else a.cost.e_p for a in atts]
            want = np.mean([ep + a.cost.e_a + a.cost.e_c + a.cost.omega * a.cost.f_m for ep, a in zip(e_p, atts)])
            assert sh == pytest.approx(want, rel=1e-12)
            assert sh <= score + 1e-12
    finally:
        p.close()


def test_csv_tables_leave_a_missing_measure_empty_and_quote_names(tmp_path):
    """A measure there is none of is an empty cell (read as missing by csv readers, R and
    pandas; 'nan' is text to most), and a case name with a comma stays one cell."""
    import csv

    from pyneuromech.experiments import _write_csv

    _write_csv(tmp_path / "t.csv", ["design", "perceptual_error_ms", "activation_time_sd_ms"],
               [["switch, heavy", 51.23456789, math.nan], ["linear", 49.0, 61.5]])
    rows = list(csv.reader((tmp_path / "t.csv").open()))
    assert rows == [["design", "perceptual_error_ms", "activation_time_sd_ms"],
                    ["switch, heavy", "51.2346", ""], ["linear", "49", "61.5"]]


def test_dv_features_of_a_synthetic_press_lie_where_defined():
    """trajectory.dv_features on a cap that goes down to 4.2 mm and back at 0.2 m/s."""
    from pyneuromech.trajectory import Trajectory, dv_features

    t = np.arange(0, 0.06, 1e-3)
    travel = np.maximum(0.0, 0.0042 - 0.2 * np.abs(t - 0.021))  # peak 4.2 mm at 21 ms
    z = np.zeros_like(t)
    tr = Trajectory(t=t, s_finger=-travel, v_finger=np.gradient(-travel, t), delta=z, f_contact=z, x_b=travel,
                    f_ag=z, x_make=0.002, x_break=0.0015, s_cap=-travel)
    f = dv_features(tr, tbc=1.75e-3, tbr=1.1e-3, x_bottom=4e-3, activation_time=0.0105)
    assert f == {"TBC": 9, "TBR": 37, "G": 21, "make": 11}  # 1.8 mm down at 9 ms; 1.0 mm up at 37 ms
    assert dv_features(tr, tbc=5e-3, tbr=5e-3, x_bottom=5e-3) == {}  # never that deep
    assert "G" not in dv_features(tr, x_bottom=4.5e-3)  # not at the bottom stop


def test_the_tactile_bump_shows_on_the_dv_curve_in_both_phases(fmu_dir):
    """Paper Fig. 10: the tactile bump is visible in the compress and the release phase.
    Where the press branch's force falls past its bump (TBC), the finger's downward
    acceleration jumps up in a tactile press, while a linear switch at the same travel goes on
    braking it; where the release branch recovers from its dip (TBR), the tactile finger is
    pushed up faster, while a linear one's upward acceleration fades. Over the 3 ms after
    the feature against the 3 ms before, in at least 10 of 12 presses each."""
    from pyneuromech.neural import Command
    from pyneuromech.protocol import DEFAULT_COMMANDS, Presser, _dv_marks
    from pyneuromech.trajectory import dv_features

    marks, _ = _dv_marks("tactile", {"path": "fused"})
    assert marks == {"tbc": 1.75e-3, "tbr": 1.0e-3, "x_bottom": 4e-3}  # Components.TactileButton's table
    change = {}
    for kind in ("tactile", "linear"):
        presser = Presser(kind)
        try:
            presses = [presser.press(Command(*DEFAULT_COMMANDS["tactile"]), 0.3, np.random.default_rng([7, i]))
                       for i in range(12)]
        finally:
            presser.close()
        for name in ("TBC", "TBR"):
            d = []
            for a in presses:
                tr = a.trajectory
                i = dv_features(tr, **marks)[name]
                v = -tr.v_finger
                d.append((v[i + 3] - v[i]) / (3 * tr.dt) - (v[i - 1] - v[i - 4]) / (3 * tr.dt))
            change[kind, name] = np.array(d)
    assert (change["tactile", "TBC"] > 0).sum() >= 10 and (change["linear", "TBC"] < 0).sum() >= 10, change
    assert (change["tactile", "TBR"] < 0).sum() >= 10 and (change["linear", "TBR"] > 0).sum() >= 10, change


def test_a_comparison_marks_the_bump_of_a_measured_tactile_curve_but_not_of_a_linear_one(fmu_dir, tmp_path):
    """compare's DV panels carry each design's own Fig. 10 features: a measured MX Blue curve
    on the table button has its bumps (from its own FD table, not the shipped linear one),
    linear has none, and both have their activations and ground."""
    from pyneuromech import forcecurves
    from pyneuromech.protocol import _press_features
    from pyneuromech.experiments import Design, compare

    blue = Path(__file__).resolve().parents[2] / "shared" / "data" / "force-curves" / "cherry-mx-blue.csv"
    if not blue.is_file():
        pytest.skip(f"measured force curves not found at {blue.parent}")
    _, params = forcecurves.load_parameters(blue)
    designs = [Design("linear", "linear"), Design("mx-blue", "linear", button_parameters=params,
                                                  credit=forcecurves.CREDIT)]
    compare(designs, trials=2, seed=1, out=tmp_path, settings=Settings(test_presses=6), progress=None,
            animations=False)
    assert (tmp_path / "dv_curves.png").is_file()
    from pyneuromech.protocol import _load_tests

    feats = {}
    for name in ("linear", "mx-blue"):
        res = json.loads((tmp_path / name / "result.json").read_text())
        tests = _load_tests(tmp_path / name)
        feats[name], labels = _press_features("linear", res, tests)
        if name == "mx-blue":
            assert "1.70 mm" in labels["TBC"]  # the measured curve's own bump
        for f, tp in zip(feats[name], tests):  # an activation marked where the press activated
            assert ("make" in f) == (tp.activation_time is not None and bool(np.isfinite(tp.activation_time)))
    assert not any("TBC" in f or "TBR" in f for f in feats["linear"])
    assert all({"TBC", "TBR"} <= set(f) for f in feats["mx-blue"])


def test_result_json_gives_where_and_how_fast_the_presses_meet_fig10s_features(fmu_dir, tmp_path):
    """result.json's dv_features on a tactile button: the bump passed on the way down before
    the make (1.75 mm of travel against 2.2 mm), the ground after it with the finger at rest
    there (the cap stops at the bottom stop), the release bump on the way up last; the counts
    are those of the saved trajectories."""
    from pyneuromech.protocol import _dv_marks, _load_tests
    from pyneuromech.trajectory import dv_features

    r = train("tactile", trials=2, seed=2, out=tmp_path, settings=Settings(test_presses=8), progress=None,
              animations=False)
    f = json.loads((tmp_path / "result.json").read_text())["dv_features"]
    assert set(f) == {"TBC", "make", "G", "TBR"}
    assert f["TBC"]["velocity_m_s"] > 0.05 and f["TBR"]["velocity_m_s"] < -0.05
    assert abs(f["G"]["velocity_m_s"]) < 0.01
    assert f["TBC"]["time_ms"] < f["make"]["time_ms"] < f["G"]["time_ms"] < f["TBR"]["time_ms"]
    marks, _ = _dv_marks("tactile", r)
    tests = _load_tests(tmp_path)
    for name in f:
        assert f[name]["presses"] == sum(name in dv_features(t.trajectory, **marks, activation_time=t.activation_time)
                                         for t in tests)


def test_retest_tests_the_candidate_that_scores_lowest_on_common_noise(fmu_dir):
    """best="retest": with one candidate it is the GP's choice (best="mean"), tested on the same
    presses, bit for bit; with three, the trials are the same, the tested command is the
    candidate whose retest presses cost least, and each candidate's retest score is what
    pressing it again on the retest stream gives (press i of every candidate draws the same
    noise)."""
    from pyneuromech.objective import trial_score
    from pyneuromech.protocol import RETEST_STREAM, Presser, _command

    base = dict(trials=8, seed=4, progress=None, figures=False)
    mean = train("linear", settings=Settings(test_presses=10), **base)
    one = train("linear", settings=Settings(test_presses=10, best="retest", retest_candidates=1,
                                            retest_presses=4), **base)
    assert one["command"] == mean["command"] and one["test_score"] == mean["test_score"]
    assert one["history"] == mean["history"] and len(one["retest"]) == 1
    st = Settings(test_presses=10, best="retest", retest_candidates=3, retest_presses=6)
    three = train("linear", settings=st, **base)
    assert three["history"] == mean["history"]
    rows = three["retest"]
    assert len(rows) == 3 and [r["gp_mean"] for r in rows] == sorted(r["gp_mean"] for r in rows)
    names = [k for k in three["command"] if k != "pc_e"]
    assert [mean["command"][k] for k in names] == rows[0]["x"]
    chosen = min(rows, key=lambda r: r["score"])
    assert [three["command"][k] for k in names] == chosen["x"]
    assert three["estimated_score"] == chosen["score"]
    p = Presser("linear", settings=st)
    try:
        for r in rows:
            cmd, pc_e = _command(names, r["x"])
            again = [p.press(cmd, pc_e, np.random.default_rng([4, RETEST_STREAM, i])) for i in range(6)]
            assert trial_score([a.cost for a in again]) == r["score"]
    finally:
        p.close()
