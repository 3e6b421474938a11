"""Start heights, make/break activation detection, feedback latencies and p-centers."""

import math

import numpy as np
import pytest

from pyneuromech.sensing import (
    CUE_NAMES,
    ActivationDetector,
    SensoryNoise,
    draw_start_height,
    feedback_onsets,
    p_centers,
)
from pyneuromech.trajectory import Trajectory

DT = 1e-3
T = np.arange(0.0, 1.0, DT)


def bump_trajectory(t0=0.3, w=0.02, depth=1.5e-3, travel=4e-3, contact=True, **kw):
    """delta = depth·exp(-(t-t0)²/2w²): its rate peaks at t0 - w (indent), t0 + w (retract);
    the finger travel peaks at t0."""
    g = np.exp(-((T - t0) ** 2) / (2 * w**2))
    delta = depth * g if contact else np.zeros_like(T)
    s_finger = 0.001 - travel * g
    return Trajectory(
        t=T, s_finger=s_finger, v_finger=np.gradient(s_finger, DT), delta=delta,
        f_contact=300.0 * delta, x_b=kw.get("x_b", travel * g), f_ag=np.ones_like(T),
        x_make=2e-3, x_break=1.9e-3,
    )


def test_p_centers_of_gaussian_bump():
    t0, w = 0.3, 0.02
    pcs = p_centers(bump_trajectory(t0, w), 0.29, np.random.default_rng(0), SensoryNoise())
    assert set(pcs) == set(CUE_NAMES)
    assert pcs["mech_indent"] == pytest.approx(t0 - w, abs=DT)
    assert pcs["mech_retract"] == pytest.approx(t0 + w, abs=DT)
    assert pcs["proprio"] == pytest.approx(t0, abs=DT)


def test_p_center_under_large_noise_is_unbiased():
    # with sigma_p comparable to the signal's curvature the peak jitters but stays centred
    noise = SensoryNoise(sigma_p=2e-5)
    rng = np.random.default_rng(1)
    pk = [p_centers(bump_trajectory(), None, rng, noise)["proprio"] for _ in range(300)]
    assert np.std(pk) > DT / 2
    assert abs(np.mean(pk) - 0.3) < 4 * np.std(pk) / math.sqrt(len(pk))


def test_missing_cues_are_nan():
    rng = np.random.default_rng(2)
    pcs = p_centers(bump_trajectory(contact=False), None, rng, SensoryNoise())
    for k in ("mech_indent", "mech_retract", "audio", "visual"):
        assert math.isnan(pcs[k])
    assert pcs["proprio"] == pytest.approx(0.3, abs=DT)
    # a finger that never moves gives no cue at all, and does not crash
    flat = Trajectory(t=T, s_finger=np.zeros_like(T), v_finger=np.zeros_like(T),
                      delta=np.zeros_like(T), f_contact=np.zeros_like(T), x_b=np.zeros_like(T),
                      f_ag=np.zeros_like(T), x_make=2e-3, x_break=1.9e-3)
    assert all(math.isnan(v) for v in p_centers(flat, None, rng).values())


def test_feedback_latency_statistics():
    noise = SensoryNoise()
    rng = np.random.default_rng(3)
    n = 20000
    d = np.array([feedback_onsets(0.25, rng, noise) for _ in range(n)]) - 0.25
    for col, mean, sd in ((0, noise.mean_a, noise.sigma_a), (1, noise.mean_v, noise.sigma_v)):
        assert abs(d[:, col].mean() - mean) < 4 * sd / math.sqrt(n) + 1e-4  # +clip bias
        assert abs(d[:, col].std() - sd) < 0.05 * sd
    assert noise.mean_a < noise.mean_v and noise.sigma_a < noise.sigma_v  # paper's ordering
    assert all(math.isnan(v) for v in feedback_onsets(None, rng, noise))


def test_activation_detector_interpolates_first_crossing():
    det = ActivationDetector(x_make=2.0, x_break=1.0)
    t = np.arange(6) * 0.01
    x = np.array([0.0, 1.0, 1.5, 2.5, 3.0, 0.0])
    # crossing 2.0 between t=0.02 (1.5) and t=0.03 (2.5): halfway
    assert det.activation_time(t, x) == pytest.approx(0.025)
    # release: 1.0 between t=0.04 (3.0) and t=0.05 (0.0): 2/3 of the way
    assert det.release_time(t, x) == pytest.approx(0.04 + 0.01 * 2 / 3)


def test_activation_detector_hysteresis_and_none():
    det = ActivationDetector(x_make=2.0, x_break=1.0)
    t = np.arange(9) * 0.01
    # make, dip to 1.5 (between break and make), back above make: one activation only
    x = np.array([0, 2.5, 1.5, 1.2, 2.5, 3.0, 0.5, 2.2, 0])
    ev = det.events(t, x)
    assert len(ev) == 2                       # the second make happens only after a break
    assert ev[0][0] == pytest.approx(0.01 * 2 / 2.5)
    assert ev[0][1] == pytest.approx(0.05 + 0.01 * (3.0 - 1.0) / 2.5)
    assert ev[1][0] > ev[0][1]
    assert det.activation_time(t, np.full(9, 1.99)) is None
    assert det.release_time(t, np.array([0, 0, 2.5, 2.5, 2.5, 1.5, 1.5, 1.5, 1.5])) is None
    with pytest.raises(ValueError):
        ActivationDetector(x_make=1.0, x_break=1.0)


def test_start_height_distributions():
    rng = np.random.default_rng(4)
    n = 20000
    phys = np.array([draw_start_height("tactile", rng) for _ in range(n)])
    assert phys.min() >= 0
    assert abs(phys.mean() - 1e-3 * math.sqrt(2 / math.pi)) < 4 * 0.6e-3 / math.sqrt(n)
    hover = np.array([draw_start_height("mid-air", rng) for _ in range(n)])
    assert hover.min() >= 1e-3
    assert abs(hover.mean() - 0.030) < 4 * 0.007 / math.sqrt(n)
    assert abs(hover.std() - 0.007) < 0.05 * 0.007
    with pytest.raises(ValueError):
        draw_start_height("knob", rng)


def test_trajectory_csv_round_trip_and_validation(tmp_path):
    tr = bump_trajectory()
    tr.to_csv(tmp_path / "a.csv")
    back = Trajectory.from_csv(tmp_path / "a.csv")
    np.testing.assert_allclose(back.delta, tr.delta)
    assert back.x_make == tr.x_make and back.x_break == tr.x_break and back.f_an is None
    with pytest.raises(ValueError):
        Trajectory(t=np.array([0, 1, 3.0]), s_finger=np.zeros(3), v_finger=np.zeros(3),
                   delta=np.zeros(3), f_contact=np.zeros(3), x_b=np.zeros(3),
                   f_ag=np.zeros(3), x_make=1, x_break=0.5)


# -- the input device between the transducer and the software ------------------------------

def _ramp(t_c=0.4, rate=0.02):
    """x_b rising linearly through x_make = 2 mm at t_c (rate in m/s), then held."""
    x = np.clip(2e-3 + rate * (T - t_c), 0.0, 6e-3)
    return bump_trajectory(x_b=x)


def test_ideal_device_is_the_detector_and_draws_nothing():
    from pyneuromech.sensing import InputDevice, detect_activation

    rng = np.random.default_rng(5)
    state = rng.bit_generator.state
    for tr in (_ramp(), bump_trajectory(), bump_trajectory(travel=1e-3)):
        assert InputDevice().activation_time(tr, rng) == detect_activation(tr)
    assert rng.bit_generator.state == state


def test_scanning_device_reports_the_first_reading_after_the_crossing_plus_its_latency():
    """A device reading every 1/R s at a random phase sees the crossing at t_c up to one
    period late, uniformly: mean delay 1/(2R) and SD 1/(R sqrt 12); the latency adds exactly."""
    from pyneuromech.sensing import InputDevice

    t_c, R, L = 0.4, 125.0, 0.03
    tr = _ramp(t_c)
    rng = np.random.default_rng(11)
    dev = InputDevice(scan_rate=R, latency=L)
    delay = np.array([dev.activation_time(tr, rng) for _ in range(3000)]) - L - t_c
    assert delay.min() >= -1e-12 and delay.max() < 1.0 / R
    n = delay.size
    assert abs(delay.mean() - 0.5 / R) < 4 * (1.0 / (R * math.sqrt(12))) / math.sqrt(n)
    assert delay.std() == pytest.approx(1.0 / (R * math.sqrt(12)), rel=0.05)


def test_reading_noise_turns_near_misses_into_activations_more_often_the_noisier():
    """A press whose travel peaks 0.1 mm below x_make never activates an ideal device; with
    N(0, s) on each 1 kHz reading, some presses do, and more of them the larger s."""
    from pyneuromech.sensing import InputDevice

    tr = bump_trajectory(travel=1.9e-3)  # x_b peaks at 1.9 mm against x_make = 2 mm
    assert InputDevice().activation_time(tr, np.random.default_rng(0)) is None
    rates = []
    for s in (0.02e-3, 0.05e-3, 0.1e-3):
        rng = np.random.default_rng(3)
        rates.append(np.mean([InputDevice(noise=s).activation_time(tr, rng) is not None for _ in range(400)]))
    assert rates[0] < rates[1] < rates[2] and rates[0] < 0.2 and rates[2] > 0.5, rates


def test_false_activation_risk_is_the_share_of_rest_windows_that_the_noise_activates():
    """A button at rest (x_b = 0) read through a noisy device: the share of press windows
    that activate on the noise alone agrees with 1 - Φ(x_make/noise)^n, continuous and
    scanning, within 4 binomial SEs; far below x_make's scale it is nil, at it nearly sure."""
    from scipy.stats import norm

    from pyneuromech.sensing import InputDevice

    tr = bump_trajectory(travel=0.0)
    assert float(np.max(tr.x_b)) == 0.0 and tr.x_make == pytest.approx(2e-3)
    dt = float(tr.t[1] - tr.t[0])
    window = tr.t.size * dt  # as many readings as samples when it reads continuously
    for dev in (InputDevice(noise=0.6e-3), InputDevice(noise=0.8e-3, scan_rate=120)):
        p = dev.false_activation_risk(tr.x_make, window, dt)
        n = round(window * dev.scan_rate) if dev.scan_rate else round(window / dt)
        assert p == pytest.approx(1 - norm.cdf(tr.x_make / dev.noise) ** n, rel=0.02)
        assert 0.2 < p < 0.8, p  # a case the simulation can tell apart
        rng = np.random.default_rng(8)
        share = np.mean([dev.activation_time(tr, rng) is not None for _ in range(600)])
        assert abs(share - p) < 4 * math.sqrt(p * (1 - p) / 600), (share, p)
    assert InputDevice(noise=0.1e-3).false_activation_risk(2e-3, 1.0, 1e-3) < 1e-60
    assert InputDevice(noise=0.5e-3).false_activation_risk(0.3e-6, 1.0, 1e-3) > 0.999  # a tracker on touch
    assert InputDevice().false_activation_risk(0.0, 1.0, 1e-3) == 0.0


def test_a_device_named_for_some_buttons_leaves_the_others_ideal():
    from pyneuromech.sensing import InputDevice

    dev = InputDevice(scan_rate=120, latency=0.03, noise=5e-4, buttons="midair, Mid-Air")
    assert dev.for_button("midair") is dev and dev.for_button("touch") == InputDevice()
    assert dev.for_button("touch").ideal and InputDevice(noise=1e-3).applies_to("linear")
    with pytest.raises(ValueError, match="'keyboard', not a button kind"):
        InputDevice(buttons="midair,keyboard")
