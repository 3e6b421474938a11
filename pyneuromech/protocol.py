"""The experiment protocol (paper "Training and testing", "Simulating Button Presses").

One-call functions:

- `simulate_press(button, command, ...)`: one attempt, with its trajectory, activation,
  p-centers, integrated p-center and cost terms.
- `train(button, trials=60, omega=0.33, seed=1, out=...)`: Bayesian motor learning over
  (θ, pc_e), each trial 10 attempts with one command scored by their mean (Eq. 2); then the
  best command tested on 100 independent presses; `result.json`, trajectories, figures.

Experiments over several trainings (`table2`, `compare`, `sweep`) are in
`pyneuromech.experiments`; `_train_all` here runs their trainings, in worker processes too.

Randomness: attempt a of trial k draws from ``default_rng([seed, k, a])`` and test press i
from ``default_rng([seed, TEST_STREAM, i])``, so a run is bit-for-bit repeatable and does not
depend on the order the presses are simulated in. Draw order within a press: start height,
neural channel, the input device (only a non-ideal one: scan phase, reading noise), sensors.
"""
from __future__ import annotations

import functools
import json
import math
import re
import signal
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from . import _line_buffered, neural, sensing
from .cosim import PROTOCOL_PARAMETERS, CoupledPress, FusedPress, ModelParameter
from .fmi import FMUError
from .cues import Percept, perceive
from .neural import Command, Pacemaker, excitation
from .objective import F_REF, OMEGA, AttemptCost, attempt_cost_from_trajectory, trial_score
from .sensing import InputDevice, SensoryNoise, draw_start_height
from .trajectory import DV_FEATURE_LABELS, Trajectory, dv_feature_summary, dv_features

BUTTONS = ("linear", "tactile", "touch", "midair")
FUSED_FMU = {"linear": "LinearPress", "tactile": "TactilePress", "touch": "TouchPress", "midair": "MidAirPress"}
BUTTON_FMU = {"linear": "LinearButton", "tactile": "TactileButton", "touch": "TouchButton", "midair": "MidAirButton"}
TEST_STREAM = 1_000_003
#: the noise of the "retest" rule's presses: its own stream, so the test presses stay independent
RETEST_STREAM = 1_000_033
DEFAULT_TRIALS = 60
#: A moderate command for a single demonstration press (μ s, τ, σ s); touch and mid-air
#: start 3 cm above the surface and need a stronger, longer pulse to get there.
DEFAULT_COMMAND = (0.10, 0.35, 0.12)
DEFAULT_COMMANDS = {"linear": DEFAULT_COMMAND, "tactile": DEFAULT_COMMAND,
                    "touch": (0.10, 0.7, 0.2), "midair": (0.10, 0.7, 0.2)}

METRICS = ("perceptual_error_ms", "perceptual_error_sd_ms", "activation_time_sd_ms",
           "activation_success", "peak_muscle_force_n")


#: Bounds that keep a run within memory and time (a press is held sample by sample).
MAX_STEPS = 10_000_000  # samples per press window, for each of h, h_coupled, dt_neural, scan rate
MAX_PRESSES = 1_000_000  # attempts per trial, test presses
MAX_TRIALS = 10_000  # learning trials: the GP's cost grows with the cube of the points told
MAX_OMEGA = 1e3
MIN_F_REF = 1e-3  # N
MAX_SIGMA_N = 1.0  # σ_n: 20x Table 1's 0.05; above it the noise on μ exceeds the 1 s window itself
MAX_START = 0.1  # m, start heights' mean and SDs: 10 cm of reach strains Eq. 4's muscles by a third
MAX_SEED = 2**32 - 1  # numpy's RandomState (skopt's) takes seeds below 2**32


class ProtocolError(ValueError):
    """A bad argument to the protocol (unknown button, command out of bounds, ...)."""


class ProtocolTypeError(ProtocolError, TypeError):
    """An argument of the Python API of the wrong type (``train(trials=2.5)``): a TypeError, and
    a ProtocolError as every other refusal of the protocol."""


@dataclass(frozen=True)
class Settings:
    """Protocol constants; every field is a parameter a researcher may change."""

    window: float = neural.WINDOW  # s, one press window from the command
    h: float = 1e-3  # s, communication step of the fused path
    h_coupled: float = 1e-4  # s, communication step of the separate-FMU path (DESIGN.md §6)
    # the muscles step once every this many steps h_coupled on that path, over that many
    # (a multirate master: finger and button still at h_coupled; DESIGN.md §6)
    muscle_steps: int = 1
    # on that path, give the finger FMU its inputs' time derivatives over each step when it
    # takes them (FMI 2.0 canInterpolateInputs; the project's Finger.fmu does): the cap's
    # position and velocity extrapolated within the step, the muscles' force interpolated,
    # instead of held (DESIGN.md §6: the key switches' coupling error falls 8-9x at 0.1 ms)
    interpolate_inputs: bool = True
    # s, the RK4 step the master integrates a Model Exchange button FMU with (fmi.SlaveME;
    # fmus/README.md): the shipped buttons' internal step; a stiffer button needs a smaller one
    me_step: float = 1e-4
    dt_neural: float = 1e-3  # s, sample period of the neural channel
    attempts: int = 10  # attempts per trial (paper)
    test_presses: int = 100  # independent test presses of the best command (paper)
    omega: float = OMEGA  # ergonomics weight ω of Eq. 2
    # N, the force F_M is divided by in Eq. 2 (objective.py): 1 N keeps ω·F_M on E_A's scale;
    # e.g. 10 N (full activation at rest length) is the normalised reading
    f_ref: float = F_REF
    sigma_n: float = neural.SIGMA_N
    noise: SensoryNoise = field(default_factory=SensoryNoise)
    # the input pipeline's scan rate, latency and reading noise (sensing.InputDevice); ideal by default
    device: InputDevice = field(default_factory=InputDevice)
    noise_model: str = "command"  # neural noise on the sent command θ, "amplitude" (τ only) or "signal" (neural.py)
    pacemaker_period: float = neural.PACEMAKER_PERIOD
    pacemaker_random_phase: bool = False
    # mid-air activation plane: "fixed" in space 3 cm below the mean start height (a tracked
    # virtual plane does not move with the finger), or "start": 3 cm below each press's start
    midair_plane: str = "fixed"
    # where both muscles are at rest (Eq. 4's strain 0): "start", the pose each press starts
    # from; or "nominal", fixed in space at the mean start height (on the cap, or 3 cm above
    # the surface), so a press that starts elsewhere begins off its rest pose (DESIGN.md §3)
    rest_pose: str = "start"
    cue_variances: str = "sensor"  # MLE σ_i: the senses' own timing variance, or "table1" (cues.py)
    # a press whose only cue is proprioception (no contact, no activation: a touch press short
    # of the surface, a mid-air press short of the plane): "cue", its p-center is the
    # proprioceptive peak; or "window_start", it has none and pc_o falls at t = 0, as a peak
    # search over the empty signals would put it (a reading of the paper, DESIGN.md §7)
    proprio_alone: str = "cue"
    mean_start_hover: float = 30e-3
    start_sd_on_cap: float = 1e-3
    start_sd_hover: float = 7e-3
    # how the best command is chosen (optimizer.BEST_CRITERIA): "mean", the lowest GP mean
    # over the visited points; "uci", bayesopt's default; "observed", the lowest trial score;
    # "retest", the retest_candidates points of lowest GP mean each pressed retest_presses times
    # more, on the same noise, and the lowest there tested (an extra stage, not the paper's)
    best: str = "mean"
    retest_candidates: int = 5
    retest_presses: int = 20
    # after each trial, also tell the learner the same θ at the pc_e that its observed p-centers
    # favour (their median), scored from the same presses (optimizer.MotorLearner.tell); the
    # tested command is the best of those points (DESIGN.md §7; False: the paper's learner alone)
    hindsight: bool = True
    # s, the lowest onset μ the learner may command. The noisy onset μ + N(0, σ_n) is clipped
    # at the window's start, which narrows its spread near μ = 0, and the learner exploits it;
    # 0.15 s (3 σ_n) leaves the noise whole in 99.9 % of presses (DESIGN.md §7; 0: the full range)
    mu_min: float = 0.15
    # how the learner searches pc_e: "lag", after the commanded onset (pc_e = μ + lag, the E_P
    # valley axis-aligned for the ARD kernel; neural.PC_LAG_BOUNDS), or "absolute", pc_e itself
    # in neural.PC_E_BOUNDS, as the paper's Eq. 2 writes it (DESIGN.md §7)
    pc_e_search: str = "lag"
    # parameters of the press model set before every press, (name, value) pairs named as in the
    # composite Modelica model (Examples.<Kind>Press): finger.c_f, agonist.PCSA, L0,
    # button.m_cap, x_make, ...; on the separate FMUs the same names reach the finger, both
    # muscles or the button (cosim.coupled_parameters; a button FMU's own names). From the
    # command line: --set model.finger.c_f=3; `pyneuromech parameters` lists them
    model: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        from .neural import NOISE_MODELS
        from .optimizer import BEST_CRITERIA

        choices = {"noise_model": NOISE_MODELS, "midair_plane": ("fixed", "start"),
                   "rest_pose": ("start", "nominal"),
                   "cue_variances": ("sensor", "table1"), "proprio_alone": ("cue", "window_start"),
                   "best": BEST_CRITERIA,
                   "pc_e_search": ("lag", "absolute")}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ProtocolError(f"Settings.{name} = {getattr(self, name)!r}; use one of {', '.join(allowed)}")
        for name in ("window", "h", "h_coupled", "dt_neural"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ProtocolError(f"Settings.{name} = {v!r} must be a positive number of seconds")
            if name != "window" and v > self.window / 10:
                raise ProtocolError(f"Settings.{name} = {v!r} s is more than a tenth of the {self.window} s "
                                    f"press window; use a smaller step")
        # (a communication step shorter than me_step is one RK4 step of its own length)
        if not (isinstance(self.me_step, (int, float)) and math.isfinite(self.me_step) and 0 < self.me_step <= 1e-3):
            raise ProtocolError(f"Settings.me_step = {self.me_step!r} must be a positive number of seconds, at most "
                                f"1e-3 (the default 1e-4 is the shipped buttons' RK4 step)")
        m = self.muscle_steps
        if not (isinstance(m, (int, np.integer)) and not isinstance(m, bool) and m >= 1):
            raise ProtocolError(f"Settings.muscle_steps = {m!r} must be a whole number >= 1")
        if m > 1:
            if m * self.h_coupled > self.dt_neural * (1 + 1e-9):
                raise ProtocolError(f"Settings.muscle_steps = {m} makes the muscles' step {m * self.h_coupled:g} s, "
                                    f"longer than the excitation's sample period dt_neural = {self.dt_neural:g} s, "
                                    f"whose samples they would skip; at most {int(self.dt_neural / self.h_coupled + 1e-9)}")
            if round(self.window / self.h_coupled) % m:
                raise ProtocolError(f"Settings.muscle_steps = {m} does not divide the press window's "
                                    f"{round(self.window / self.h_coupled)} steps; use a divisor of it")
        for name in ("sigma_n", "start_sd_on_cap", "start_sd_hover"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ProtocolError(f"Settings.{name} = {v!r} must be a finite number >= 0")
        for name in ("pacemaker_period", "mean_start_hover", "f_ref"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ProtocolError(f"Settings.{name} = {v!r} must be a positive number")
        if self.sigma_n > MAX_SIGMA_N:
            raise ProtocolError(f"Settings.sigma_n = {self.sigma_n:g} is above {MAX_SIGMA_N:g}: the noise on the "
                                f"onset would exceed the press window (Table 1's σ_n is 0.05)")
        for name in ("mean_start_hover", "start_sd_on_cap", "start_sd_hover"):
            v = getattr(self, name)
            if v > MAX_START:
                raise ProtocolError(f"Settings.{name} = {v:g} m is above {MAX_START:g} m, beyond the finger's "
                                    f"reach (start heights are in m: the paper's are 3 cm, SD 7 mm and 1 mm)")
        latest = neural.COMMAND_BOUNDS["mu"][1] + neural.COMMAND_BOUNDS["sigma"][1]
        if self.window < latest:
            raise ProtocolError(f"Settings.window = {self.window:g} s is shorter than the latest onset plus the "
                                f"longest pulse a command may have ({latest:g} s); give a window of at least that")
        mu_hi = neural.COMMAND_BOUNDS["mu"][1]
        if not (isinstance(self.mu_min, (int, float)) and 0.0 <= self.mu_min < mu_hi):
            raise ProtocolError(f"Settings.mu_min = {self.mu_min!r} must lie in [0, {mu_hi:g}) s, below "
                                f"the latest onset the learner may command")
        for name in ("attempts", "test_presses", "retest_candidates", "retest_presses"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and 1 <= v <= MAX_PRESSES):
                raise ProtocolError(f"Settings.{name} = {v!r} must be a whole number in 1..{MAX_PRESSES:,}")
        # a press is held in memory sample by sample: bound its samples before any is made
        rate = self.device.scan_rate
        for name, v, n in (("h", self.h, self.window / self.h),
                           ("h_coupled", self.h_coupled, self.window / self.h_coupled),
                           ("dt_neural", self.dt_neural, self.window / self.dt_neural),
                           ("device.scan_rate", rate, self.window * rate)):
            if n > MAX_STEPS:
                raise ProtocolError(f"Settings.window = {self.window:g} s with {name} = {v:g} "
                                    f"makes {n:.3g} samples per press, more than {MAX_STEPS:.0e}; use a shorter "
                                    f"window or a coarser step or rate")
        if self.window / self.me_step > MAX_STEPS * 10:
            raise ProtocolError(f"Settings.me_step = {self.me_step:g} s makes {self.window / self.me_step:.3g} RK4 "
                                f"steps per press, more than {MAX_STEPS * 10:.0e}; use a larger step")
        for name in ("noise.mean_a", "noise.mean_v", "noise.sigma_a", "noise.sigma_v", "device.latency"):
            group, _, field_ = name.partition(".")
            v = getattr(getattr(self, group), field_)
            if v > self.window:
                raise ProtocolError(f"Settings.{name} = {v:g} s is longer than the {self.window:g} s press window; "
                                    f"feedback latencies are tens of ms")
        if not self.f_ref >= MIN_F_REF:
            raise ProtocolError(f"Settings.f_ref = {self.f_ref!r} N is below {MIN_F_REF:g} N; F_M / f_ref would "
                                f"swamp every other term of Eq. 2 (1 N is the default, 10 N full activation)")
        for pair in self.model:
            if not (isinstance(pair, tuple) and len(pair) == 2 and isinstance(pair[0], str) and pair[0]
                    and isinstance(pair[1], (int, float)) and math.isfinite(pair[1])):
                raise ProtocolError(f"Settings.model entry {pair!r} must be a (parameter name, finite number) pair")
            if pair[0] in PROTOCOL_PARAMETERS:
                raise ProtocolError(f"model.{pair[0]} is set by the protocol before every press; change the start "
                                    f"heights, rest_pose or midair_plane settings instead")
        names = [name for name, _ in self.model]
        if len(set(names)) != len(names):
            raise ProtocolError(f"Settings.model sets a parameter twice: {sorted(n for n in set(names) if names.count(n) > 1)}")
        if not (isinstance(self.omega, (int, float)) and 0 <= self.omega <= MAX_OMEGA):
            raise ProtocolError(f"Settings.omega = {self.omega!r} must lie in 0..{MAX_OMEGA:g} (ω·F_M against "
                                f"E_A = 1: 0.33 is the paper's)")

    @classmethod
    def from_assignments(cls, items: list[str], base: "Settings | None" = None) -> "Settings":
        """Settings with ``NAME=VALUE`` overrides (``noise.NAME`` / ``device.NAME`` for a field
        of the SensoryNoise / InputDevice, ``model.NAME`` for a parameter of the press model),
        values parsed by the field's type; a ProtocolError names a bad one. Which model
        parameters exist is checked when the FMUs are known (`check_model_parameters`)."""
        nested = {"noise": SensoryNoise, "device": InputDevice}
        top = {f.name: f for f in fields(cls) if f.name not in nested and f.name not in ("omega", "model")}
        tables = {"": top, **{k: {f.name: f for f in fields(c)} for k, c in nested.items()}}
        known = ", ".join(list(top) + [f"{k}.{n}" for k in nested for n in tables[k]] + ["model.<parameter>"])
        kw: dict = {}
        sub: dict[str, dict] = {k: {} for k in nested}
        model = dict((base or cls()).model)
        given: set[str] = set()
        for item in items:
            name, sep, text = item.partition("=")
            if name.strip().startswith("model."):
                pname = name.strip()[len("model."):].strip()
                if f"model.{pname}" in given:
                    raise ProtocolError(f"--set model.{pname} is given twice; give it once")
                given.add(f"model.{pname}")
                try:  # a Boolean parameter as `parameters` shows it: true / false (a bool: only for a Boolean)
                    value = {"true": True, "false": False}.get(text.strip().lower()) if sep else None
                    value = float(text) if value is None else value
                    if not (pname and sep):
                        raise ValueError
                except ValueError:
                    raise ProtocolError(f"--set {item!r}: give model.NAME=NUMBER (or true/false for a Boolean) with a "
                                        f"parameter of the press model ('pyneuromech parameters' lists them)") from None
                if not math.isfinite(value):
                    raise ProtocolError(f"--set {item!r}: a parameter's value must be a finite number")
                model[pname] = value
                kw["model"] = tuple(model.items())
                continue
            if name.strip() in given:
                raise ProtocolError(f"--set {name.strip()} is given twice; give it once")
            given.add(name.strip())
            group, dot, key = name.strip().rpartition(".")
            table = tables.get(group)
            if not sep or table is None or key not in table:
                why = "use --omega for ω" if name.strip() == "omega" else f"known: {known}"
                hint = _setting_hint(name.strip(), group, [n for n in known.split(", ") if "<" not in n])
                raise ProtocolError(f"--set {item!r}: {hint}give NAME=VALUE with a protocol setting ({why})")
            typ = str(table[key].type)
            text = text.strip()
            try:
                if typ == "bool":
                    if text.lower() not in ("true", "false", "1", "0"):
                        raise ValueError
                    value = text.lower() in ("true", "1")
                elif typ == "int":
                    value = int(text)
                elif typ == "float":
                    value = float(text)
                    if not math.isfinite(value):
                        raise ValueError
                else:
                    value = text
            except ValueError:
                kind = {"float": "finite number", "int": "whole number", "bool": "true or false"}.get(typ, f"{typ} value")
                raise ProtocolError(f"--set {item!r}: {key} takes a {kind}") from None
            (sub[group] if group else kw)[key] = value
        st = base or cls()
        for group, values in sub.items():
            if values:
                try:
                    kw[group] = nested[group](**{**asdict(getattr(st, group)), **values})
                except ValueError as exc:
                    raise ProtocolError(f"--set: {exc}") from None
        return st.with_(**kw)

    def with_(self, **kw) -> "Settings":
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d.update(kw)
        return Settings(**d)


#: The groups of the press model's parameter names (`model_parameters`): a setting named after
#: one of them (finger.c_f) is a model parameter given without its model. prefix
_MODEL_GROUPS = ("finger", "agonist", "antagonist", "button")


def _setting_hint(name: str, group: str, settings: list[str]) -> str:
    """'NAME is no protocol setting (did you mean ...?); ' for an unknown setting of --set,
    by `difflib` against the ``settings`` (test_press: test_presses), or model.NAME for a
    parameter of the press model (x_make, finger.c_f); '' for a name known, or none given."""
    import difflib

    from .cosim import BUTTON_PARAMETERS

    if not name or name == "omega" or name in settings:
        return ""
    if name in BUTTON_PARAMETERS or group in _MODEL_GROUPS or "[" in name:
        near = [f"model.{name}"]
    else:
        near = [k for k in settings if k.lower() == name.lower()] or difflib.get_close_matches(
            name, settings, n=3, cutoff=0.6)
    return f"{name} is no protocol setting" + (f" (did you mean {', '.join(near)}?)" if near else "") + "; "


@dataclass
class Attempt:
    """One simulated press and what the model perceived of it."""

    command: Command
    pc_e: float
    start_height: float
    onset: float
    trajectory: Trajectory
    activation_time: float | None
    percept: Percept
    cost: AttemptCost

    @property
    def activated(self) -> bool:
        return self.activation_time is not None

    @property
    def perceptual_error(self) -> float:
        return abs(self.pc_e - self.percept.pc_o) if math.isfinite(self.percept.pc_o) else math.nan


def _kind(button: str) -> str:
    if button not in BUTTONS:
        raise ProtocolError(f"unknown button '{button}'; choose one of {', '.join(BUTTONS)}")
    return button


def _proprio_alone(percept: Percept) -> bool:
    """True if proprioception is the press's only cue (every other p-center missing)."""
    found = [k for k, v in percept.pcs.items() if v is not None and math.isfinite(v)]
    return found == ["proprio"]


class Presser:
    """Owns the FMU instance(s) of one button and simulates attempts with them."""

    def __init__(self, button: str, *, path: str = "fused", button_fmu: str | Path | None = None,
                 settings: Settings | None = None, fmu_dir: Path | None = None,
                 button_parameters: dict[str, float] | None = None, press_fmu: str | Path | None = None):
        """``press_fmu``: a whole press model of the user's own as one FMU (fused path; its
        `button` names the start heights and make/break conventions)."""
        from .paths import ensure_fmus

        self.kind = _kind(button)
        self.settings = settings or Settings()
        d = Path(fmu_dir) if fmu_dir else ensure_fmus()
        if press_fmu is not None:
            if button_fmu is not None or path == "coupled":
                raise ProtocolError("a press FMU is the whole model on the fused path; it cannot be combined with "
                                    "--button-fmu or --path coupled")
            from .contract import check_press

            check_press(press_fmu, self.kind)
        if button_fmu is not None:
            path = "coupled"
        if path not in ("fused", "coupled"):
            raise ProtocolError(f"unknown path '{path}'; use 'fused' or 'coupled'")
        shipped = ([] if press_fmu is not None else [f"{FUSED_FMU[self.kind]}.fmu"] if path == "fused" else
                   ["Finger.fmu", "HillMuscle.fmu"] + ([] if button_fmu else [f"{BUTTON_FMU[self.kind]}.fmu"]))
        try:
            if path == "fused":
                #: the FMU files this press runs (their digests identify a result for --resume)
                self.fmus = [Path(press_fmu) if press_fmu is not None else d / shipped[0]]
                self.sim = FusedPress(self.fmus[0])
                self.h = self.settings.h
                self.extra = {}
            else:
                bfmu = Path(button_fmu) if button_fmu else d / shipped[2]
                self.fmus = [d / "Finger.fmu", d / "HillMuscle.fmu", bfmu]
                self.sim = CoupledPress(*self.fmus, me_step=self.settings.me_step)
                self.h = self.settings.h_coupled
                self.extra = {"record_every": max(1, int(round(self.settings.h / self.settings.h_coupled))),
                              "muscle_every": self.settings.muscle_steps,
                              "interpolate": self.settings.interpolate_inputs}
        except FMUError as exc:
            bad = next((n for n in shipped if str(exc).startswith(n) or f"({n})" in str(exc)
                        or str(d / n) in str(exc)), None)
            if bad is None:
                raise
            raise FMUError(f"{exc}; {bad} is one of the project's own FMUs in {d}: rebuild them with "
                           f"'pyneuromech build-fmus'") from None
        self.path = path
        # parameters set on the button before every press; the shipped FMUs name them
        # "button.<name>" (Modelica paths), a third-party button FMU takes them as given
        self.parameters = dict(button_parameters or {})
        if button_fmu is None:
            self.parameters = {(k if k in ("x_make", "x_break") or k.startswith("button.") else f"button.{k}"): v
                               for k, v in self.parameters.items()}
        model = dict(self.settings.model)
        if model:  # the press model's parameters (--set model.NAME=VALUE), by the composite model's names
            try:
                known = self.sim.model_parameters()
                _check_model(model, known, self.kind, path, button_fmu, press_fmu)
                clash = sorted(set(model) & set(self.parameters))
                if clash:
                    raise ProtocolError(f"--set model.{clash[0]} is also set by the force curve (its table, or "
                                        f"--make/--break); set it in one place")
                _check_consistent(model, known, switch=self.sim.x_b_type == "Boolean",
                                  shipped=button_fmu is None and press_fmu is None)
            except BaseException:
                self.sim.close()
                raise
            self.parameters.update(model)
        switch = self.sim.x_b_type == "Boolean"  # a contact: made while true
        mk = self.sim.x_make if switch else self.parameters.get("x_make", self.sim.x_make)
        bk = self.sim.x_break if switch else self.parameters.get("x_break", self.sim.x_break)
        if mk is None or bk is None or not bk < mk:
            self.sim.close()
            raise ProtocolError(f"the button's make/break thresholds ({mk}, {bk}) need x_break < x_make; "
                                f"set both so that release lies below activation")
        self.x_make = mk
        # the input pipeline this button's presses go through (device.buttons: the ideal one if not named)
        self.device = self.settings.device.for_button(self.kind)
        self.pacemaker = Pacemaker(self.settings.pacemaker_period, self.settings.pacemaker_random_phase)
        n = int(round(self.settings.window / self.settings.dt_neural))
        self.t_neural = np.arange(n) * self.settings.dt_neural

    def press(self, command: Command, pc_e: float, rng: np.random.Generator) -> Attempt:
        st = self.settings
        s0 = draw_start_height(self.kind, rng, mean_hover=st.mean_start_hover, sd_on_cap=st.start_sd_on_cap,
                               sd_hover=st.start_sd_hover)
        exc = excitation(command, self.t_neural, rng, st.sigma_n, self.pacemaker, st.noise_model)
        params = self.parameters
        if self.kind == "midair":  # where the transducer's reference (and so the plane) lies
            ref = st.mean_start_hover if st.midair_plane == "fixed" else s0
            params = {**params, ("s_ref" if self.path == "fused" else "s_finger_start"): ref}
        if st.rest_pose == "nominal":
            nominal = 0.0 if self.kind in sensing.PHYSICAL_KINDS else st.mean_start_hover
            params = {**params, "s_rest_offset": nominal - s0}
        try:
            out = self.sim.run(s0, exc.u_ag, exc.u_an, duration=st.window, dt_neural=st.dt_neural,
                               h=self.h, parameters=params, **self.extra)
        except FMUError as err:
            if not st.model:
                raise
            raise FMUError(f"{err} (with the press model's parameters set by --set: "
                           f"{', '.join(f'model.{k}={v:g}' for k, v in st.model)})") from None
        traj = Trajectory.from_mapping(out)
        t_act = self.device.activation_time(traj, rng)  # the ideal device: detect_activation, no draws
        percept = perceive(traj, t_act, rng, st.noise, variances=st.cue_variances)
        if st.proprio_alone == "window_start" and _proprio_alone(percept):
            percept = replace(percept, pc_o=0.0)
        cost = attempt_cost_from_trajectory(traj, pc_e, percept.pc_o, t_act, button_kind=self.kind,
                                            include_antagonist=command.has_antagonist, omega=st.omega,
                                            f_max=st.f_ref)
        return Attempt(command, pc_e, s0, exc.onset, traj, t_act, percept, cost)

    def close(self) -> None:
        self.sim.close()


#: A device whose noise alone activates a button at rest in more than this share of press
#: windows gets a warning (false activations are a finding a user may want, so not an error).
FALSE_ACTIVATION_WARNING = 0.01


def _warn_false_activations(presser: Presser, say: Callable[[str], None]) -> None:
    """Say so when ``presser``'s input device would activate its button on noise alone."""
    dev = presser.device
    if dev.noise <= 0 or presser.sim.x_b_type == "Boolean":
        return
    risk = dev.false_activation_risk(presser.x_make, presser.settings.window, presser.settings.h)
    if risk > FALSE_ACTIVATION_WARNING:
        say(f"[{presser.kind}] warning: device.noise = {dev.noise:g} (in x_b's units) against a make threshold "
            f"of {presser.x_make:g}: a press window of the button at rest activates on the noise alone "
            f"{risk:.0%} of the time; --set device.buttons=midair (say) puts the device behind those buttons only")


def model_parameters(button: str = "linear", *, path: str = "fused", button_fmu=None,
                     fmu_dir: Path | None = None, press_fmu=None) -> dict[str, ModelParameter]:
    """The press model's parameters that ``Settings.model`` (``--set model.NAME=VALUE``) may
    set for ``button`` on ``path`` (or with the button FMU ``button_fmu``), by name, with
    their values, units and descriptions; read from the FMUs' model descriptions."""
    from .cosim import coupled_parameters, fused_parameters
    from .fmi import describe
    from .paths import ensure_fmus

    kind = _kind(button)
    if path not in ("fused", "coupled"):
        raise ProtocolError(f"unknown path '{path}'; use 'fused' or 'coupled'")
    if press_fmu is not None:
        return fused_parameters(describe(press_fmu))
    d = Path(fmu_dir) if fmu_dir else ensure_fmus()
    if button_fmu is None and path == "fused":
        return fused_parameters(describe(d / f"{FUSED_FMU[kind]}.fmu"))
    bfmu = Path(button_fmu) if button_fmu is not None else d / f"{BUTTON_FMU[kind]}.fmu"
    return coupled_parameters(describe(d / "Finger.fmu"), describe(d / "HillMuscle.fmu"), describe(bfmu))


def _check_model(model: dict, known: dict, kind: str, path: str, button_fmu, press_fmu=None) -> None:
    """ProtocolError for the first name in ``model`` that is not a parameter in ``known``, or
    whose value lies outside the parameter's declared range."""
    import difflib

    for name, value in model.items():
        if name in known:
            if isinstance(value, bool) and known[name].type != "Boolean":
                raise ProtocolError(f"--set model.{name}={str(value).lower()}: true/false is for a Boolean "
                                    f"parameter, and the press model declares {name} {known[name].type_name}; "
                                    f"give a number")
            out = known[name].refuses(value)
            if out:
                raise ProtocolError(f"--set model.{name}={value:g} {out} (the press model declares {name} "
                                    f"{known[name].type_name}); give a value it takes")
            continue
        own = button_fmu if button_fmu is not None else press_fmu
        if own is not None:  # a parameter the FMU declares but the master does not set: say why
            from .cosim import unsettable
            from .fmi import describe

            why = unsettable(describe(own), name)
            if why:
                raise ProtocolError(f"--set model.{name}: {Path(own).name}: {why}")
        where = (f"the button FMU {Path(button_fmu).name} and the separate finger and muscle FMUs have"
                 if button_fmu else f"the press FMU {Path(press_fmu).name} has" if press_fmu
                 else f"the {kind} press model ({path} path) has")
        base = re.sub(r"\[[^\]]*\]$", "", name)
        n = sum(1 for k in known if re.fullmatch(re.escape(base) + r"\[\d+\]", k))
        if n:  # an array: its elements are the parameters
            raise ProtocolError(f"--set model.{name}: {base} is an array of {n} elements; set them one by one, "
                                f"model.{base}[i]=VALUE with i in 1..{n}")
        same = [k for k in known if k.lower() == name.lower()]  # a wrong case first
        near = same or difflib.get_close_matches(name, list(known), n=3, cutoff=0.6)
        hint = f" (did you mean {', '.join(near)}?)" if near else ""
        listing = (f"--button-fmu {button_fmu}" if button_fmu else f"--press-fmu {press_fmu}" if press_fmu
                   else f"--button {kind}" + (" --path coupled" if path == "coupled" else ""))
        raise ProtocolError(f"--set model.{name}: {where} no parameter '{name}'{hint}; "
                            f"'pyneuromech parameters {listing}' lists them")


def check_model_parameters(button: str, settings: Settings | None, *, path: str = "fused", button_fmu=None,
                           press_fmu=None) -> None:
    """Before a batch trains: every ``settings.model`` name exists for this case, its value is
    one the parameter takes, and the make/break thresholds and FD table stay consistent
    (ProtocolError naming the case)."""
    model = dict((settings or Settings()).model)
    if model:
        path = "coupled" if button_fmu is not None else path
        known = model_parameters(button, path=path, button_fmu=button_fmu, press_fmu=press_fmu)
        _check_model(model, known, button, path, button_fmu, press_fmu)
        fmu = button_fmu if button_fmu is not None else press_fmu
        label = Path(fmu).stem if fmu is not None else button
        if button_fmu is not None:
            from .contract import x_b_type
            from .fmi import describe

            switch = x_b_type(describe(button_fmu)) == "Boolean"
        else:
            switch = False
        _check_consistent(model, known, f"{label}: ", switch=switch, shipped=fmu is None)


def _check_consistent(model: dict, known: dict, who: str = "", switch: bool = False,
                      shipped: bool = False) -> None:
    """ProtocolError if the model parameters leave x_break >= x_make, or an FD table
    (button.x_tab / f_press / f_release) not strictly increasing from 0 or with its release
    branch above its press branch (the table button's declared rules). ``switch``: the button's
    x_b is a Boolean contact, so x_make / x_break are no thresholds (only its model's own).
    ``shipped``: the project's own press model, whose x_b (travel, contact area) is 0 at rest
    and never negative, so x_make must be above 0 and x_break at least 0."""
    value = lambda k: model.get(k, known[k].value if k in known else None)  # noqa: E731
    mk, bk = value("x_make"), value("x_break")
    if shipped and not switch and "x_make" in model and mk is not None and not mk > 0:
        raise ProtocolError(f"{who}--set model.x_make = {mk:g}: x_b is 0 at rest (travel, or contact area), so "
                            f"the button would be active before any press; give a make point above 0")
    if shipped and not switch and "x_break" in model and bk is not None and bk < 0:
        raise ProtocolError(f"{who}--set model.x_break = {bk:g}: x_b is never below 0 (travel, or contact "
                            f"area), so the button would never release; give a break point of 0 or more")
    if (not switch and ("x_make" in model or "x_break" in model) and mk is not None and bk is not None
            and not bk < mk):
        raise ProtocolError(f"{who}--set model.x_make / x_break: the make/break thresholds ({mk:g}, {bk:g}) need "
                            f"x_break < x_make; set both so that release lies below activation")
    bottom = value("button.x_bottom")  # a table button's travel to its bottom stop
    if not switch and "x_make" in model and mk is not None and bottom is not None and mk > bottom:
        raise ProtocolError(f"{who}--set model.x_make = {mk * 1e3:g} mm lies beyond the switch's travel "
                            f"(button.x_bottom = {bottom * 1e3:g} mm): it could never activate; give a make point "
                            f"within the travel (in m)")
    if not any(re.fullmatch(r"button\.(x_tab|f_press|f_release)\[\d+\]", k) for k in model):
        return
    n = sum(1 for k in known if re.fullmatch(r"button\.x_tab\[\d+\]", k))
    x, fp, fr = (np.array([value(f"button.{a}[{i}]") for i in range(1, n + 1)], dtype=float)
                 for a in ("x_tab", "f_press", "f_release"))
    if n and not (x[0] == 0.0 and np.all(np.diff(x) > 0)):
        raise ProtocolError(f"{who}--set model.button.x_tab[...]: the FD table's travel points must increase "
                            f"strictly from 0 (now {', '.join(f'{v:g}' for v in x[:6])}{', ...' if n > 6 else ''})")
    if n and np.any(fr > fp):
        i = int(np.argmax(fr > fp)) + 1
        raise ProtocolError(f"{who}--set model.button.f_release[{i}] = {fr[i - 1]:g} N lies above f_press[{i}] = "
                            f"{fp[i - 1]:g} N; the release branch of an FD table runs at or below the press branch")


def _settings_json(st: Settings) -> dict:
    """`asdict(st)` with the model parameters as a {name: value} mapping."""
    d = asdict(st)
    d["model"] = dict(st.model)
    return d


def _check_seed(seed) -> None:
    if not isinstance(seed, (int, np.integer)) or not 0 <= seed <= MAX_SEED:
        raise ProtocolError(f"the seed must be a whole number in 0..{MAX_SEED} (got {seed!r})")


def _command(names, x) -> tuple[Command, float]:
    """(θ, pc_e) from a learner point named by `optimizer.command_space`."""
    v = dict(zip(names, map(float, x)))
    an = (v.get("mu_an"), v.get("tau_an"), v.get("sigma_an"))
    cmd = Command(v["mu"], v["tau"], v["sigma"], *an)
    pc_e = v["mu"] + v["pc_lag"] if "pc_lag" in v else v["pc_e"]
    return cmd, pc_e


def _retest(learner, presser, st: Settings, seed: int, intr: dict, kind: str,
            say: Callable[[str], None]) -> tuple[list[float], float, list[dict]]:
    """The "retest" rule (Settings.best): the learner's `candidates` of lowest GP mean, each
    pressed ``st.retest_presses`` times on common noise (press i of every candidate draws
    ``default_rng([seed, RETEST_STREAM, i])``, so they differ by their commands, not their
    luck); returns (point, its retest score, what each scored). Not in the paper, whose
    "best-known model is chosen" from the trials alone: the lowest of 60 noisy estimates is
    optimistic (the winner's curse), and a second look at the few best is cheap (DESIGN.md §7).
    An interrupt stops the retest; the best of the candidates retested so far is chosen."""
    cands = learner.candidates(st.retest_candidates)
    say(f"[{kind}] retesting the {len(cands)} best candidates on {st.retest_presses} presses each")
    rows: list[dict] = []
    for x, gp_mean in cands:
        cmd, pc_e = _command(learner.names, x)
        atts = []
        for i in range(st.retest_presses):
            atts.append(presser.press(cmd, pc_e, np.random.default_rng([seed, RETEST_STREAM, i])))
            if intr["hit"]:
                break
        if intr["hit"] and len(atts) < st.retest_presses:
            break  # a candidate retested in part is not compared with the others
        rows.append({"x": [float(v) for v in x], "gp_mean": gp_mean,
                     "score": trial_score([a.cost for a in atts]),
                     "success": float(np.mean([a.activated for a in atts]))})
        say(f"[{kind}] candidate {len(rows)}/{len(cands)}: GP mean {gp_mean:.4f}, "
            f"retest score {rows[-1]['score']:.4f}")
        if intr["hit"]:
            break
    if not rows:  # interrupted during the first candidate: the GP's choice
        return list(cands[0][0]), cands[0][1], rows
    i = int(np.argmin([r["score"] for r in rows]))
    return list(rows[i]["x"]), rows[i]["score"], rows


def _hindsight(names, x, cmd: Command, atts: list[Attempt]) -> list[tuple[list[float], float]]:
    """The trial's θ at the pc_e its observed p-centers favour, and the score it would have had.

    The learner knows each attempt's pc_o, so Eq. 3 can be evaluated at any other pc_e without
    a press; E_A, E_C and F_M do not depend on pc_e. The median of the pc_o minimises the mean
    |pc_e − pc_o| over the trial. Nothing when no attempt had a p-center."""
    pcs = np.array([a.percept.pc_o for a in atts], dtype=float)
    if not np.isfinite(pcs).any():
        return []
    lagged = "pc_lag" in names
    i = names.index("pc_lag" if lagged else "pc_e")
    lo, hi = neural.PC_LAG_BOUNDS if lagged else neural.PC_E_BOUNDS
    best = float(np.median(pcs[np.isfinite(pcs)]))
    v = float(np.clip(best - cmd.mu if lagged else best, lo, hi))
    pc_e = cmd.mu + v if lagged else v
    score = float(np.mean([a.cost.total - a.cost.e_p + (abs(pc_e - a.percept.pc_o) if math.isfinite(a.percept.pc_o)
                                                        else a.cost.e_p) for a in atts]))
    return [([*x[:i], v, *x[i + 1:]], score)]


def pc_e_problem(pc_e, settings: Settings | None = None) -> str:
    """Why an expected p-center ``pc_e`` (s from the command) will not do: outside the press
    window of ``settings``; '' if it will (or is None: the default)."""
    window = (settings or Settings()).window
    if pc_e is None or (isinstance(pc_e, (int, float)) and 0.0 <= pc_e <= window):
        return ""
    return f"--pc-e {pc_e!r}: the expected p-center is a time in the press window, 0..{window:g} s from the command"


def _is_real(v) -> bool:
    """A real number as the API takes one: int, float or numpy's, not a bool."""
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def check_trials(trials, caller: str) -> None:
    """ProtocolError (ProtocolTypeError for another type) naming ``trials`` of ``caller`` unless
    it is a whole number in 1..MAX_TRIALS."""
    if not isinstance(trials, (int, np.integer)) or isinstance(trials, (bool, np.bool_)):
        raise ProtocolTypeError(f"{caller}(trials={trials!r}): trials must be a whole number (an int) in "
                                f"1..{MAX_TRIALS:,}, not a {type(trials).__name__}")
    if not 1 <= trials <= MAX_TRIALS:
        raise ProtocolError(f"{caller}(trials={trials!r}): trials must lie in 1..{MAX_TRIALS:,}: the learner's cost "
                            f"grows with the cube of its trials")


def _check_api(caller: str, *, path="fused", settings=None, button_parameters=None, progress=None) -> None:
    """ProtocolTypeError naming the Python argument of ``caller`` (`train`, `simulate_press`)
    that has the wrong type, before anything is made (the command line's arguments arrive typed)."""
    if not isinstance(path, str):
        raise ProtocolTypeError(f"{caller}(path={path!r}): path is 'fused' or 'coupled' (a str)")
    if settings is not None and not isinstance(settings, Settings):
        raise ProtocolTypeError(f"{caller}(settings=...): settings must be a protocol.Settings or None (got "
                                f"{type(settings).__name__}); Settings.from_assignments(['NAME=VALUE']) makes one")
    if button_parameters is not None:
        if not isinstance(button_parameters, Mapping):
            raise ProtocolTypeError(f"{caller}(button_parameters=...): a mapping of parameter name to number, or "
                                    f"None (got {type(button_parameters).__name__})")
        bad = next(((k, v) for k, v in button_parameters.items() if not (isinstance(k, str) and _is_real(v))), None)
        if bad is not None:
            raise ProtocolTypeError(f"{caller}(button_parameters=...): entry {bad[0]!r}: {bad[1]!r} is not a "
                                    f"parameter name with a number")
    if progress is not None and not callable(progress):
        raise ProtocolTypeError(f"{caller}(progress={progress!r}): progress is told each line (print, a "
                                f"function) or None for none")


def _check_out(out) -> None:
    """ProtocolError (or ProtocolTypeError) naming ``out`` of `train` unless a folder can be
    written there (`paths.folder_problem`, as the command line's --out is checked)."""
    import os

    from .paths import folder_problem

    if not isinstance(out, (str, os.PathLike)):
        raise ProtocolTypeError(f"train(out={out!r}): out is the folder to write to (a str or Path), or None")
    text = os.fspath(out)
    if not isinstance(text, str) or not text.strip():
        raise ProtocolError(f"train(out={out!r}): an empty folder name; give a folder to write to (e.g. runs/mine)")
    why = folder_problem(text)
    if why:
        raise ProtocolError(f"train(out={text!r}): it {why}")


def simulate_press(button: str, command=None, pc_e: float | None = None, seed: int = 1,
                   *, path: str = "fused", button_fmu=None, settings: Settings | None = None,
                   button_parameters: dict[str, float] | None = None, press_fmu=None,
                   warn: Callable[[str], None] | None = None) -> Attempt:
    """One press of ``button`` with command θ = (μ, τ, σ) (paper Eq. 1); default: a
    moderate command of DEFAULT_COMMANDS. ``seed``: the start height's and the noise's (1, as
    `pyneuromech press` and `train` take by default). ``press_fmu``: a press model of the user's
    own (one FMU, fused path), pressed with ``button``'s start heights. ``warn``: told, as
    `train` says it, of an input device whose noise alone would activate the button."""
    _check_api("simulate_press", path=path, settings=settings, button_parameters=button_parameters, progress=warn)
    _check_seed(seed)
    if command is None:
        command = DEFAULT_COMMANDS.get(button, DEFAULT_COMMAND)
    try:
        cmd = command if isinstance(command, Command) else Command(*map(float, command))
    except (TypeError, ValueError) as exc:
        raise ProtocolError(f"bad command {command!r}: {exc}; give (mu s, tau 0..1, sigma s)") from None
    if not cmd.in_bounds():
        raise ProtocolError(f"command {tuple(command)} is outside the bounds {neural.COMMAND_BOUNDS}")
    why = pc_e_problem(pc_e, settings)
    if why:
        raise ProtocolError(why)
    presser = Presser(button, path=path, button_fmu=button_fmu, settings=settings,
                      button_parameters=button_parameters, press_fmu=press_fmu)
    try:
        if warn is not None:
            _warn_false_activations(presser, warn)
        return presser.press(cmd, cmd.mu + 0.1 if pc_e is None else pc_e, np.random.default_rng(seed))
    finally:
        presser.close()


# -- metrics ------------------------------------------------------------------------------

def press_peaks(traj: Trajectory) -> tuple[float, float, float, bool]:
    """One press's peak agonist active force (N, Table 2's "peak muscle force"), peak
    downward finger velocity (m/s) and peak contact force (N), and whether it made contact:
    what `metrics` averages over the test presses."""
    return (float(np.max(traj.muscle_force)), float(np.max(-traj.v_finger)), float(np.max(traj.f_contact)),
            bool(np.max(traj.delta) > 0))


def metrics(attempts: list[Attempt]) -> dict:
    """Table 2's measures over test presses (perceptual error over presses with a p-center)."""
    err = np.array([a.perceptual_error for a in attempts])
    err = err[np.isfinite(err)]
    act = np.array([a.activation_time for a in attempts if a.activated])
    peak, vpeak, fpeak, touched = (np.array(c, dtype=float) for c in zip(*(press_peaks(a.trajectory)
                                                                            for a in attempts)))
    contact = np.mean(touched)
    sd = lambda v: float(np.std(v, ddof=1)) if v.size > 1 else math.nan  # noqa: E731
    return {
        "perceptual_error_ms": float(np.mean(err) * 1e3) if err.size else math.nan,
        "perceptual_error_sd_ms": sd(err) * 1e3,
        "activation_time_sd_ms": sd(act) * 1e3,
        "activation_success": float(len(act) / len(attempts)),
        "peak_muscle_force_n": float(np.mean(peak)),
        "peak_velocity_m_s": float(np.mean(vpeak)),
        "peak_contact_force_n": float(np.mean(fpeak)),
        "contact_rate": float(contact),
        "presses": len(attempts),
        "presses_with_p_center": int(err.size),
        "mean_activation_time_ms": float(np.mean(act) * 1e3) if act.size else math.nan,
    }


# -- training -----------------------------------------------------------------------------

@contextmanager
def _interrupt_as_flag(on_hit: Callable[[], None] | None = None):
    """Turn SIGINT into a flag checked between trials, so a trial is never half-recorded;
    `on_hit()` is called at the first one (e.g. to tell worker processes)."""
    state = {"hit": False}

    def handler(signum, frame):  # noqa: ARG001
        if state["hit"]:
            raise KeyboardInterrupt
        state["hit"] = True
        if on_hit is not None:
            on_hit()

    try:
        old = signal.signal(signal.SIGINT, handler)
    except ValueError:  # not in the main thread
        old = None
    try:
        yield state
    finally:
        if old is not None:
            signal.signal(signal.SIGINT, old)


def jsonable(data):
    """``data`` as standard JSON values: numpy scalars and arrays as numbers and lists, and a
    value that is not a finite number (a missing cue's p-center, the SD of fewer than two
    activations) as null, which every JSON reader takes (a bare NaN is not JSON: jq, R's
    jsonlite and JavaScript refuse it). `nan_for_null` reads a result back."""
    if isinstance(data, dict):
        return {k: jsonable(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [jsonable(v) for v in data]
    if isinstance(data, np.ndarray):
        return jsonable(data.tolist())
    if isinstance(data, (np.floating, np.integer, np.bool_)):
        data = data.item()
    if isinstance(data, float) and not math.isfinite(data):
        return None
    return data


def to_json(data, **kw) -> str:
    """The JSON text pyneuromech writes (`jsonable`: null for a non-finite number)."""
    return json.dumps(jsonable(data), allow_nan=False, **kw)


def _write_json(path: Path, data) -> None:
    """``path`` written whole or not at all (through path.tmp); a failure (a full disk) leaves
    the file as it was, no .tmp behind, and names the file."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    try:
        tmp.write_text(to_json(data, indent=2))
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        if exc.filename is None:  # a write or close failed: say which file
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from None
        raise
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def nan_for_null(result: dict) -> dict:
    """A result.json as `train` returns it: the null that `jsonable` wrote for a non-finite
    measure, p-center or integrated p-center back as NaN (in place; returns ``result``)."""
    for m in (*COMPARE_METRICS, "mean_activation_time_ms", "estimated_score"):
        if m in result and result[m] is None:
            result[m] = math.nan
    if isinstance(result.get("p_centers"), list):
        result["p_centers"] = [{k: math.nan if v is None else v for k, v in pc.items()}
                               if isinstance(pc, dict) else pc for pc in result["p_centers"]]
    if isinstance(result.get("pc_o"), list):
        result["pc_o"] = [math.nan if v is None else v for v in result["pc_o"]]
    return result


def _preflight(button_fmu, say: Callable[[str], None], kind: str, settings: Settings | None = None,
               parameters: Mapping[str, float] | None = None) -> None:
    """One exercise press of a third-party button FMU before it is trained
    (`contract.exercise_button`, a Model Exchange FMU at the settings' me_step): a problem that
    makes every result meaningless stops here in one line; no make or no release (a button
    heavier or slower than the exercise) is a warning line and training goes on. The press
    has the parameters the training sets (``parameters``, by default the settings' model
    parameters: a design's or --set model.NAME's), so a make point the FMU's default would
    reach but the given one does not is warned of too."""
    from .contract import COARSE_STEP, exercise_button

    st = settings or Settings()
    name = Path(button_fmu).name
    given = dict(st.model if parameters is None else parameters)
    check = exercise_button(button_fmu, me_step=st.me_step, interpolate=st.interpolate_inputs,
                            parameters=given or None)
    if given:  # say which parameters the exercise pressed with: they, not the FMU's defaults, may be why
        shown = [f"{k}={v:g}" for k, v in list(given.items())[:3]]
        with_ = f" (pressed with {', '.join(shown)}{', ...' if len(given) > 3 else ''} as set for the training)"
        check = replace(check, problems=[p + with_ for p in check.problems],
                        blocking=[p + with_ for p in check.blocking])
    if check.blocking:
        more = f" (and {len(check.problems) - 1} more)" if len(check.problems) > 1 else ""
        first = check.blocking[0]
        named = name in first.split(": ", 1)[0]  # an FMUError that names the file already
        raise ProtocolError(f"{'' if named else name + ': '}{first}{more}; 'pyneuromech check-button {button_fmu}' "
                            f"lists every problem")
    for p in check.problems:
        say(f"[{kind}] warning: {name}: {p}")
    if st.h_coupled < COARSE_STEP and check.coarse_step_ok:
        say(f"[{kind}] note: {name}: {check.step_advice()}")


def _digest(path: Path) -> str:
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()[:16]


#: Modules that only draw (figures, animations): a result does not depend on them, so a
#: change to a figure keeps finished results for --resume, which then draws them anew.
DRAWING_MODULES = ("animation.py", "plots.py")


def _code_digest(package: Path | None = None) -> str:
    """A hash of the orchestrator's modules (``package``/*.py but `DRAWING_MODULES`): a result
    made by other code is not resumed."""
    import hashlib

    h = hashlib.sha256()
    for p in sorted((package or Path(__file__).resolve().parent).glob("*.py")):
        if p.name in DRAWING_MODULES:
            continue
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


#: Settings a press path never reads (the fused FMU steps at ``h`` alone), left out of a
#: result's inputs so that changing them does not make --resume train that path again.
PATH_UNUSED_SETTINGS = {"fused": ("h_coupled", "muscle_steps", "me_step", "interpolate_inputs")}


def _inputs(presser: "Presser", kind: str, seed: int, antagonist: bool, st: Settings,
            button_parameters, credit) -> dict:
    """Everything a training's result depends on besides its budget, as JSON: what
    ``train(resume=True)`` compares with the result.json / history.json it finds."""
    settings = _settings_json(st)
    for name in PATH_UNUSED_SETTINGS.get(presser.path, ()):  # a setting the path never reads changes nothing
        settings.pop(name)
    return {"button": kind, "path": presser.path, "seed": int(seed),  # ω: settings.omega
            "antagonist": bool(antagonist), "settings": settings,
            "button_parameters": {k: float(v) for k, v in sorted((button_parameters or {}).items())},
            "credit": credit, "fmus": {p.name: _digest(p) for p in presser.fmus}, "code": _code_digest()}


def _canonical(d) -> str:
    return to_json(d, sort_keys=True)


#: Settings that change only the test of the learned command, not the training trials: a
#: history made with other values is still told again on --resume (then tested anew).
TEST_ONLY_SETTINGS = ("test_presses", "best", "retest_candidates", "retest_presses")


def _json_object(f: Path) -> dict:
    """The JSON object in file ``f`` (OSError, or ValueError if it is not one)."""
    try:
        data = json.loads(f.read_text())
    except RecursionError:  # nested deeper than the reader's stack: no file train writes
        raise ValueError("its JSON is nested too deeply") from None
    if not isinstance(data, dict):
        raise ValueError("not a JSON object")
    return data


def _set_aside(outdir: Path, names: Sequence[str], dest: Path | None = None) -> Path | None:
    """Move the files ``names`` of ``outdir`` (those that exist) into ``dest``, by default a new
    folder outdir/superseded-N (N the first free number), so that a run replacing them loses
    nothing; the folder, or None if there was nothing to move."""
    present = [n for n in names if (outdir / n).exists()]
    if not present:
        return dest
    if dest is None:
        n = 1
        while (outdir / f"superseded-{n}").exists():
            n += 1
        dest = outdir / f"superseded-{n}"
        dest.mkdir()
    for name in present:
        (outdir / name).replace(dest / name)
    return dest


#: what a run's result is made of (a finished result.json needs its test presses)
_RESULT_FILES = ("result.json", "test_trajectories.npz")


def _run_outputs(outdir: Path) -> list[str]:
    """The files of ``outdir`` that a run writes or draws from its result (result.json and
    its test presses, history.json, test_presses.csv, a force curve's CREDIT.txt, the figures
    and animations, and `animate`'s test_press_KKK.gif/.png/.csv): what goes aside with a
    result that is replaced."""
    names = {*_RESULT_FILES, "history.json", TEST_PRESSES_CSV, "CREDIT.txt", *FIGURES, *ANIMATIONS}
    names.update(p.name for p in outdir.glob("test_press_*") if p.suffix in (".gif", ".png", ".csv") and p.is_file())
    return sorted(n for n in names if (outdir / n).is_file())


def _supersede_earlier_run(outdir: Path, kind: str, say: Callable[[str], None]) -> None:
    """A fresh run into a folder that holds an earlier one: the earlier run's files go into
    outdir/superseded-N, with a line, so that none of its results is lost and none of its
    figures (an animation a run without animations would not redraw) passes for the new run's."""
    names = _run_outputs(outdir)
    if not any(n in names for n in ("result.json", "history.json")):
        return
    dest = _set_aside(outdir, names)
    say(f"[{kind}] {outdir} held an earlier run: moved to {dest} (--resume would go on from it instead)")


def _resumable(outdir: Path, inputs: dict, trials: int, kind: str,
               say: Callable[[str], None]) -> tuple[dict | None, list[dict]]:
    """(a finished result with these inputs and budget, None) or (None, the trials of a
    history.json with these inputs, to tell the learner again); a file made with other inputs
    or unreadable is named in a line and not used, and moved into outdir/superseded-N with
    what belongs to it (`_set_aside`), so that the run replacing it loses nothing."""
    moved: list[Path | None] = [None]  # one superseded-N folder for whatever this call sets aside

    def _replaced(name: str) -> list[str]:
        """A result goes aside with everything drawn from it; a history alone by itself."""
        return [n for n in _run_outputs(outdir) if n != "history.json"] if name == "result.json" else [name]

    def aside(names) -> str:
        moved[0] = _set_aside(outdir, names, moved[0])
        return f"kept in {moved[0]}" if moved[0] else "not used"

    def load(name):
        f = outdir / name
        if not f.is_file():
            return None
        try:
            return _json_object(f)
        except (OSError, ValueError) as exc:
            say(f"[{kind}] resume: {f} cannot be read ({exc}); "
                + aside(_replaced(name)))
            return None

    def differs(data, name, ignore=()) -> bool:
        """True (with a line) if ``data`` was made with other inputs than ``inputs``, leaving
        out the settings named in ``ignore``."""
        theirs, mine = data.get("inputs"), inputs
        if ignore and isinstance(theirs, dict) and isinstance(theirs.get("settings"), dict):
            theirs = {**theirs, "settings": {k: v for k, v in theirs["settings"].items() if k not in ignore}}
            mine = {**inputs, "settings": {k: v for k, v in inputs["settings"].items() if k not in ignore}}
        if _canonical(theirs) == _canonical(mine):
            return False
        theirs = theirs if isinstance(theirs, dict) else {}
        keys = []
        for k in sorted(set(mine) | set(theirs)):
            a, b = mine.get(k), theirs.get(k)
            if _canonical(a) == _canonical(b):
                continue
            if isinstance(a, dict) and isinstance(b, dict):  # name the part that differs: settings.omega
                keys += [f"{k}.{j}" for j in sorted(set(a) | set(b)) if _canonical(a.get(j)) != _canonical(b.get(j))]
            else:
                keys.append(k)
        say(f"[{kind}] resume: {outdir / name} was made with other inputs ({', '.join(keys)}); not used, "
            + aside(_replaced(name)))
        return True

    if not (outdir / "result.json").exists() and not (outdir / "history.json").exists():
        say(f"[{kind}] resume: {outdir} holds no run to resume; training from trial 1")
        return None, []
    result = load("result.json")
    if result is not None:
        nan_for_null(result)
    if result is not None and not differs(result, "result.json"):
        bad = _result_problem(result, kind)
        if bad:
            say(f"[{kind}] resume: {outdir / 'result.json'} {bad}; not used, " + aside(_replaced("result.json")))
        elif (result["interrupted"] is False and result["trials_requested"] == trials
                and result["trials"] == trials):
            npz = outdir / "test_trajectories.npz"
            try:
                tests = _load_tests(outdir)
                if not _tests_match(tests, result):
                    raise ValueError(f"its {len(tests)} presses are not the ones result.json measured")
            except Exception as exc:  # noqa: BLE001 - any damage (truncated zip, arrays missing ...)
                say(f"[{kind}] resume: {npz} cannot be used ({' '.join(str(exc).split()) or type(exc).__name__}); "
                    f"testing again")
            else:
                say(f"[{kind}] resumed: {outdir / 'result.json'} is a finished run with these inputs; "
                    f"not trained again")
                result["_tests"] = tests
                return result, []
    history = load("history.json")
    # the trials do not depend on how the best command is chosen and tested
    if history is None or differs(history, "history.json", ignore=TEST_ONLY_SETTINGS):
        return None, []
    trials_done = history.get("trials")

    def trial_ok(h) -> bool:
        def point(x):
            return isinstance(x, list) and x and all(_is_number(v) and math.isfinite(v) for v in x)
        hx = h.get("hindsight_x") if isinstance(h, dict) else None
        return (isinstance(h, dict) and point(h.get("x")) and _is_number(h.get("score"))
                and math.isfinite(h["score"]) and (hx is None or (
                    point(hx) and len(hx) == len(h["x"]) and _is_number(h.get("hindsight_score"))
                    and math.isfinite(h["hindsight_score"]))))

    if not isinstance(trials_done, list):
        say(f"[{kind}] resume: {outdir / 'history.json'} does not hold a list of trials (x, score) as train "
            f"writes it; not used, " + aside(("history.json",)))
        return None, []
    good = next((i for i, h in enumerate(trials_done) if not trial_ok(h)), len(trials_done))
    if good < len(trials_done):  # the trials before a damaged one are still the run's
        say(f"[{kind}] resume: trial {good + 1} of {outdir / 'history.json'} is not a trial (x, score) as train "
            f"writes it; the {good} before it are told again, the file " + aside(("history.json",)))
    return None, trials_done[:min(good, trials)]


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _result_problem(r: dict, kind: str) -> str | None:
    """What keeps a result.json from being returned as a finished run, or None (the fields
    the tables, figures and the command line read, with the types train writes)."""
    for m in COMPARE_METRICS:
        v = r.get(m)
        if not (_is_number(v) and not math.isinf(v)):
            return f"has no measure '{m}' as train writes it"
    if r.get("button") != kind:
        return f"is a result of the {r.get('button')!r} button"
    cmd = r.get("command")
    if not (isinstance(cmd, dict) and "pc_e" in cmd and all(_is_number(v) for v in cmd.values())):
        return "has no learned command"
    for key, typ in (("interrupted", bool), ("tests_interrupted", bool), ("trials", int),
                     ("trials_requested", int), ("presses", int), ("history", list), ("p_centers", list),
                     ("pc_o", list), ("settings", dict)):
        if not isinstance(r.get(key), typ) or (typ is int and isinstance(r.get(key), bool)):
            return f"has no '{key}' as train writes it"
    if not (len(r["p_centers"]) == len(r["pc_o"]) == r["presses"] and len(r["history"]) == r["trials"]):
        return "does not hold as many test presses or trials as it says"
    number = lambda v: _is_number(v) or (isinstance(v, float) and math.isnan(v))  # noqa: E731 - NaN: a null read back
    if not all(isinstance(pc, dict) and all(number(v) for v in pc.values()) for pc in r["p_centers"]):
        return "has p-centers that are not numbers"
    if not all(number(v) for v in r["pc_o"]):
        return "has integrated p-centers that are not numbers"
    if not all(isinstance(h, dict) and _is_number(h.get("score"))
               and (h.get("hindsight_score") is None or _is_number(h["hindsight_score"])) for h in r["history"]):
        return "has a learning history that is not trials with scores"
    if r.get("credit") is not None and not isinstance(r["credit"], str):
        return "has a credit that is not text"
    return None


def _tests_match(tests: list, result: dict) -> bool:
    """The loaded test presses are the ones result.json measured: as many, and their peak
    muscle force (`metrics`) recomputed from the trajectories equals the recorded one bit for bit."""
    if len(tests) != result["presses"]:
        return False
    peak = np.array([press_peaks(t.trajectory)[0] for t in tests])
    return float(np.mean(peak)) == result["peak_muscle_force_n"]


@dataclass(frozen=True)
class _TestPress:
    """A test press loaded from test_trajectories.npz (a resumed run): its trajectory, its
    activation time and its gated onset (None where it did not activate, or in a run written
    before onsets were recorded)."""

    trajectory: Trajectory
    activation_time: float | None = None
    onset: float | None = None
    start_height: float | None = None  # None in a run written before start heights were recorded


def _load_tests(outdir: Path) -> list[_TestPress]:
    with np.load(outdir / "test_trajectories.npz") as z:
        arrays = {k: z[k] for k in z.files}
    make, brk = float(arrays.pop("x_make")), float(arrays.pop("x_break"))
    n = len(arrays["t"])
    act = np.asarray(arrays.pop("activation_time", np.full(n, np.nan)), dtype=float)
    onset = arrays.pop("onset", None)
    start = arrays.pop("start_height", None)
    if act.shape != (n,) or any(a is not None and np.shape(a) != (n,) for a in (onset, start)):
        raise ValueError("its activation times, onsets or start heights are not one per press")
    for name, v in arrays.items():  # a trajectory is finite wherever it was recorded
        bad = ~np.isfinite(np.asarray(v, dtype=float))
        if bad.any():
            raise ValueError(f"non-finite values in '{name}' of test press {int(np.argmax(bad.any(axis=-1))) + 1}")

    def number(v) -> float | None:
        return None if v is None or math.isnan(v) else float(v)

    return [_TestPress(Trajectory(**{k: v[i] for k, v in arrays.items()}, x_make=make, x_break=brk),
                       number(act[i]), None if onset is None else number(onset[i]),
                       None if start is None else number(start[i])) for i in range(n)]


@dataclass(frozen=True)
class RecordedPress:
    """Test press k (1-based) of a finished run, as `recorded_press` reads it back."""

    k: int
    button: str
    label: str  # `design_label`: the button, or the FMU the run pressed
    trajectory: Trajectory
    activation_time: float | None
    onset: float | None  # the gated onset (None in a run written before it was recorded)
    p_centers: dict
    pc_o: float
    pc_e: float
    presses: int
    events: object  # animation.Events of the press

    @property
    def perceptual_error(self) -> float:
        return abs(self.pc_e - self.pc_o) if math.isfinite(self.pc_o) else math.nan


def recorded_press(outdir: str | Path, k: int | None = 1, failed: bool = False) -> RecordedPress:
    """Test press ``k`` (1-based) of the finished run in ``outdir`` (`train`'s folder, or one
    design's folder of `table2`, `compare` or `sweep`), or with ``failed`` the first that did
    not activate, from its result.json and test_trajectories.npz (checked to be the presses
    result.json measured). Raises `ProtocolError` with one line naming what is wrong."""
    outdir = Path(outdir)
    f = outdir / "result.json"
    if not f.is_file():
        inside = sorted(d.name for d in outdir.iterdir() if (d / "result.json").is_file()) if outdir.is_dir() else []
        hint = (f": it holds the runs {', '.join(inside)}; give one of them, e.g. {outdir / inside[0]}" if inside
                else ": give the folder a train run wrote (its --out)")
        raise ProtocolError(f"{outdir} holds no result.json{hint}")
    try:
        result = _json_object(f)
    except (OSError, ValueError) as exc:
        raise ProtocolError(f"{f} cannot be read ({' '.join(str(exc).split())}); run the training again") from None
    nan_for_null(result)
    bad = (_result_problem(result, result.get("button")) if result.get("button") in BUTTONS
           else f"names no button kind of this project ({result.get('button')!r}; {', '.join(BUTTONS)})")
    if bad:
        raise ProtocolError(f"{f} {bad}; run the training again")
    try:
        tests = _load_tests(outdir)
        if not _tests_match(tests, result):
            raise ValueError(f"its {len(tests)} presses are not the ones result.json measured")
    except Exception as exc:  # noqa: BLE001 - any damage (missing, truncated zip, arrays missing ...)
        raise ProtocolError(f"{outdir / 'test_trajectories.npz'} cannot be used "
                            f"({' '.join(str(exc).split()) or type(exc).__name__}); run the training again") from None
    n = len(tests)
    if failed:
        missed = [i for i, t in enumerate(tests) if t.activation_time is None]
        if not missed:
            raise ProtocolError(f"every one of the {n} test presses in {outdir} activated; pick one with --press K")
        k = missed[0] + 1
    if not 1 <= k <= n:
        raise ProtocolError(f"--press {k}: {outdir} holds test presses 1..{n}")
    i = k - 1
    return RecordedPress(k=k, button=result["button"], label=design_label(result), trajectory=tests[i].trajectory,
                         activation_time=tests[i].activation_time, onset=tests[i].onset,
                         p_centers=result["p_centers"][i], pc_o=float(result["pc_o"][i]),
                         pc_e=float(result["command"]["pc_e"]), presses=n, events=_events(tests, result, i))


def train(button: str, trials: int = DEFAULT_TRIALS, omega: float = OMEGA, seed: int = 1,
          out: str | Path | None = None, *, antagonist: bool = False, path: str = "fused",
          button_fmu=None, settings: Settings | None = None, figures: bool = True, animations: bool = True,
          button_parameters: dict[str, float] | None = None, credit: str | None = None,
          press_fmu=None, resume: bool = False, progress: Callable[[str], None] | None = print,
          switch_points: dict | None = None) -> dict:
    """Learn a command for ``button`` and test it (paper "Training and testing"); with
    ``press_fmu``, on a press model of the user's own (one FMU) with ``button``'s conventions.

    Returns (and writes to ``out/result.json``) Table 2's measures plus the learned command,
    trials, seed, the learning history and the test presses' p-centers. An interrupt (Ctrl-C)
    stops after the current trial; the trials done so far are kept and the best of them tested.

    ``resume``: what ``out`` holds from a run with the same inputs (`_inputs`: button, path,
    ω, seed, settings, model and FD-table parameters, the digests of the FMU files and of the
    orchestrator's code) is used instead of simulated again: a finished result.json of the
    same budget is returned as it is; otherwise the trials of history.json are told to the
    learner again without a press (each proposal must equal the recorded one) and training
    goes on from there, so the result equals an uninterrupted run's bit for bit. A budget
    larger than the recorded run's extends it.

    ``switch_points``: a measured curve's make/break and their source, recorded in the result
    (`forcecurves.SwitchPoints.as_json`; the values themselves are in ``button_parameters``).
    ``figures``: draw the PNG figures (`FIGURES`); ``animations``: also test press 1 as a GIF
    (`ANIMATIONS`, 1-3 s to draw). Both are outputs only: they change no number of the result.
    """
    from .optimizer import MotorLearner, blas_problem, command_space, environment

    # every argument first, before anything is made (the command line's arrive typed and in range,
    # but for --omega's upper bound, whose refusal below keeps the command line's words)
    check_trials(trials, "train")
    if not _is_real(omega):
        raise ProtocolTypeError(f"train(omega={omega!r}): omega must be a number in 0..{MAX_OMEGA:g}, not a "
                                f"{type(omega).__name__}; 0.33 is the paper's")
    if not (0 <= omega <= MAX_OMEGA):
        raise ProtocolError(f"omega (--omega) must be a number in 0..{MAX_OMEGA:g} (got {omega}); 0.33 is the paper's")
    _check_api("train", path=path, settings=settings, button_parameters=button_parameters, progress=progress)
    if out is not None:
        _check_out(out)
    kind = _kind(button) if button_fmu is None else button
    _check_seed(seed)
    st = (settings or Settings()).with_(omega=float(omega))
    outdir = Path(out) if out is not None else None
    say = progress or (lambda s: None)
    presser = Presser(kind, path=path, button_fmu=button_fmu, settings=st,
                      button_parameters=button_parameters, press_fmu=press_fmu)
    try:
        if button_fmu is not None:  # pressed with the parameters every press of the training sets
            _preflight(button_fmu, say, kind, st, presser.parameters)
        _warn_false_activations(presser, say)
        blas = blas_problem()
        if blas:
            say(f"warning: {blas}")
        if outdir:  # only once the button is known to work: a bad one leaves no empty folder
            outdir.mkdir(parents=True, exist_ok=True)
            for f in ("result.json", "history.json", "test_trajectories.npz"):
                if (outdir / f).is_dir():  # found now, not after the training it would lose
                    raise ProtocolError(f"{outdir / f} is a folder, where the run writes a file; move it away "
                                        f"or give another --out")
        if resume and outdir is None:
            raise ProtocolError("resuming needs the output folder of the run to resume (--out)")
        inputs = _inputs(presser, kind, seed, antagonist, st, button_parameters, credit)
        done, replay = _resumable(outdir, inputs, trials, kind, say) if resume else (None, [])
        if outdir and not resume:
            _supersede_earlier_run(outdir, kind, say)
    except BaseException:
        presser.close()
        raise
    if done is not None:
        presser.close()
        if not (outdir / TEST_PRESSES_CSV).is_file():  # a run written before the table existed
            write_test_presses(outdir / TEST_PRESSES_CSV, {kind: (done, done["_tests"])})
        if figures and not all((outdir / f).is_file() for f in figure_files(animations)):  # e.g. a Ctrl-C
            say(f"[{kind}] drawing the figures the finished run lacks")                   # while they were drawn
            _figures_keeping_interrupt(outdir, kind, done, done["_tests"], animations)
        return done
    learner = MotorLearner(command_space(antagonist=antagonist, pc_e_as_lag=st.pc_e_search == "lag",
                                         mu_min=st.mu_min), seed)
    t0 = time.perf_counter()
    history = []
    replayed = 0
    interrupted = False
    tests: list[Attempt] = []
    tests_interrupted = False
    try:
        with _interrupt_as_flag() as intr:
            for k in range(trials):
                x = learner.ask()
                if k < len(replay):
                    rec = replay[k]
                    if [float(v) for v in rec["x"]] == x:  # the learner asks what it asked then: no press
                        hx = rec.get("hindsight_x")
                        learner.tell(x, rec["score"], [(hx, rec["hindsight_score"])] if hx is not None else [])
                        history.append(rec)
                        replayed += 1
                        if k + 1 == len(replay) or k + 1 == trials:
                            say(f"[{kind}] resumed: trials 1-{replayed} told again from history.json, no press; "
                                f"best so far {min(h['score'] for h in history):.4f}")
                        continue
                    say(f"[{kind}] resumed: trial {k + 1} of history.json is not what the learner asks now; "
                        f"pressing from trial {k + 1}")
                    replay = []
                cmd, pc_e = _command(learner.names, x)
                atts = [presser.press(cmd, pc_e, np.random.default_rng([seed, k, a])) for a in range(st.attempts)]
                score = trial_score([a.cost for a in atts])
                hind = _hindsight(learner.names, x, cmd, atts) if st.hindsight else []
                learner.tell(x, score, hind)
                history.append({"trial": k + 1, "x": x, "score": score,
                                "success": float(np.mean([a.activated for a in atts])),
                                # the same θ at the pc_e its p-centers favour (None: no hindsight point)
                                "hindsight_score": hind[0][1] if hind else None,
                                "hindsight_x": hind[0][0] if hind else None})
                best = min(h["score"] for h in history)
                say(f"[{kind}] trial {k + 1}/{trials}: score {score:.4f}, best so far {best:.4f} "
                    f"({time.perf_counter() - t0:.0f} s)")
                if outdir:
                    _write_json(outdir / "history.json", {"button": kind, "seed": seed, "inputs": inputs,
                                                          "trials": history})
                if intr["hit"] or _stop_requested():
                    interrupted = True
                    intr["hit"] = False
                    say(f"[{kind}] interrupted after {k + 1} trials; testing the best command so far "
                        f"(Ctrl-C again to stop testing)")
                    break
            if st.best == "retest":
                x_best, est, retest = _retest(learner, presser, st, seed, intr, kind, say)
                if intr["hit"]:
                    interrupted = True
                    intr["hit"] = False
                    say(f"[{kind}] retest interrupted; testing the best command retested so far "
                        f"(Ctrl-C again to stop testing)")
            else:
                x_best, est = learner.best(st.best)
                retest = None
            cmd, pc_e = _command(learner.names, x_best)
            say(f"[{kind}] testing the best command on {st.test_presses} presses")
            for i in range(st.test_presses):
                tests.append(presser.press(cmd, pc_e, np.random.default_rng([seed, TEST_STREAM, i])))
                if (i + 1) % 25 == 0 and i + 1 < st.test_presses:
                    say(f"[{kind}] test press {i + 1}/{st.test_presses}")
                if intr["hit"]:
                    interrupted = tests_interrupted = True
                    say(f"[{kind}] testing interrupted after {i + 1} presses; writing what was measured")
                    break
    finally:
        presser.close()
    if not tests:
        raise ProtocolError("no test press was made (--test-presses 0?); nothing to measure")
    result = metrics(tests)
    # the objective (Eq. 2) the learned command actually achieves over the test presses
    result["test_score"] = float(np.mean([a.cost.total for a in tests]))
    command = dict(zip(learner.names, map(float, x_best)))
    command["pc_e"] = pc_e
    result.update({
        "button": kind,
        "credit": credit,  # data credit (e.g. forcecurves.CREDIT when a measured curve is used)
        # a measured curve's make/break and where they come from (forcecurves.SwitchPoints.as_json)
        **({"switch_points": switch_points} if switch_points else {}),
        # the force-curve file it is of, its switch and make/break (design_label names the run by it)
        **({"force_curve": force_curve_record(switch_points)} if force_curve_record(switch_points) else {}),
        "command": command,
        "estimated_score": est,
        # best="retest": each candidate's point, GP mean, and score and success over its presses
        **({"retest": retest} if retest is not None else {}),
        "trials": len(history),
        "trials_requested": trials,
        "interrupted": interrupted,
        "tests_interrupted": tests_interrupted,
        "seed": seed,
        "omega": float(omega),
        "path": presser.path,
        **({"press_fmu": str(press_fmu)} if press_fmu is not None else {}),
        **({"button_fmu": str(button_fmu)} if button_fmu is not None else {}),
        "settings": _settings_json(st),  # every protocol constant this result was made with
        "seconds": time.perf_counter() - t0,
        "resumed_trials": replayed,  # trials told again from history.json (--resume), not pressed
        "inputs": inputs,  # what --resume compares (`_inputs`)
        "environment": environment(),  # versions and BLAS kernels: what else a seed's results hang on
        "history": history,
        # how the learner's search went: EI picks of a point already tried (typical of a search
        # stuck at the box's corners, DESIGN.md §7), over-exploitation fixes, hindsight points
        "learner": {"repeat_proposals": learner.repeat_proposals, "overexploit_fixes": learner.overexploit_fixes,
                    "hindsight_points": len(learner.hindsight)},
        "p_centers": [a.percept.pcs for a in tests],
        "pc_o": [a.percept.pc_o for a in tests],
        "cue_weights_mean": {k: float(np.mean([a.percept.weights.get(k, 0.0) for a in tests]))
                             for k in sensing.CUE_NAMES},
    })
    # where the test presses meet paper Fig. 10's features, and how fast the finger is there
    result["dv_features"] = dv_feature_summary([a.trajectory for a in tests], _press_features(kind, result, tests)[0])
    if outdir:  # the trajectories first: a result.json on disk means its test presses are there too
        # a Ctrl-C while the presses measured are written (0.13 s per 100 presses, compressed) is
        # taken after them, so that nothing measured is lost; then out, without figures
        with _interrupt_as_flag() as saving:
            _save_trajectories(outdir, tests)
            _write_json(outdir / "result.json", result)
            write_test_presses(outdir / TEST_PRESSES_CSV, {kind: (result, tests)})
        if saving["hit"]:
            result["_late_interrupt"] = "saving"
        # testing cut short (a Ctrl-C during the test presses, or a second one): out at once,
        # no figures of a partial test (--resume tests again and draws them)
        elif figures and not tests_interrupted:
            _figures_keeping_interrupt(outdir, kind, result, tests, animations)
    result["_tests"] = tests
    return result


def _figures_keeping_interrupt(outdir: Path, kind: str, result: dict, tests: list, animations: bool = True) -> None:
    """`_figures`, with a first Ctrl-C while they are drawn taken after them: the result then
    says so (``_late_interrupt``), so that a table or a comparison stops after this case with
    it written, and the command exits 130. A second Ctrl-C stops at once, as elsewhere."""
    with _interrupt_as_flag() as late:
        _figures(outdir, kind, result, tests, animations)
    if late["hit"]:
        result["_late_interrupt"] = "figures"


def _save_trajectories(outdir: Path, tests: list[Attempt]) -> None:
    keys = ("t", "s_finger", "v_finger", "delta", "f_contact", "x_b", "f_ag", "f_an", "a_ag", "a_an",
            "s_cap", "v_cap", "fc_ag", "fc_an")
    arrays = {k: np.stack([getattr(a.trajectory, k) for a in tests]) for k in keys
              if getattr(tests[0].trajectory, k) is not None}
    tmp = outdir / "test_trajectories.npz.tmp"  # whole or not at all (a Ctrl-C may land while it is written)
    try:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays,
                                activation_time=np.array([a.activation_time if a.activated else np.nan
                                                          for a in tests]),
                                onset=np.array([a.onset for a in tests]),
                                start_height=np.array([a.start_height for a in tests]),
                                x_make=tests[0].trajectory.x_make, x_break=tests[0].trajectory.x_break)
        tmp.replace(outdir / "test_trajectories.npz")
    except BaseException:  # a second Ctrl-C, a full disk: no half file left behind
        tmp.unlink(missing_ok=True)
        raise
    tests[0].trajectory.to_csv(outdir / "test_press_001.csv")


#: The Fig. 10 features (`trajectory.DV_FEATURES`) as test_presses.csv names them
FEATURE_COLUMNS = {"TBC": "bump_compress", "TBR": "bump_release", "G": "ground", "make": "activation"}
#: One row per test press (`write_test_presses`), beside result.json
TEST_PRESSES_CSV = "test_presses.csv"
#: Its columns: times in ms from the command, heights in mm, forces in N; an empty cell is a
#: value the press does not have (no activation, a missing cue, an unrecorded start height)
TEST_PRESS_COLUMNS = ("press", "start_height_mm", "onset_ms", "activated", "activation_time_ms", "pc_e_ms",
                      "pc_o_ms", "perceptual_error_ms", "signed_error_ms",
                      *(f"pc_{c}_ms" for c in sensing.CUE_NAMES),
                      "peak_muscle_force_n", "peak_velocity_m_s", "peak_contact_force_n", "contact",
                      # the finger's velocity (down +) where the press meets each Fig. 10 feature
                      *(f"{FEATURE_COLUMNS[k]}_velocity_m_s" for k in FEATURE_COLUMNS))


def test_press_rows(result: dict, tests: list) -> list[list[str]]:
    """The rows of `write_test_presses` for one run (its result and test presses), without
    the column naming the run: small enough to keep when the presses' trajectories are not."""
    def cell(v, scale=1.0, digits=6):
        if v is None or not math.isfinite(float(v)):
            return ""
        return f"{float(v) * scale:.{digits}g}"

    pc_e = float(result["command"]["pc_e"])
    features = _press_features(result["button"], result, tests)[0]
    rows = []
    for i, a in enumerate(tests):
        pco, pcs = float(result["pc_o"][i]), result["p_centers"][i]
        act = a.activation_time
        force, velocity, contact_force, contact = press_peaks(a.trajectory)
        rows.append([
            i + 1, cell(a.start_height, 1e3), cell(a.onset, 1e3), int(act is not None),
            cell(act, 1e3), cell(pc_e, 1e3), cell(pco, 1e3), cell(abs(pc_e - pco), 1e3),
            cell(pco - pc_e, 1e3), *(cell(pcs.get(c), 1e3) for c in sensing.CUE_NAMES),
            cell(force), cell(velocity), cell(contact_force), int(contact),
            *(cell(-a.trajectory.v_finger[features[i][k]]) if k in features[i] else ""
              for k in FEATURE_COLUMNS)])
    return rows


def write_test_presses(path: Path, runs: Mapping[str, tuple[dict, list] | list[list[str]]],
                       column: str | None = None) -> None:
    """The test presses of each run (name -> (result, its test presses), or the run's
    `test_press_rows`) as one table for R, MATLAB or a spreadsheet: each press's start height,
    gated onset, activation, p-centers (each cue's and the integrated pc_o, Eq. 6), perceptual
    error (Eq. 3; signed: pc_o - pc_e) and the peaks Table 2 averages; a run's column means are
    its result.json's measures (tests/test_resume.py checks it). ``column``: a first column
    naming each row's run (a table's button, a comparison's design, a sweep's value); None
    for a single run."""
    import csv

    if column is None and len(runs) != 1:
        raise ValueError("several runs need a column that names them")
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(([column] if column else []) + list(TEST_PRESS_COLUMNS))
            for name, run in runs.items():
                rows = test_press_rows(*run) if isinstance(run, tuple) else run
                for row in rows:
                    w.writerow(([name] if column else []) + row)
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


#: The figures `train` writes into its folder
FIGURES = ("dv.png", "fd.png", "p_centers.png", "convergence.png", "test_press_001.png")
#: ... and its animations, unless told not to (``animations=False``, ``--no-animations``)
ANIMATIONS = ("test_press_001.gif",)


def figure_files(animations: bool = True) -> tuple[str, ...]:
    """The files `train` draws into its folder: `FIGURES`, plus `ANIMATIONS` if ``animations``."""
    return FIGURES + ANIMATIONS if animations else FIGURES


def design_label(result: dict) -> str:
    """What a result is of, for titles: its button FMU's or press FMU's file name, else its
    measured force curve's file name (``force_curve``; the table button it drives is the
    result's ``button``), else the button."""
    own = result.get("button_fmu") or result.get("press_fmu")
    if isinstance(own, str) and own:
        return Path(own).name
    curve = result.get("force_curve")
    if isinstance(curve, dict) and isinstance(curve.get("path"), str) and curve["path"]:
        return Path(curve["path"]).name
    return str(result.get("button"))


def force_curve_record(switch_points: Mapping | None) -> dict | None:
    """What result.json records of the measured force curve a run's table button follows:
    the file (``path``), the switch it names and the make/break points (mm) the run used; None
    when the run has none (or its switch points do not name their file)."""
    if not isinstance(switch_points, Mapping) or not switch_points.get("file"):
        return None
    return {"path": str(switch_points["file"]), "switch": switch_points.get("switch") or "",
            "make_mm": switch_points.get("make_mm"), "break_mm": switch_points.get("break_mm")}


def _figures(outdir: Path, kind: str, result: dict, tests: list[Attempt], animations: bool = True) -> None:
    from . import animation, plots

    trajs = [a.trajectory for a in tests]
    # which run: a figure taken out of its folder still says so
    label = f"{design_label(result)} (ω = {result['omega']:g}, {result['trials']} trials, seed {result['seed']})"
    credit = result.get("credit")  # measured force curves: the credit goes on every figure
    sub = f"\n{credit}" if credit else ""
    feats, labels = _press_features(kind, result, tests)
    plots.dv_feature_curves(trajs, feats, outdir / "dv.png", labels, title=f"{label}: DV curves of the test presses",
                            note=credit)
    plots.fd_curves({label: trajs}, outdir / "fd.png", note=credit)
    plots.pcenter_distributions(result["p_centers"], result["pc_o"], outdir / "p_centers.png", title=label + sub,
                                pc_e=result["command"]["pc_e"])
    plots.convergence([h["score"] for h in result["history"]], outdir / "convergence.png", title=label + sub,
                      hindsight=[h.get("hindsight_score") for h in result["history"]])
    plots.press_timeseries(trajs[0], outdir / "test_press_001.png", title=f"{label}: test press 1{sub}",
                           events=_events(tests, result, 0))
    if animations:
        animation.press_animation(trajs[0], outdir / ANIMATIONS[0], kind, _events(tests, result, 0),
                                  title=f"{label}: test press 1")


def _press_features(kind: str, result: dict, tests: list) -> tuple[list[dict[str, int]], dict[str, str]]:
    """Each test press's Fig. 10 features (`trajectory.dv_features` at `_dv_marks`), and
    their legend labels."""
    marks, labels = _dv_marks(kind, result)
    # activation_time: None where a press did not activate, pressed now or read back
    return [dv_features(a.trajectory, **marks, activation_time=a.activation_time) for a in tests], labels


def _dv_marks(kind: str, result: dict) -> tuple[dict, dict[str, str]]:
    """Where paper Fig. 10's features lie on the run's button (`trajectory.dv_features`): the
    tactile bumps of its FD table's press and release branches (`forcecurves.tactile_bump`)
    and its bottom stop, from the FMU's declared parameters with the run's model and
    force-curve parameters; none for a button without such a table. And the legend labels.
    Worked out once per run (`_dv_marks_of`): a run's result.json, its test_presses.csv, its
    figures and a table's panels all ask, and each answer reads the FMU's model description."""
    key = {k: result.get(k) for k in ("path", "button_fmu", "press_fmu", "inputs")}
    key["model"] = result.get("settings", {}).get("model", {})  # inputs hold the FMUs' digests
    marks, labels = _dv_marks_of(kind, _canonical(key))
    return dict(marks), dict(labels)


@functools.lru_cache(maxsize=64)
def _dv_marks_of(kind: str, key: str) -> tuple[dict, dict[str, str]]:
    """`_dv_marks` of the run that ``key`` (canonical JSON of its path, FMUs, inputs and model
    parameters) names."""
    from .forcecurves import tactile_bump

    run = json.loads(key)
    values: dict[str, float] = {}
    try:
        known = model_parameters(kind, path=run["path"] or "fused", button_fmu=run["button_fmu"],
                                 press_fmu=run["press_fmu"])
        values = {k: p.value for k, p in known.items() if p.value is not None}
    except (FMUError, ProtocolError, OSError):
        pass  # an FMU gone since the run: no marks but the activation
    values.update((run["inputs"] or {}).get("button_parameters", {}))
    values.update(run["model"])
    table: dict[str, dict[int, float]] = {}
    for k, v in values.items():
        m = re.fullmatch(r"(?:button\.)?(x_tab|f_press|f_release)\[(\d+)\]", k)
        if m:
            table.setdefault(m[1], {})[int(m[2])] = float(v)
    marks: dict[str, float | None] = {"tbc": None, "tbr": None, "x_bottom": None}
    if {"x_tab", "f_press", "f_release"} <= set(table) and len({len(c) for c in table.values()}) == 1:
        x, fp, fr = ([c[i] for i in sorted(c)] for c in (table["x_tab"], table["f_press"], table["f_release"]))
        marks["tbc"], marks["tbr"] = tactile_bump(x, fp), tactile_bump(x, fr)
        bottom = values.get("button.x_bottom", values.get("x_bottom"))
        marks["x_bottom"] = float(bottom) if bottom is not None else None
    travel = {"TBC": marks["tbc"], "TBR": marks["tbr"], "G": marks["x_bottom"]}
    labels = {k: label + (f" ({travel[k] * 1e3:.2f} mm of travel)" if travel.get(k) is not None else "")
              for k, label in DV_FEATURE_LABELS.items()}
    return marks, labels


def _events(tests: list, result: dict, i: int):
    """The events of test press i: from the press itself, or for one read back from disk (a
    resumed run, `recorded_press`) from its trajectory and result.json's percept."""
    from . import animation

    if isinstance(tests[i], Attempt):
        return animation.Events.of(tests[i])
    return animation.Events.of_record(tests[i].trajectory, result["p_centers"][i], result["pc_o"][i],
                                      result["command"]["pc_e"], activation=tests[i].activation_time,
                                      onset=tests[i].onset)


def _train_job(kw: dict) -> dict:
    """One button of a table, in a worker process (top level so it pickles); a job that a
    worker takes up after the Ctrl-C is not started (the table holds the jobs begun, as
    with --jobs 1; --resume trains the rest)."""
    if _stop_requested():
        return {"_not_started": True}
    return train(**kw)


#: In a worker process of `_train_all`: the parent's "stop after this trial" event.
_STOP_EVENT = None


def _worker_init(event) -> None:
    global _STOP_EVENT
    _STOP_EVENT = event
    _line_buffered()


def _stop_requested() -> bool:
    """True in a worker once the parent was interrupted (a job queued behind the running ones
    starts after the Ctrl-C that the running ones received, so it is told this way)."""
    return _STOP_EVENT is not None and _STOP_EVENT.is_set()


def _train_all(jobs_kw: dict[str, dict], jobs: int, collect: Callable[[str, dict], None]) -> bool:
    """train(**kw) for every named job, in order; `collect(name, result)` as each finishes.

    jobs == 1: one after the other, stopping after an interrupted one. jobs > 1: that many
    worker processes; Ctrl-C reaches the running workers too (same process group), each
    finishes its trial, tests the best command and returns; a job still queued learns of it
    from an event and does not start (one that started as the Ctrl-C came stops after its
    first trial), so the jobs begun report, as with jobs == 1.
    True if a Ctrl-C came (with jobs > 1 it may land after the workers' last trial, while
    they test or draw, where no result records it)."""
    if jobs == 1:
        for name, kw in jobs_kw.items():
            r = train(**kw)
            late = r.pop("_late_interrupt", False)  # a Ctrl-C while its figures were drawn
            collect(name, r)
            if r["interrupted"] or late:
                return True
        return False
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    stop = multiprocessing.get_context().Event()
    failed = None
    _line_buffered()
    with _interrupt_as_flag(on_hit=stop.set) as intr, ProcessPoolExecutor(
            max_workers=min(jobs, len(jobs_kw)), initializer=_worker_init, initargs=(stop,)) as pool:
        futures = {name: pool.submit(_train_job, kw) for name, kw in jobs_kw.items()}
        for name in jobs_kw:
            try:
                r = futures[name].result()
            except Exception as exc:  # the first failure: no queued job starts; the running ones
                if failed is None:    # finish and are collected
                    failed = exc
                    for f in futures.values():
                        f.cancel()
                continue
            if r.get("_not_started"):
                continue
            r.pop("_late_interrupt", None)  # the parent took that Ctrl-C too (same process group)
            collect(name, r)
    if failed is not None:
        raise failed
    return bool(intr["hit"] or stop.is_set())


#: The measures of a design comparison (Table 2's, plus the realised objective and kinematics).
COMPARE_METRICS = METRICS + ("peak_velocity_m_s", "test_score")
