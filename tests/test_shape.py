"""table2_shape: the paper's Table 2 findings checked on a table (experiments.SHAPE)."""
from __future__ import annotations

import copy
import math

import pytest

from pyneuromech.experiments import PAPER_TABLE2, SHAPE, table2_shape


def holds(rows):
    return [c["holds"] for c in table2_shape(rows)]


def test_the_papers_own_table_reproduces_every_finding():
    shape = table2_shape(PAPER_TABLE2)
    assert [c["finding"] for c in shape] == [name for name, _, _ in SHAPE]
    assert all(c["holds"] is True for c in shape)
    assert all(c["ours"] == c["paper"] for c in shape)  # the paper's numbers, written as ours are


@pytest.mark.parametrize("button,metric,value,broken", [
    ("midair", "perceptual_error_ms", 60.0, 0),        # largest, but not by far (60 < 1.5 x 47)
    ("linear", "activation_success", 0.50, 1),         # linear below mid-air's 54 %
    ("tactile", "perceptual_error_sd_ms", 80.0, 2),    # above touch's 76 ms
    ("tactile", "perceptual_error_ms", 50.0, 3),       # above linear's 47 ms
    ("touch", "peak_muscle_force_n", 3.2, 4),          # out of 1-3 N, still above linear and tactile
    ("linear", "peak_muscle_force_n", 2.7, 5),         # in range, above touch's 2.60 N
])
def test_each_finding_turns_on_its_own_numbers(button, metric, value, broken):
    rows = copy.deepcopy(PAPER_TABLE2)
    rows[button][metric] = value
    want = [True] * len(SHAPE)
    want[broken] = False
    assert holds(rows) == want


def test_a_missing_button_or_measure_is_not_judged():
    rows = {b: dict(r) for b, r in PAPER_TABLE2.items() if b != "midair"}
    assert holds(rows) == [None] * len(SHAPE)  # each compares all four buttons
    rows = copy.deepcopy(PAPER_TABLE2)
    rows["touch"]["perceptual_error_sd_ms"] = math.nan  # no touch press had a p-center
    assert holds(rows) == [True, True, None, True, True, True]
