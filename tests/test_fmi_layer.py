"""pyneuromech.fmi.Slave / Port on toy FMUs built from hand-made ModelIRs (tests/toy_fmus.py)."""
from __future__ import annotations

import gc

import numpy as np
import pytest
from fmpy import simulate_fmu

from pyneuromech.fmi import FMUError, Slave
from toy_fmus import K, X_BREAK, X_MAKE, msd_step_response

H = 1e-3  # communication step; the toy FMUs integrate with RK4 at 1e-4 s inside


def press(slave: Slave, force: float, n: int = 200, parameters: dict | None = None) -> np.ndarray:
    """Start, then n steps with a constant contact force; rows t, s_cap, v_cap, x_b (incl. t = 0)."""
    slave.start(parameters)
    inp = slave.port(["f_contact", "s_finger"])
    out = slave.port(["s_cap", "v_cap", "x_b"])
    rows = [np.r_[0.0, slave.get(out)]]
    for k in range(n):
        slave.set(inp, (force, 0.0))
        slave.do_step(k * H, H)
        rows.append(np.r_[(k + 1) * H, slave.get(out)])
    return np.array(rows)


def test_port_run_matches_the_analytic_step_response(toy_fmus):
    with Slave(toy_fmus["button"]) as sl:
        r = press(sl, force=1.0, n=300)
        assert sl.start_value("x_make") == X_MAKE and sl.start_value("x_break") == X_BREAK
    s, v = msd_step_response(r[:, 0], 1.0)
    assert np.max(np.abs(r[:, 1] - s)) < 1e-9  # |s| up to ~4 mm
    assert np.max(np.abs(r[:, 2] - v)) < 1e-6  # |v| up to ~0.5 m/s
    assert np.array_equal(r[:, 3], -r[:, 1])  # x_b = travel
    assert r[-1, 1] == pytest.approx(-1.0 / K, rel=1e-3)  # settles at F/k below rest


def test_get_returns_the_port_buffer(toy_fmus):
    with Slave(toy_fmus["button"]) as sl:
        sl.start()
        out = sl.port(["s_cap", "x_b"])
        a = sl.get(out)
        sl.set(sl.port(["f_contact"]), [2.0])
        sl.do_step(0.0, 0.01)
        b = sl.get(out)
        assert a is b and b[0] < 0  # same preallocated view, overwritten in place


def test_start_again_gives_a_bit_identical_run(toy_fmus):
    with Slave(toy_fmus["button"]) as sl:
        first = press(sl, 1.5, parameters={"k": 300.0})
        stiff = press(sl, 1.5, parameters={"k": 900.0})
        again = press(sl, 1.5, parameters={"k": 300.0})
        default = press(sl, 1.5)  # reset restores the defaults: k = 400
        k_now = sl.get(sl.port(["k"]))[0]
    assert np.array_equal(first, again)
    assert not np.allclose(first, stiff)
    assert k_now == K
    assert default[-1, 1] == pytest.approx(-1.5 / K, rel=2e-2)


def test_three_slaves_of_one_fmu_are_independent(toy_fmus):
    ks = (200.0, 400.0, 800.0)
    slaves = [Slave(toy_fmus["button"], f"b{i}") for i in range(3)]
    inp = [s.port(["f_contact", "s_finger"]) for s in slaves]
    out = [s.port(["s_cap", "v_cap"]) for s in slaves]
    for s, k in zip(slaves, ks):
        s.start({"k": k})
    rows = []
    for n in range(300):  # interleaved, with different forces
        row = []
        for i, s in enumerate(slaves):
            s.set(inp[i], (0.5 * (i + 1), 0.0))
            s.do_step(n * H, H)
            row.extend(s.get(out[i]))
        rows.append(row)
    rows = np.array(rows)
    t = np.arange(1, 301) * H
    for i, k in enumerate(ks):
        s_an, _ = msd_step_response(t, 0.5 * (i + 1), k=k)
        assert np.max(np.abs(rows[:, 2 * i] - s_an)) < 1e-8, k
    for s in slaves:
        s.close()
        s.close()  # idempotent


def test_slaves_can_be_closed_and_created_again(toy_fmus):
    reference = None
    for _ in range(3):
        slaves = [Slave(toy_fmus["button"], f"b{i}") for i in range(3)]
        runs = [press(s, 1.0, n=50) for s in slaves]
        assert all(np.array_equal(runs[0], r) for r in runs[1:])
        if reference is None:
            reference = runs[0]
        assert np.array_equal(reference, runs[0])
        for s in slaves:
            s.close()
        del slaves
        gc.collect()


def test_nan_error_names_the_state_on_one_line(toy_fmus):
    with Slave(toy_fmus["nan"], "tank") as sl:
        sl.start()
        with pytest.raises(FMUError) as e:
            for k in range(300):
                sl.do_step(k * 0.01, 0.01)
        msg = str(e.value)
        assert "\n" not in msg
        assert msg.startswith("tank (NanTank.fmu): fmi2DoStep from t = 1.99 s")
        assert 'The state "tank.x" became nan' in msg and "status 3 (error)" in msg
        assert msg.endswith("lower the inputs or the step, or check the parameters")
        # the instance is in its error state until start() resets it; then it runs again
        with pytest.raises(FMUError, match="fmi2DoStep"):
            sl.do_step(2.0, 0.01)
        sl.start({"x0": 4.0})
        sl.do_step(0.0, 2.0)
        assert sl.get(sl.port(["level"]))[0] == pytest.approx(1.0, abs=1e-12)  # (2 - t/2)^2


def test_bare_calls_fail_at_the_same_step_with_the_same_message(toy_fmus):
    """Slave.raw_calls (the masters' inner loops) against Slave.do_step/get: the same values
    step by step, the failure at the same step, and `failed` words it as do_step does."""
    with Slave(toy_fmus["nan"], "tank") as sl:
        pout = sl.port(["level"])
        sl.start()
        slow, msg_slow = [], None
        try:
            for k in range(300):
                sl.do_step(k * 0.01, 0.01)
                slow.append(float(sl.get(pout)[0]))
        except FMUError as exc:
            msg_slow = str(exc)
        sl.start()
        comp, _, f_step, f_get = sl.raw_calls()
        n0 = len(sl.records)
        fast, err = [], None
        for k in range(300):
            if (st := f_step(comp, k * 0.01, 0.01, 1)) > 1:
                err = sl.failed("step", st, n0, t=k * 0.01, h=0.01)
                break
            assert f_get(comp, pout._vr, pout._n, pout._val) <= 1
            fast.append(pout._val[0])
    assert fast == slow and len(fast) == 199
    assert msg_slow is not None and str(err) == msg_slow


_FMPY_DEFAULT_LOGGER = []  # the logger _restore_fmpy_logger_proxy points fmpy's proxy at, kept alive


def _restore_fmpy_logger_proxy() -> None:
    """Point fmpy's process-wide logger proxy at a live logger again: fmpy's defaultCallbacks
    (what FMU2Slave.instantiate() and simulate_fmu() without a logger use) log through it, so
    after simulate_fmu(logger=...) any FMU that logs through them calls a freed callback."""
    from ctypes import byref

    from fmpy import fmi2
    from fmpy.fmi1 import printLogMessage
    from fmpy.logging import addLoggerProxy

    _FMPY_DEFAULT_LOGGER[:] = [fmi2.fmi2CallbackLoggerTYPE(printLogMessage)]
    fmi2.defaultCallbacks.logger = _FMPY_DEFAULT_LOGGER[0]
    addLoggerProxy(byref(fmi2.defaultCallbacks))


def test_log_goes_to_its_own_instance_even_after_simulate_fmu_with_a_logger(toy_fmus):
    # fmpy's logger proxy keeps one logger per process: simulate_fmu(logger=...) leaves it
    # pointing at a dead callback. A Slave's own callbacks must not depend on it.
    def noisy(*args):
        pass

    quiet, failing = Slave(toy_fmus["nan"], "quiet"), Slave(toy_fmus["nan"], "failing")
    try:
        simulate_fmu(str(toy_fmus["button"]), fmi_type="CoSimulation", stop_time=0.01, logger=noisy,
                     debug_logging=True)
    finally:  # the later tests' fmpy calls with its default callbacks must not reach the dead one
        _restore_fmpy_logger_proxy()
    del noisy
    gc.collect()
    quiet.start()
    failing.start({"x0": 0.25})  # NaN after t = 1
    with pytest.raises(FMUError, match='"tank.x" became nan'):
        for k in range(200):
            failing.do_step(k * 0.01, 0.01)
    assert not [m for m in quiet.log if "nan" in m]
    assert any('"tank.x" became nan' in m for m in failing.log)
    quiet.close()
    failing.close()


def test_bad_parameters_are_one_line_errors(toy_fmus):
    with Slave(toy_fmus["button"], "btn") as sl:
        with pytest.raises(FMUError, match=r"has no Real variable 'stiffness'; check the name"):
            sl.start({"stiffness": 1.0})
        with pytest.raises(FMUError, match=r"parameter 'k' = nan is not a finite number"):
            sl.start({"k": float("nan")})
        with pytest.raises(FMUError, match=r"parameter 'k' = 'soft' is not a finite number"):
            sl.start({"k": "soft"})
        with pytest.raises(FMUError) as e:
            sl.start({"s_cap": 0.1})  # an output
        assert '"s_cap" is an output and cannot be set' in str(e.value) and "\n" not in str(e.value)
        with pytest.raises(FMUError, match=r"pass 2 numbers"):
            sl.set(sl.port(["f_contact", "s_finger"]), [1.0, 2.0, 3.0])
        # after all that, the instance still runs
        assert press(sl, 1.0, n=5).shape == (6, 4)


def test_closed_slave_refuses_calls(toy_fmus):
    sl = Slave(toy_fmus["button"])
    sl.start()
    out = sl.port(["s_cap"])
    sl.close()
    for call in (lambda: sl.do_step(0.0, H), lambda: sl.get(out), sl.start):
        with pytest.raises(FMUError, match="closed instance; create a new Slave"):
            call()


def test_step_must_follow_the_fmu_time(toy_fmus):
    with Slave(toy_fmus["button"], "btn") as sl:
        sl.start()
        with pytest.raises(FMUError) as e:
            sl.do_step(0.5, H)
        assert "does not match the FMU time" in str(e.value) and str(e.value).startswith("btn (ToyButton.fmu)")


def test_guid_mismatch_is_reported_with_the_fmus_message(toy_fmus, tmp_path):
    import re

    from toy_fmus import edited_copy

    f = edited_copy(toy_fmus["button"], tmp_path / "ToyButton.fmu",
                    lambda t: re.sub(r'guid="\{[^}]*\}"', 'guid="{00000000-0000-4000-8000-000000000000}"', t))
    with pytest.raises(FMUError) as e:
        Slave(f, "btn")
    msg = str(e.value)
    assert msg.startswith("btn (ToyButton.fmu): fmi2Instantiate failed")
    assert "the GUID does not match the GUID of this binary" in msg and "re-export" in msg and "\n" not in msg
    with Slave(toy_fmus["button"]) as ok:  # the library is usable by others afterwards
        assert press(ok, 1.0, n=3).shape == (4, 4)


def test_a_directory_is_not_an_fmu(tmp_path):
    with pytest.raises(FMUError, match="a directory, not an .fmu file"):
        Slave(tmp_path)
