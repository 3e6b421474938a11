"""docs/readings.py, the readings experiment of DESIGN.md section 7: each reading must be a
valid set of --set assignments that changes what it says it changes, before its minutes of
training are spent."""
from __future__ import annotations

import importlib.util
from pathlib import Path

from pyneuromech.protocol import BUTTONS, Settings, check_model_parameters

ROOT = Path(__file__).resolve().parent.parent


def _readings():
    spec = importlib.util.spec_from_file_location("readings", ROOT / "docs" / "readings.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.READINGS


def test_every_reading_parses_to_settings_of_its_own(fmu_dir):
    readings = _readings()
    assert readings[0][:2] == ("default", ())
    seen = {Settings()}
    for name, sets, what, *only in readings[1:]:
        st = Settings.from_assignments(list(sets))
        assert st not in seen, f"{name}: the same settings as an earlier reading"
        seen.add(st)
        assert what and all(b in BUTTONS for b in (only[0] if only else ()))
        for b in (only[0] if only else BUTTONS):
            check_model_parameters(b, st)  # a model.NAME the button lacks fails here, not after training
