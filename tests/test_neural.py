"""Neural channel: pulse shape, noise statistics, Treisman gating (paper "Neural Transmission")."""

import math

import numpy as np
import pytest

from pyneuromech.neural import (
    COMMAND_BOUNDS,
    PACEMAKER_PERIOD,
    PC_E_BOUNDS,
    WINDOW,
    Command,
    Pacemaker,
    excitation,
)

T = np.arange(0.0, WINDOW, 1e-3)


def test_command_noise_statistics_match_sigma_n():
    """Default noise model: each sent parameter = commanded + N(0, sigma_n), per press."""
    sigma_n = 5e-2
    cmd = Command(mu=0.2, tau=0.5, sigma=0.2)
    rng = np.random.default_rng(11)
    sent = np.array([[e.sent.mu, e.sent.tau, e.sent.sigma]
                     for e in (excitation(cmd, T, rng, sigma_n=sigma_n) for _ in range(4000))])
    n = sent.shape[0]
    for col, want in zip(sent.T, (cmd.mu, cmd.tau, cmd.sigma)):
        r = col - want
        assert abs(r.mean()) < 4 * sigma_n / math.sqrt(n)
        assert abs(r.std(ddof=1) - sigma_n) < 4 * sigma_n / math.sqrt(2 * n)
    # the three draws are independent of each other
    c = np.corrcoef(sent.T)
    assert np.all(np.abs(c[np.triu_indices(3, 1)]) < 4 / math.sqrt(n))


def test_command_noise_moves_the_pulse_it_sends():
    cmd = Command(mu=0.1, tau=0.5, sigma=0.1)
    ex = excitation(cmd, T, np.random.default_rng(2), sigma_n=5e-2)
    on = (T >= ex.onset) & (T < ex.onset + ex.sent.sigma)
    np.testing.assert_array_equal(ex.u_ag, np.where(on, ex.sent.tau, 0.0))
    assert Pacemaker().gate(ex.sent.mu, 0.0) == ex.onset


def test_amplitude_noise_corrupts_tau_only_and_leaves_timing_to_the_pacemaker():
    """noise_model="amplitude": τ + N(0, sigma_n) per press; μ and σ sent as commanded, so
    every onset is the pacemaker pulse at or after μ (the same one each press)."""
    sigma_n = 5e-2
    cmd = Command(mu=0.2, tau=0.5, sigma=0.2, mu_an=0.25, tau_an=0.3, sigma_an=0.1)
    rng = np.random.default_rng(12)
    exs = [excitation(cmd, T, rng, sigma_n=sigma_n, noise_model="amplitude") for _ in range(4000)]
    taus = np.array([[e.sent.tau, e.sent.tau_an] for e in exs])
    n = taus.shape[0]
    for col, want in zip(taus.T, (cmd.tau, cmd.tau_an)):
        assert abs(col.mean() - want) < 4 * sigma_n / math.sqrt(n)
        assert abs(col.std(ddof=1) - sigma_n) < 4 * sigma_n / math.sqrt(2 * n)
    assert abs(np.corrcoef(taus.T)[0, 1]) < 4 / math.sqrt(n)
    gate = Pacemaker().gate
    assert {(e.sent.mu, e.sent.sigma, e.sent.mu_an, e.sent.sigma_an) for e in exs} == {
        (cmd.mu, cmd.sigma, cmd.mu_an, cmd.sigma_an)}
    assert {(e.onset, e.onset_an) for e in exs} == {(gate(cmd.mu, 0.0), gate(cmd.mu_an, 0.0))}
    e = exs[0]
    on = (T >= e.onset) & (T < e.onset + cmd.sigma)
    np.testing.assert_array_equal(e.u_ag, np.where(on, e.sent.tau, 0.0))


def test_signal_noise_statistics_match_sigma_n():
    sigma_n = 5e-2
    t = np.arange(0.0, 20.0, 1e-3)  # 20 000 samples
    cmd = Command(mu=0.1, tau=0.5, sigma=5.0)
    ex = excitation(cmd, t, np.random.default_rng(1), sigma_n=sigma_n, noise_model="signal")
    on = (t >= ex.onset) & (t < ex.onset + cmd.sigma)
    for mask, level in ((~on, 0.0), (on, cmd.tau)):
        r = ex.u_ag[mask] - level
        n = r.size
        assert abs(r.mean()) < 4 * sigma_n / math.sqrt(n)           # mean ~0 (4 SE)
        assert abs(r.std(ddof=1) - sigma_n) < 4 * sigma_n / math.sqrt(2 * n)  # SD (4 SE)
    # independent per sample: lag-1 autocorrelation ~ 0
    r = ex.u_ag[~on]
    rho = np.corrcoef(r[:-1], r[1:])[0, 1]
    assert abs(rho) < 4 / math.sqrt(r.size)
    # not clamped: negative values occur off-pulse
    assert ex.u_ag[~on].min() < 0


def test_noiseless_pulse_is_rectangular_at_gated_onset():
    cmd = Command(mu=0.12, tau=0.7, sigma=0.08)
    ex = excitation(cmd, T, np.random.default_rng(3), sigma_n=0.0)
    expected = np.where((T >= ex.onset) & (T < ex.onset + 0.08), 0.7, 0.0)
    np.testing.assert_array_equal(ex.u_ag, expected)
    np.testing.assert_array_equal(ex.u_an, np.zeros_like(T))  # passive antagonist
    assert ex.onset_an is None


@pytest.mark.parametrize("mu", [0.0, 0.013, 0.07, 0.2, 0.3])
def test_pacemaker_quantises_onsets_to_70ms_grid(mu):
    rng = np.random.default_rng(7)
    lags = []
    pm = Pacemaker(random_phase=True)
    for _ in range(500):
        ex = excitation(Command(mu=mu, tau=0.5, sigma=0.1), T, rng, sigma_n=0.0, pacemaker=pm)
        k = (ex.onset - ex.phase) / PACEMAKER_PERIOD
        assert abs(k - round(k)) < 1e-9          # onset on the pulse train
        assert 0.0 <= ex.phase < PACEMAKER_PERIOD
        assert ex.onset >= mu - 1e-12            # first pulse at or after mu
        assert ex.onset - mu < PACEMAKER_PERIOD  # ... and the first one
        lags.append(ex.onset - mu)
    # random phase: the lag is U[0, 70 ms): mean 35 ms, SD 70/sqrt(12) ms
    lags = np.array(lags)
    sd_mean = PACEMAKER_PERIOD / math.sqrt(12) / math.sqrt(lags.size)
    assert abs(lags.mean() - PACEMAKER_PERIOD / 2) < 4 * sd_mean


def test_default_pacemaker_is_phase_locked_to_the_command():
    rng = np.random.default_rng(3)
    for mu in np.linspace(0.0, 0.3, 31):
        ex = excitation(Command(mu=float(mu), tau=0.5, sigma=0.1), T, rng, sigma_n=0.0)
        assert ex.phase == 0.0
        assert ex.onset == pytest.approx(math.ceil(mu / PACEMAKER_PERIOD - 1e-9) * PACEMAKER_PERIOD)


def test_pacemaker_gate_exact_pulse():
    pm = Pacemaker()
    assert pm.gate(0.07, 0.0) == pytest.approx(0.07)   # "at or after": on a pulse stays
    assert pm.gate(0.0701, 0.0) == pytest.approx(0.14)
    assert pm.gate(0.01, 0.03) == pytest.approx(0.03)


def test_antagonist_shares_the_clock_and_gets_noise():
    cmd = Command(0.1, 0.5, 0.1, mu_an=0.2, tau_an=0.3, sigma_an=0.05)
    ex = excitation(cmd, T, np.random.default_rng(5), sigma_n=0.0)
    k = (ex.onset_an - ex.phase) / PACEMAKER_PERIOD
    assert abs(k - round(k)) < 1e-9 and 0 <= ex.onset_an - 0.2 < PACEMAKER_PERIOD
    on = (T >= ex.onset_an) & (T < ex.onset_an + 0.05)
    np.testing.assert_array_equal(ex.u_an, np.where(on, 0.3, 0.0))
    noisy = excitation(cmd, T, np.random.default_rng(5), sigma_n=0.05, noise_model="signal")
    assert np.std(noisy.u_an[~on]) > 0.03
    sent = excitation(cmd, T, np.random.default_rng(5), sigma_n=0.05).sent
    assert sent.has_antagonist and (sent.mu_an, sent.tau_an) != (0.2, 0.3)


def test_same_rng_same_excitation():
    cmd = Command(0.1, 0.5, 0.1)
    a = excitation(cmd, T, np.random.default_rng(9))
    b = excitation(cmd, T, np.random.default_rng(9))
    np.testing.assert_array_equal(a.u_ag, b.u_ag)
    assert a.onset == b.onset


def test_command_validation_and_bounds():
    with pytest.raises(ValueError):
        Command(0.1, 0.5, 0.1, mu_an=0.2)
    assert Command(0.1, 0.5, 0.1).in_bounds()
    assert not Command(0.5, 0.5, 0.1).in_bounds()
    # the latest onset, its pacemaker lag and the longest pulse fit inside the window
    latest_end = COMMAND_BOUNDS["mu"][1] + PACEMAKER_PERIOD + COMMAND_BOUNDS["sigma"][1]
    assert latest_end < WINDOW and PC_E_BOUNDS[1] < WINDOW


def test_the_window_start_narrows_the_onset_spread_near_mu_0():
    """The noisy onset max(0, μ + N(0, σ_n)) is clipped where the press window starts: at μ = 0
    half the onsets land on the first pacemaker pulse, so the gated onsets spread ~16 % less
    than at any μ ≥ 3 σ_n (where the spread no longer depends on μ). That is what
    Settings.mu_min = 0.15 s keeps the learner from exploiting."""
    def onset_sd(mu):
        rng = np.random.default_rng(4)
        on = np.array([excitation(Command(mu, 0.5, 0.1), T, rng).onset for _ in range(4000)])
        return on.std(ddof=1)

    sd0, sd15, sd25 = onset_sd(0.0), onset_sd(0.15), onset_sd(0.25)
    rel_se = 1 / math.sqrt(2 * 4000)  # relative standard error of an SD
    assert sd0 < 0.9 * sd15                             # measured 45 against 54 ms: 0.84
    assert abs(sd25 / sd15 - 1) < 6 * rel_se            # shift invariance once unclipped
    assert 0.050 < sd15 < 0.060                         # N(0, 50 ms) gated to a 70 ms grid: ~55 ms
