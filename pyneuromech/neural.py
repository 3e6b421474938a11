"""Neural channel: motor command, Treisman pacemaker gating and additive neuromuscular noise.

Paper: "Objective Function" (Eq. 1, θ = {μ, τ, σ} of A+, optional A- parameters),
"Neural Transmission: Noise and Delay" (additive Gaussian noise σ_n, Table 1; onset of μ
gated by a Treisman pacemaker with 70 ms pulses), "Muscles" (rectangular pulse that the
muscle's activation filter then low-pass filters).

Choices (one line each):
- The pulse is u(t) = τ for onset <= t < onset + σ, else 0 (rectangular, Eq. 1 and "Muscles").
- Noise model "command" (default): the command θ that is sent is corrupted, each of μ, τ, σ
  (and the A- triple) gets one additive N(0, σ_n) draw per press (μ, σ in s; τ in units of
  full excitation), clipped to >= 0. Reason: the paper adds the noise to "the motor command"
  θ, and σ_n = 0.05 s on the onset gives activation-time SDs of ~50 ms, the size of Table 2's
  (43-52 ms physical, 51 ms mid-air); white noise per sample would be averaged away by the
  4 Hz activation filter and leave no visible timing variability.
- Noise model "amplitude": only the pulse's amplitude is corrupted, one N(0, σ_n) draw per
  press on τ (and τ of A-), clipped to >= 0; onset and duration are sent as commanded, so
  the onset's imprecision is the pacemaker's alone. Reason: the paper's noise corrupts "the
  signal" whose onset the pacemaker then gates, and is not signal-dependent "since the forces
  ... are relatively small", i.e. it is a noise on force; measured in DESIGN.md §7.
- Noise model "signal": one independent N(0, σ_n) sample per neural sample of `t` added to
  the excitation before the muscle's activation filter (kept for comparison).
- The result is NOT clamped here; the muscle clamps its excitation to [0, 1] (DESIGN.md §3).
- A passive antagonist (no A- command) gets u_an = 0 exactly, no noise: it receives no
  command, so there is no command signal to corrupt (paper: "resists motion passively").
- Pacemaker: pulses at phase + k·70 ms; a command's (noisy) onset is moved to the first pulse
  at or after it, so onsets are quantised to the 70 ms grid (0 <= onset − μ < 70 ms). The
  phase is 0 (the clock runs from the command) by default, so the gating is deterministic:
  the paper reports perceptual error falling to ~1.5e-6 s when the noise is lowered to
  1e-9, which a randomly phased clock (±20 ms of jitter) would not allow. `random_phase=True`
  draws it U[0, 70 ms) per press instead. A+ and A- share one clock.
- rng draw order per call: phase (random_phase only), then A+ noise, then A- noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

#: Length of one press window, s (t = 0 is the command; 1 s holds a ~100 ms contact plus
#: the 0.3 s latest onset, the 0.3 s longest pulse and the feedback latencies).
WINDOW: float = 1.0

#: Physiologically plausible extrema of θ (paper Eq. 1: "we have set physiologically
#: plausible extrema"; the values are not given there, so they are chosen here):
COMMAND_BOUNDS: dict[str, tuple[float, float]] = {
    # onset μ, s: 0 (immediately) .. 0.3 s, leaving room for the press inside WINDOW.
    "mu": (0.0, 0.3),
    # amplitude τ, fraction of full excitation: 2 % (barely moves the finger) .. 100 %.
    "tau": (0.02, 1.0),
    # duration σ, s: 20 ms (shortest twitch-scale burst) .. 300 ms (a slow, held press).
    "sigma": (0.02, 0.3),
}
#: Same extrema for the optional antagonist (A-) command.
ANTAGONIST_BOUNDS: dict[str, tuple[float, float]] = {
    "mu_an": COMMAND_BOUNDS["mu"],
    "tau_an": COMMAND_BOUNDS["tau"],
    "sigma_an": COMMAND_BOUNDS["sigma"],
}
#: Expected p-center pc_e, s after the command: 0 .. 0.8 s (up to the latest onset plus the
#: longest pulse plus feedback latency, inside WINDOW).
PC_E_BOUNDS: tuple[float, float] = (0.0, 0.8)
#: The learner searches pc_e as a lag after the commanded onset, pc_e = μ + lag (a linear
#: change of coordinates of (θ, pc_e)): the observed p-center moves with μ, so in absolute
#: coordinates the E_P valley runs diagonally across (μ, pc_e), which an axis-aligned (ARD)
#: GP learns slowly; as a lag it is nearly parallel to the μ axis. 0..0.5 s keeps pc_e in
#: PC_E_BOUNDS.
PC_LAG_BOUNDS: tuple[float, float] = (0.0, 0.5)

#: Treisman pacemaker period, s (paper: "pulses at 70 ms intervals").
PACEMAKER_PERIOD: float = 0.070
#: Neuromuscular noise SD, in excitation units (fraction of full excitation), Table 1.
SIGMA_N: float = 5e-2


@dataclass(frozen=True)
class Command:
    """Motor command θ (paper Eq. 1): agonist onset μ (s), amplitude τ (0..1), duration σ (s);
    optional antagonist (A-) onset/amplitude/duration, all None = passive antagonist."""

    mu: float
    tau: float
    sigma: float
    mu_an: float | None = None
    tau_an: float | None = None
    sigma_an: float | None = None

    def __post_init__(self) -> None:
        an = (self.mu_an, self.tau_an, self.sigma_an)
        if any(v is None for v in an) and not all(v is None for v in an):
            raise ValueError("antagonist command needs all of mu_an, tau_an, sigma_an or none")
        if self.sigma < 0 or (self.sigma_an is not None and self.sigma_an < 0):
            raise ValueError("durations must be >= 0")

    @property
    def has_antagonist(self) -> bool:
        return self.mu_an is not None

    def in_bounds(self) -> bool:
        """True if every given parameter lies within COMMAND_BOUNDS / ANTAGONIST_BOUNDS."""
        vals = {"mu": self.mu, "tau": self.tau, "sigma": self.sigma}
        bounds = dict(COMMAND_BOUNDS)
        if self.has_antagonist:
            vals.update(mu_an=self.mu_an, tau_an=self.tau_an, sigma_an=self.sigma_an)
            bounds.update(ANTAGONIST_BOUNDS)
        return all(bounds[k][0] <= v <= bounds[k][1] for k, v in vals.items())


@dataclass(frozen=True)
class Pacemaker:
    """Treisman pacemaker (paper "Neural Transmission"): pulses at phase + k·period."""

    period: float = PACEMAKER_PERIOD
    random_phase: bool = False

    def draw_phase(self, rng: np.random.Generator) -> float:
        """Phase of the pulse train for one press: 0, or U[0, period) with random_phase."""
        return float(rng.uniform(0.0, self.period)) if self.random_phase else 0.0

    def gate(self, mu: float, phase: float) -> float:
        """Time of the first pulse at or after `mu` (pulses at phase + k·period, k integer)."""
        # an onset within 1 us after a pulse counts as on it (float round-off and noise far
        # below any physiological time scale must not move it a whole period)
        k = math.ceil((mu - phase - 1e-6) / self.period)
        return phase + k * self.period


class Excitation(NamedTuple):
    """Noisy excitation signals on the grid `t`, the gated onsets (s) and the command sent."""

    u_ag: np.ndarray
    onset: float
    u_an: np.ndarray
    onset_an: float | None
    phase: float
    sent: "Command | None" = None


NOISE_MODELS = ("command", "amplitude", "signal")


def pulse(t: np.ndarray, onset: float, amplitude: float, duration: float) -> np.ndarray:
    """Rectangular pulse: amplitude on [onset, onset + duration), 0 elsewhere."""
    t = np.asarray(t, dtype=float)
    return np.where((t >= onset) & (t < onset + duration), float(amplitude), 0.0)


def excitation(
    command: Command,
    t: np.ndarray,
    rng: np.random.Generator,
    sigma_n: float = SIGMA_N,
    pacemaker: Pacemaker | None = None,
    noise_model: str = "command",
) -> Excitation:
    """Muscle excitation for one press (paper "Neural Transmission", Eq. 1).

    Returns the pacemaker-gated rectangular pulse(s) with the neuromuscular noise of
    `noise_model` (see the module notes), the gated onsets and the command actually sent.
    """
    if noise_model not in NOISE_MODELS:
        raise ValueError(f"unknown noise model {noise_model!r}; use one of {NOISE_MODELS}")
    pm = pacemaker or Pacemaker()
    t = np.asarray(t, dtype=float)
    phase = pm.draw_phase(rng)
    if noise_model in ("command", "amplitude"):
        def noisy(v: float) -> float:
            return max(0.0, float(v) + float(rng.normal(0.0, sigma_n)))

        if noise_model == "command":
            sent = Command(noisy(command.mu), noisy(command.tau), noisy(command.sigma))
            if command.has_antagonist:
                sent = Command(sent.mu, sent.tau, sent.sigma, noisy(command.mu_an),
                               noisy(command.tau_an), noisy(command.sigma_an))
        else:
            sent = Command(command.mu, noisy(command.tau), command.sigma)
            if command.has_antagonist:
                sent = Command(sent.mu, sent.tau, sent.sigma, command.mu_an,
                               noisy(command.tau_an), command.sigma_an)
        onset = pm.gate(sent.mu, phase)
        u_ag = pulse(t, onset, sent.tau, sent.sigma)
        if sent.has_antagonist:
            onset_an = pm.gate(sent.mu_an, phase)
            u_an = pulse(t, onset_an, sent.tau_an, sent.sigma_an)
        else:
            onset_an, u_an = None, np.zeros_like(t)
        return Excitation(u_ag=u_ag, onset=onset, u_an=u_an, onset_an=onset_an, phase=phase, sent=sent)
    onset = pm.gate(command.mu, phase)
    u_ag = pulse(t, onset, command.tau, command.sigma) + rng.normal(0.0, sigma_n, t.shape)
    if command.has_antagonist:
        onset_an = pm.gate(command.mu_an, phase)
        u_an = pulse(t, onset_an, command.tau_an, command.sigma_an) + rng.normal(
            0.0, sigma_n, t.shape
        )
    else:
        onset_an, u_an = None, np.zeros_like(t)
    return Excitation(u_ag=u_ag, onset=onset, u_an=u_an, onset_an=onset_an, phase=phase, sent=command)
