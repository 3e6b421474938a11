"""Objective terms (paper Eq. 2-3) and the trial score."""

import numpy as np
import pytest

from pyneuromech.objective import (
    F_REF,
    MISSING_PC_PENALTY,
    OMEGA,
    attempt_cost,
    attempt_cost_from_trajectory,
    trial_score,
)

from test_sensing import bump_trajectory


def test_perfect_press_costs_only_effort():
    c = attempt_cost(0.3, 0.3, activated=True, contacted=True, peak_force=2.0)
    assert (c.e_p, c.e_a, c.e_c) == (0.0, 0.0, 0.0)
    assert c.f_m == pytest.approx(2.0 / F_REF) and c.omega == OMEGA == 0.33
    assert c.total == pytest.approx(0.33 * 2.0)  # F_M in newtons


def test_binary_terms_and_perceptual_error():
    c = attempt_cost(0.30, 0.34, activated=False, contacted=False, peak_force=0.0)
    assert c.e_p == pytest.approx(0.04) and c.e_a == 1.0 and c.e_c == 1.0 and c.f_m == 0.0
    assert c.total == pytest.approx(2.04)
    c = attempt_cost(0.30, 0.26, activated=True, contacted=False, peak_force=-1.0)
    assert c.e_p == pytest.approx(0.04) and c.e_a == 0.0 and c.e_c == 1.0 and c.f_m == 0.0


def test_missing_percept_and_midair():
    c = attempt_cost(0.3, float("nan"), activated=False, contacted=False, peak_force=1.0)
    assert c.e_p == MISSING_PC_PENALTY == 1.0
    assert attempt_cost(0.3, None, True, True, 1.0).e_p == 1.0
    m = attempt_cost(0.3, 0.3, activated=True, contacted=False, peak_force=1.0,
                     button_kind="mid-air")
    assert m.e_c == 0.0


def test_from_trajectory_and_trial_mean():
    tr = bump_trajectory()
    c = attempt_cost_from_trajectory(tr, 0.3, 0.31, 0.29, omega=0.5)
    assert c.e_a == 0.0 and c.e_c == 0.0 and c.f_m == pytest.approx(1.0 / F_REF)
    c2 = attempt_cost_from_trajectory(bump_trajectory(contact=False), 0.3, 0.31, None)
    assert c2.e_a == 1.0 and c2.e_c == 1.0
    assert trial_score([c, c2]) == pytest.approx(np.mean([c.total, c2.total]))
    with pytest.raises(ValueError):
        trial_score([])
