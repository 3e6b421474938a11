"""The Modelica classes the build exports as FMUs (identifier = last path component)."""
from __future__ import annotations

FMU_MODELS = [
    "NeuroMechanic.FMUs.Finger",
    "NeuroMechanic.FMUs.HillMuscle",
    "NeuroMechanic.FMUs.LinearButton",
    "NeuroMechanic.FMUs.TactileButton",
    "NeuroMechanic.FMUs.TouchButton",
    "NeuroMechanic.FMUs.MidAirButton",
    "NeuroMechanic.Examples.LinearPress",
    "NeuroMechanic.Examples.TactilePress",
    "NeuroMechanic.Examples.TouchPress",
    "NeuroMechanic.Examples.MidAirPress",
]

BUTTON_MODELS = [m for m in FMU_MODELS if m.endswith("Button")]
PRESS_MODELS = [m for m in FMU_MODELS if m.endswith("Press")]


def identifier(class_name: str) -> str:
    """FMU model identifier / file stem of a Modelica class: its last path component."""
    return class_name.rsplit(".", 1)[-1]
