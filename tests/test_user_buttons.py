"""A button of the user's own, written in Modelica against the contract and built here
(`pyneuromech build-button`, `build.all.build_all(extra=...)`): the build takes files
outside the package that use the package's classes, and the FMU presses as its equations say.
The models are in tests/data/MyButtons.mo."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pyneuromech.protocol import simulate_press

MY_BUTTONS = Path(__file__).resolve().parent / "data" / "MyButtons.mo"


@pytest.fixture(scope="module")
def user_fmus(tmp_path_factory, fmu_dir):
    from pyneuromech import build_button

    out = tmp_path_factory.mktemp("user_fmus")
    return {key: build_button([MY_BUTTONS], f"MyButtons.{cls}", out, progress=lambda s: None)
            for key, cls in (("dome", "DomeButton"), ("same", "SameLinear"))}


def test_a_users_copy_of_the_linear_switch_presses_exactly_like_the_shipped_one(user_fmus):
    """The user's class declares what FMUs.LinearButton declares, from the package's
    components: the same equations, so the same press bit for bit on the separate path."""
    cmd = (0.1, 0.35, 0.15)
    ours = simulate_press("linear", cmd, seed=5, path="coupled").trajectory
    theirs = simulate_press("linear", cmd, seed=5, button_fmu=user_fmus["same"]).trajectory
    for name in ("s_finger", "f_contact", "s_cap", "x_b"):
        assert np.array_equal(getattr(ours, name), getattr(theirs, name)), name


def test_a_users_dome_button_follows_its_own_spring_and_stop(user_fmus):
    """DomeButton: m x'' = f_contact - k x - c x' - stop, x the travel. Where the cap moves
    slowly (|v| < 2 mm/s) before the stop, the contact force is the dome's spring k x within
    0.02 N; pressed hard it rests on the stop (travel within 0.1 mm of 3 mm + F/k_stop), and
    it activates once the travel passes x_make."""
    from fmpy import read_model_description

    p = {v.name: float(v.start) for v in read_model_description(str(user_fmus["dome"])).modelVariables
         if v.causality == "parameter"}
    a = simulate_press("linear", (0.1, 0.5, 0.25), seed=2, button_fmu=user_fmus["dome"])
    tr = a.trajectory
    travel = -tr.s_cap
    slow = (np.abs(tr.v_cap) < 2e-3) & (travel > 2e-4) & (travel < p["x_stop"] - 1e-4)
    assert slow.sum() > 5
    assert np.max(np.abs(tr.f_contact[slow] - p["k"] * travel[slow])) < 0.02
    k = int(np.argmax(travel))
    assert travel[k] == pytest.approx(p["x_stop"] + tr.f_contact[k] / p["k_stop"], abs=1e-4)
    assert a.activation_time is not None
    i = int(np.argmax(tr.x_b >= p["x_make"]))
    assert a.activation_time == pytest.approx(tr.t[i], abs=1.5e-3)
