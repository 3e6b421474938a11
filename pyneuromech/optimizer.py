"""The motor learner: Bayesian optimisation of (θ, pc_e) (paper "Internal Model",
"Bayesian Optimization", "Implementation": MATLAB bayesopt, GP with ARD Matérn 5/2 kernel,
expected improvement, exploration ratio 0.2).

Choices (one line each):
- skopt `Optimizer` driven by ask/tell, so the caller can report each trial and keep all
  results on interrupt; skopt rescales every dimension to [0, 1] for a GP estimator.
- Surrogate: skopt `GaussianProcessRegressor`, kernel ConstantKernel × Matérn(ν = 5/2, one
  length scale per dimension = ARD) + WhiteKernel (observation noise: the trial score is a
  mean over noisy presses), normalize_y=True; noise="gaussian" makes skopt drop the white
  term at prediction, so EI sees the latent function's SD, as in bayesopt.
- Hyper-parameter bounds on the [0, 1]-scaled inputs and standardised scores: amplitude
  1e-3..1e3, length scales 1e-2..1e2 (skopt's own), noise variance 1e-6..2.
- Acquisition: EI with margin xi.  bayesopt's ExplorationRatio (used by its '-plus' EI
  variants) is not a margin: it flags over-exploitation when the posterior SD at the chosen
  point is below ratio × noise SD and then re-fits with a widened kernel.  skopt has no such
  rule; its nearest knob is EI's xi, in score units.  We set xi = 0.2 × SD of the scores
  observed so far (updated before every tell), i.e. a fixed margin of 0.2 on the same
  standardised scale the GP works in (normalize_y) and on which bayesopt's ratio is
  dimensionless: "require an improvement of 0.2 score-SDs" — moderate exploration that does
  not depend on the units of the objective.
- Initial design: 10 Latin-hypercube points (better coverage than 10 random points in 4-D).
- Cost: acq_optimizer="sampling" over 2000 random candidates, GP hyper-parameters fitted by
  one L-BFGS run from the kernel's initial values (n_restarts_optimizer=0: 2-3x faster than
  1 restart, same accuracy on the test quadratic); a fresh model each step, only the latest
  kept (model_queue_size=1).  Measured (2-core VM, 1 BLAS thread):
  2.5 s for 60 trials and 5.5-6.3 s for 100 in 4-D; skopt gp_minimize defaults: 18 s for 60.
- BLAS is limited to 1 thread during the GP fit (`blas_threads`): the matrices are at most
  n_trials², where threads only add overhead, and oversubscribe cores in parallel runs.
- Determinism: skopt's random_state and the GP's random_state come from `seed`, so the same
  seed gives the same ask sequence bit for bit (same machine and BLAS).
- `best()` = the lowest observed score (paper: "the best-known model is chosen"); "mean"
  instead picks the visited point with the lowest GP posterior mean (less luck-biased).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from skopt import Optimizer
from threadpoolctl import threadpool_limits
from skopt.learning import GaussianProcessRegressor
from skopt.learning.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel
from skopt.space import Dimension, Real

from .neural import ANTAGONIST_BOUNDS, COMMAND_BOUNDS, PC_E_BOUNDS

DimSpec = Dimension | tuple[float, float]

#: Paper: "The exploration ratio was set to 0.2".
EXPLORATION_RATIO: float = 0.2


def command_space(antagonist: bool = False) -> list[Real]:
    """The search space (θ, pc_e): mu, tau, sigma[, mu_an, tau_an, sigma_an], pc_e."""
    bounds = dict(COMMAND_BOUNDS)
    if antagonist:
        bounds.update(ANTAGONIST_BOUNDS)
    bounds["pc_e"] = PC_E_BOUNDS
    return [Real(lo, hi, name=name) for name, (lo, hi) in bounds.items()]


def make_gp(n_dims: int, seed: int, n_restarts_optimizer: int = 0) -> GaussianProcessRegressor:
    """ARD Matérn-5/2 × constant + white-noise GP on [0, 1]-scaled inputs."""
    kernel = ConstantKernel(1.0, (1e-3, 1e3)) * Matern(
        length_scale=np.ones(n_dims), length_scale_bounds=(1e-2, 1e2), nu=2.5
    ) + WhiteKernel(noise_level=0.1, noise_level_bounds=(1e-6, 2.0))
    return GaussianProcessRegressor(
        kernel=kernel,
        normalize_y=True,
        noise="gaussian",
        n_restarts_optimizer=n_restarts_optimizer,
        random_state=seed,
    )


@dataclass(frozen=True)
class Step:
    """One told trial: point, score, the EI margin used for the next proposal, tell time (s)."""

    x: tuple[float, ...]
    score: float
    xi: float
    seconds: float


@dataclass
class MotorLearner:
    """Bayesian motor learner with ask/tell (paper "Internal Model", "Bayesian Optimization")."""

    dims: Sequence[DimSpec]
    seed: int
    n_initial_points: int = 10
    exploration_ratio: float = EXPLORATION_RATIO
    n_points: int = 2000
    n_restarts_optimizer: int = 0
    acq_optimizer: str = "sampling"
    initial_point_generator: str = "lhs"
    blas_threads: int | None = 1
    history: list[Step] = field(default_factory=list, init=False)
    interrupted: bool = field(default=False, init=False)

    def __post_init__(self) -> None:
        dims = [Real(*d) if isinstance(d, tuple) else d for d in self.dims]
        self.dims = dims
        self._xi_kwargs = {"xi": 0.0}
        self._opt = Optimizer(
            dims,
            base_estimator=make_gp(len(dims), self.seed, self.n_restarts_optimizer),
            n_initial_points=self.n_initial_points,
            initial_point_generator=self.initial_point_generator,
            acq_func="EI",
            acq_optimizer=self.acq_optimizer,
            acq_func_kwargs=self._xi_kwargs,
            acq_optimizer_kwargs={"n_points": self.n_points, "n_restarts_optimizer": 2},
            random_state=self.seed,
            model_queue_size=1,
        )

    @property
    def names(self) -> list[str | None]:
        return [d.name for d in self.dims]

    def ask(self) -> list[float]:
        """Next point to try (repeated calls without `tell` return the same point)."""
        return [float(v) for v in self._opt.ask()]

    def tell(self, x: Sequence[float], score: float) -> None:
        """Record the trial score of `x` and fit the GP for the next proposal."""
        t0 = time.perf_counter()
        ys = np.array([s.score for s in self.history] + [float(score)])
        xi = self.exploration_ratio * float(np.std(ys)) if ys.size > 1 else 0.0
        self._opt.acq_func_kwargs["xi"] = xi
        with threadpool_limits(limits=self.blas_threads):
            self._opt.tell([float(v) for v in x], float(score))
        self.history.append(Step(tuple(float(v) for v in x), float(score), xi,
                                 time.perf_counter() - t0))

    def best(self, criterion: str = "observed") -> tuple[list[float], float]:
        """(x, score) of the best visited point: lowest observed score, or ("mean") lowest
        GP posterior mean, returned with that mean."""
        if not self.history:
            raise ValueError("nothing told yet")
        if criterion == "mean" and self._opt.models:
            xs = [list(s.x) for s in self.history]
            mu = self._opt.models[-1].predict(self._opt.space.transform(xs))
            i = int(np.argmin(mu))
            return xs[i], float(mu[i])
        if criterion not in ("observed", "mean"):
            raise ValueError(f"unknown criterion {criterion!r}")
        i = int(np.argmin([s.score for s in self.history]))
        return list(self.history[i].x), self.history[i].score


def minimize(
    fn: Callable[[list[float]], float],
    dims: Sequence[DimSpec],
    n_trials: int,
    seed: int,
    callback: Callable[[MotorLearner, Step], bool | None] | None = None,
    learner: MotorLearner | None = None,
    **learner_kwargs,
) -> MotorLearner:
    """Run `n_trials` ask/evaluate/tell rounds; `callback(learner, step)` after each, a truthy
    return stops early.  Ctrl-C stops too and returns the learner with all told trials
    (`interrupted` set).  Pass `learner` to continue an earlier run."""
    lr = learner or MotorLearner(dims, seed, **learner_kwargs)
    try:
        for _ in range(n_trials):
            x = lr.ask()
            lr.tell(x, fn(x))
            if callback is not None and callback(lr, lr.history[-1]):
                break
    except KeyboardInterrupt:
        lr.interrupted = True
    return lr
