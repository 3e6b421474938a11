"""Start height, activation detection ("Display") and the four sensory p-centers.

Paper: "Display" (activation event when x_b passes a threshold; Gaussian event-to-beep and
event-to-display delays), "Sensory Feedback and Computation of p-Centers" (mechanoreception,
proprioception, audition, vision; each p-center is the time of the peak of its noisy
signal), Table 1 (σ_m, σ_p, σ_a, σ_v), "Simulating button presses" / MODEL.md §2 (start
heights).

Choices (one line each):
- Start height, physical buttons: |N(0, 1 mm)| above the cap (finger rests on it, SD 1 mm;
  folded so the finger never starts inside the cap).
- Start height, touch and mid-air: N(30 mm, 7 mm) above s = 0, clipped to >= 1 mm (a
  finger cannot start on or below the surface / the mid-air activation plane's reference).
- Activation: first sample with x_b >= x_make (from below), release: first later x_b <= x_break
  (make/break hysteresis, DESIGN.md §4); event times linearly interpolated between samples.
- "Pulp compression signal" = the compression RATE d(delta)/dt (m/s, np.gradient): only the
  rate has the "negative and positive components" the paper names, its positive part is
  indentation and its negative part retraction, each with one peak per press; delta itself
  is >= 0 and has a single peak.  σ_m = 1e-8 is therefore in m/s.
- Noise is added per sample BEFORE rectification (the paper: peak "after signal-specific
  Gaussian noise is applied"); the peak of max(r + n, 0) is argmax(r + n), of max(−r − n, 0)
  is argmin(r + n).
- Proprioception: downward finger travel from the start, s_finger[0] − s_finger (m), plus
  N(0, σ_p = 8e-7 m) per sample; p-center = time of its maximum.
- p-centers are sample times (no sub-sample refinement: the paper takes "the maximum").
- Missing cues are NaN, decided on the noiseless signal: no contact (delta never > 0) => no
  mechanoreception; no indentation / retraction phase => that one is NaN; finger never moved
  down => no proprioception; no activation => no audio / visual.
- Audio / visual onsets = activation + latency, latency ~ N(mean, σ), clipped at >= 0
  (feedback cannot precede its event).  Table 1's σ_a = 5e-4 and σ_v = 2e-2 are taken in s.
- Mean latencies are not in the paper; chosen audio 20 ms, visual 50 ms (engineering
  estimates: the switch click is immediate and a computer beep takes a few audio buffers;
  a 60 Hz display pipeline takes about three frames).  Only their order is from the paper
  ("auditory modality is faster and more reliable than the visual" [3]); with MLE weights
  that depend only on variances, a mean latency shifts pc_o by a constant that pc_e learns.
- rng draws per press, always in this order and count (so the stream does not depend on the
  outcome): n rate-noise samples, n proprioception samples, audio latency, visual latency.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Mapping

import numpy as np

from .trajectory import Trajectory

ButtonKind = Literal["linear", "tactile", "touch", "midair"]
PHYSICAL_KINDS = frozenset({"linear", "tactile"})
CUE_NAMES = ("mech_indent", "mech_retract", "proprio", "audio", "visual")


def normalize_kind(button_kind: str) -> str:
    """'mid-air' / 'mid_air' / 'MidAir' -> 'midair'; validates the kind."""
    k = button_kind.lower().replace("-", "").replace("_", "")
    if k not in ("linear", "tactile", "touch", "midair"):
        raise ValueError(f"unknown button kind {button_kind!r}")
    return k


def draw_start_height(
    button_kind: str,
    rng: np.random.Generator,
    *,
    sd_on_cap: float = 1e-3,
    mean_hover: float = 30e-3,
    sd_hover: float = 7e-3,
    min_hover: float = 1e-3,
) -> float:
    """Start height of the pulp above s = 0 (m) for one press (MODEL.md §2)."""
    if normalize_kind(button_kind) in PHYSICAL_KINDS:
        return float(abs(rng.normal(0.0, sd_on_cap)))
    return float(max(min_hover, rng.normal(mean_hover, sd_hover)))


@dataclass(frozen=True)
class SensoryNoise:
    """Sensor noise (Table 1) and feedback latencies.

    sigma_m: m/s per sample on d(delta)/dt; sigma_p: m per sample on finger travel;
    sigma_a / sigma_v: s, SD of the audio / visual latency; mean_a / mean_v: s, their means.
    """

    sigma_m: float = 1e-8
    sigma_p: float = 8e-7
    sigma_a: float = 5e-4
    sigma_v: float = 2e-2
    mean_a: float = 0.020
    mean_v: float = 0.050

    def __post_init__(self) -> None:
        for name in ("sigma_m", "sigma_p", "sigma_a", "sigma_v", "mean_a", "mean_v"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ValueError(f"SensoryNoise.{name} = {v!r} must be a finite number >= 0")


@dataclass(frozen=True)
class ActivationDetector:
    """Make/break threshold detector on the transducer signal x_b (paper "Display")."""

    x_make: float
    x_break: float

    def __post_init__(self) -> None:
        if not self.x_break < self.x_make:
            raise ValueError("x_break must be below x_make (hysteresis)")

    @classmethod
    def for_trajectory(cls, traj: Trajectory) -> "ActivationDetector":
        return cls(traj.x_make, traj.x_break)

    def on_mask(self, x_b: np.ndarray) -> np.ndarray:
        """Per sample: is the button activated (the hysteresis state after that sample)?"""
        x = np.asarray(x_b, dtype=float)
        idx = np.arange(x.size)
        last_above = np.maximum.accumulate(np.where(x >= self.x_make, idx, -1))
        last_below = np.maximum.accumulate(np.where(x <= self.x_break, idx, -1))
        return last_above > last_below

    def events(self, t: np.ndarray, x_b: np.ndarray) -> list[tuple[float, float | None]]:
        """All (activation, release-or-None) pairs, interpolated crossing times (s)."""
        t = np.asarray(t, dtype=float)
        x = np.asarray(x_b, dtype=float)
        on = self.on_mask(x).astype(np.int8)
        d = np.diff(on)
        rises = list(np.flatnonzero(d == 1) + 1)
        falls = list(np.flatnonzero(d == -1) + 1)

        def cross(i: int, level: float) -> float:
            if i == 0:
                return float(t[0])
            x0, x1 = x[i - 1], x[i]
            return float(t[i - 1] + (level - x0) / (x1 - x0) * (t[i] - t[i - 1]))

        act = ([float(t[0])] if on[0] else []) + [cross(i, self.x_make) for i in rises]
        rel = [cross(i, self.x_break) for i in falls]
        return [(a, rel[j] if j < len(rel) else None) for j, a in enumerate(act)]

    def activation_time(self, t: np.ndarray, x_b: np.ndarray) -> float | None:
        """Time of the first activation event (s), or None if x_b never reaches x_make."""
        ev = self.events(t, x_b)
        return ev[0][0] if ev else None

    def release_time(self, t: np.ndarray, x_b: np.ndarray) -> float | None:
        """Time of the first release after the first activation (s), or None."""
        ev = self.events(t, x_b)
        return ev[0][1] if ev else None


def detect_activation(traj: Trajectory) -> float | None:
    """First activation time of a trajectory with its own make/break thresholds."""
    return ActivationDetector.for_trajectory(traj).activation_time(traj.t, traj.x_b)


@dataclass(frozen=True)
class InputDevice:
    """The input pipeline between the transducer and the software (paper "Display"; "latency
    and inaccuracies in tracking are known issues" of mid-air buttons): the device reads x_b
    at `scan_rate` Hz (0: continuously), each reading with N(0, `noise`) in x_b's units,
    applies the make/break hysteresis to its readings, and reports the activation `latency` s
    after the reading that crossed x_make. Audio and visual feedback start from that report.
    All three 0 (the default) is the ideal device of the paper's model. `buttons` names the
    button kinds the device sits behind, comma-separated ("" = every button): a hand tracker
    is mid-air's pipeline, not a key matrix's, and its noise in metres of finger travel would
    fire touch's display on its own (x_b is a compression of micrometres there).

    Examples (orders of magnitude, not defaults): a USB keyboard scans at 125-1000 Hz; a
    touch controller at 60-240 Hz; a Leap Motion hand tracker delivers ~120 frames/s in its
    balanced mode with a static SD below 0.5 mm. rng draws per press, only when used: the
    scan phase U[0, 1/scan_rate), then one noise sample per reading.
    """

    scan_rate: float = 0.0
    latency: float = 0.0
    noise: float = 0.0
    buttons: str = ""

    def __post_init__(self) -> None:
        for name in ("scan_rate", "latency", "noise"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ValueError(f"InputDevice.{name} = {v!r} must be a finite number >= 0")
        if not isinstance(self.buttons, str):
            raise ValueError(f"InputDevice.buttons = {self.buttons!r} must be button kinds, comma-separated")
        for name in self.buttons.split(",") if self.buttons.strip() else ():
            try:
                normalize_kind(name.strip())
            except ValueError:
                raise ValueError(f"InputDevice.buttons names {name.strip()!r}, not a button kind (linear, tactile, "
                                 f"touch, midair; comma-separated, or empty for every button)") from None

    def applies_to(self, button_kind: str) -> bool:
        """True if this device sits behind buttons of ``button_kind`` (`buttons`)."""
        if not self.buttons.strip():
            return True
        return normalize_kind(button_kind) in {normalize_kind(b.strip()) for b in self.buttons.split(",")}

    def for_button(self, button_kind: str) -> "InputDevice":
        """The device a press of ``button_kind`` goes through: this one, or the ideal one."""
        return self if self.applies_to(button_kind) else InputDevice()

    def false_activation_risk(self, x_make: float, window: float, dt: float) -> float:
        """The chance that the readings of a button at rest (x_b = 0) cross ``x_make`` on the
        device's noise alone within one press window: 1 - Φ(x_make/noise)^n over its n
        readings (window × scan_rate, or window / dt, the trajectory's step, when it reads
        continuously)."""
        if self.noise <= 0:
            return 0.0
        from scipy.stats import norm

        n = max(1, int(round(window * self.scan_rate if self.scan_rate > 0 else window / dt)))
        return float(-np.expm1(n * norm.logcdf(x_make / self.noise)))

    @property
    def ideal(self) -> bool:
        return self.scan_rate == 0 and self.latency == 0 and self.noise == 0

    def readings(self, traj: Trajectory, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """(times, values) of the device's readings of x_b over the press window."""
        t, x = traj.t, traj.x_b
        if self.scan_rate > 0:
            period = 1.0 / self.scan_rate
            ts = np.arange(rng.uniform(0.0, period), t[-1], period)
            xs = np.interp(ts, t, x)
        else:
            ts, xs = t, np.array(x, dtype=float)
        if self.noise > 0:
            xs = xs + rng.normal(0.0, self.noise, xs.size)
        return ts, xs

    def activation_time(self, traj: Trajectory, rng: np.random.Generator) -> float | None:
        """When the software learns of the activation (s), or None if the device never saw one."""
        if self.ideal:
            return detect_activation(traj)
        ts, xs = self.readings(traj, rng)
        det = ActivationDetector.for_trajectory(traj)
        if self.scan_rate > 0:  # a scanning device knows only its reading times
            on = det.on_mask(xs)
            first = int(np.argmax(on)) if on.any() else None
            t_dev = None if first is None else float(ts[first])
        else:
            t_dev = det.activation_time(ts, xs)
        return None if t_dev is None else t_dev + self.latency


def contact_made(traj: Trajectory) -> bool:
    """True if the pulp was ever compressed (delta > 0): the cap / surface was touched."""
    return bool(np.any(traj.delta > 0.0))


def feedback_onsets(
    activation_time: float | None, rng: np.random.Generator, noise: SensoryNoise
) -> tuple[float, float]:
    """(audio, visual) onset times, s: activation + N(mean, σ) latency clipped at 0; NaN
    if not activated.  Always draws two normals (audio first)."""
    lat_a = max(0.0, rng.normal(noise.mean_a, noise.sigma_a))
    lat_v = max(0.0, rng.normal(noise.mean_v, noise.sigma_v))
    if activation_time is None or not np.isfinite(activation_time):
        return float("nan"), float("nan")
    return float(activation_time + lat_a), float(activation_time + lat_v)


def pulp_rate(traj: Trajectory) -> np.ndarray:
    """Noiseless mechanoreceptive signal d(delta)/dt, m/s (positive = indentation)."""
    return np.gradient(traj.delta, traj.dt)


def finger_travel(traj: Trajectory) -> np.ndarray:
    """Noiseless proprioceptive signal: downward finger travel from the start, m."""
    return traj.s_finger[0] - traj.s_finger


@dataclass(frozen=True)
class Observation:
    """What the sensors delivered for one press: the noisy signals and the feedback onsets.

    rate / travel are the noisy mechanoreceptive (m/s) and proprioceptive (m) signals;
    has_* say (from the noiseless signal) whether that cue exists at all.
    """

    t: np.ndarray
    rate: np.ndarray
    travel: np.ndarray
    has_indent: bool
    has_retract: bool
    has_proprio: bool
    audio: float
    visual: float

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    def p_centers(self) -> dict[str, float]:
        """The five single-cue p-centers (s), NaN for a missing cue."""
        nan = float("nan")
        return {
            "mech_indent": float(self.t[np.argmax(self.rate)]) if self.has_indent else nan,
            "mech_retract": float(self.t[np.argmin(self.rate)]) if self.has_retract else nan,
            "proprio": float(self.t[np.argmax(self.travel)]) if self.has_proprio else nan,
            "audio": self.audio,
            "visual": self.visual,
        }


def observe(
    traj: Trajectory,
    activation_time: float | None,
    rng: np.random.Generator,
    noise: SensoryNoise = SensoryNoise(),
) -> Observation:
    """Apply the sensors' noise to one trajectory (paper "Sensory Feedback ...")."""
    rate_clean = pulp_rate(traj)
    travel_clean = finger_travel(traj)
    rate = rate_clean + rng.normal(0.0, noise.sigma_m, traj.n)
    travel = travel_clean + rng.normal(0.0, noise.sigma_p, traj.n)
    audio, visual = feedback_onsets(activation_time, rng, noise)
    contact = contact_made(traj)
    return Observation(
        t=traj.t,
        rate=rate,
        travel=travel,
        has_indent=contact and bool(np.any(rate_clean > 0.0)),
        has_retract=contact and bool(np.any(rate_clean < 0.0)),
        has_proprio=bool(np.max(travel_clean) > 0.0),
        audio=audio,
        visual=visual,
    )


def p_centers(
    traj: Trajectory | Mapping,
    activation_time: float | None,
    rng: np.random.Generator,
    noise: SensoryNoise = SensoryNoise(),
) -> dict[str, float]:
    """Single-cue p-centers (s) with keys CUE_NAMES; missing cues are NaN."""
    if not isinstance(traj, Trajectory):
        traj = Trajectory.from_mapping(traj)
    return observe(traj, activation_time, rng, noise).p_centers()
