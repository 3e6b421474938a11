"""Shared fixtures: the toy FMUs of tests/toy_fmus.py, built once per test session."""
from __future__ import annotations

from pyneuromech import BLAS_CORETYPE  # first: it fixes OpenBLAS's kernels before anything loads numpy

import casadi as ca
import pytest

from toy_fmus import (button_ir, contact_button_ir, counter_button_ir, mm_button_ir, nan_button_ir, nan_ir,
                      press_ir)


@pytest.fixture(scope="session")
def toy_fmus(tmp_path_factory):
    """{key: path} of the conforming toy button, its non-conforming variants and the NaN model."""
    from pyneuromech.build.fmu import build_fmus

    irs = {
        "button": button_ir("ToyButton"),
        "no_start": button_ir("NoStartHeight", with_start=False),  # the optional s_finger_start left out
        "no_make": button_ir("NoMake", drop=("x_make",)),
        "x_b_param": button_ir("XbParameter", x_b_as_parameter=True),
        "mm": button_ir("CapInFurlong", units={"s_cap": "furlong"}),  # a unit without a BaseUnit
        "cap_in_s": button_ir("CapInSeconds", units={"s_cap": "s"}),  # a BaseUnit of another quantity
        # the conforming toy in millimetres (its UnitDefinitions say mm = 0.001 m), which the master converts
        "in_mm": mm_button_ir("ToyInMm"),
        "hysteresis": button_ir("BadHysteresis", x_make=1.0e-3, x_break=1.5e-3),
        "nan": nan_ir("NanTank"),
        "nan_button": nan_button_ir("NanButton"),
        # conforming declarations, wrong behaviour (contract.exercise_button)
        "rises": button_ir("CapRises", s_cap_of=lambda s: -s),
        "offset": button_ir("CapOffset", s_cap_of=lambda s: s + 0.002),
        "active_at_rest": button_ir("ActiveAtRest", x_b_of=lambda s: 0.003 - s),
        "never_active": button_ir("NeverActive", x_b_of=lambda s: s),
        "sticky": button_ir("Sticky", k=0.5, d=20.0),
        "heavy": button_ir("Heavy", k=4000.0, d=20.0),  # 8 N to reach its 2 mm make
        # an x_b of another FMI type: a switch contact (Boolean) and an encoder count (Integer)
        "contact": contact_button_ir("ContactButton"),
        "counter": counter_button_ir("CounterButton"),
        "counter_no_make": button_ir("CounterNoMake", x_b_type="Integer", drop=("x_make",)),
        "contact_closed": contact_button_ir("ContactClosed", closes_at=-1.0),  # closed from any travel
        "contact_own_thresholds": button_ir("ContactOwnThresholds", x_b_type="Boolean",
                                            x_b_of=lambda s: ca.if_else(-s >= 2e-3, 1, 0)),
        "press": press_ir("ToyPress"),
        "contact_press": press_ir("ToyContactPress", x_b_type="Boolean"),
        "counter_overflow": button_ir("CounterOverflow", x_b_type="Integer", x_make=1e9, x_break=5e8,
                                      x_b_of=lambda s: -s * 1e12),
        "contact_never": contact_button_ir("ContactNever", closes_at=0.05),  # at 5 cm, past any press
    }
    paths = build_fmus(list(irs.values()), tmp_path_factory.mktemp("toy_fmus"))
    return dict(zip(irs, paths))


@pytest.fixture(scope="session")
def fmu_dir():
    """The project's FMUs, built from the Modelica sources once per source change
    (into $PYNEUROMECH_FMU_DIR if set, else fmus/)."""
    from pyneuromech.paths import ensure_fmus

    return ensure_fmus(progress=lambda s: None)


def pytest_report_header(config):
    import os

    return f"OpenBLAS kernels: {os.environ.get('OPENBLAS_CORETYPE', 'chosen by the CPU')} (pyneuromech: {BLAS_CORETYPE} on x86-64)"
