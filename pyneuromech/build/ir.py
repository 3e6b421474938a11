"""The model form shared by the Modelica front end and the FMU generator.

The front end (``frontend.py``) turns a flattened Modelica model into a :class:`ModelIR`;
the generator (``fmu.py``) turns a :class:`ModelIR` into an FMI 2.0 co-simulation FMU.
Nothing else couples the two halves of the build.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca


@dataclass
class Variable:
    """One scalar model variable, named by its Modelica path (``finger.s``)."""

    name: str
    description: str = ""
    unit: str = ""
    start: float | None = None
    min: float | None = None  # declared bounds (Modelica min/max attributes), None: unbounded
    max: float | None = None
    type: str = "Real"  # FMI type of a parameter or output: "Real", "Integer" or "Boolean" (a double inside)


@dataclass
class ModelIR:
    """An explicit ODE with outputs: ``der(x) = f_ode(t, x, u, p)``, ``y = f_out(t, x, u, p)``.

    - ``f_ode(t, x, u, p) -> xdot`` (time a scalar, the rest dense column vectors, lengths
      len(states) etc.); a time-invariant model may leave time out: ``f_ode(x, u, p)``
    - ``f_out(t, x, u, p) -> y``: the values of ``outputs`` followed by ``locals`` (or
      ``f_out(x, u, p)``, as ``f_ode``)
    - ``f_init(p) -> x0``: initial states from parameter values (start expressions)
    Parameter defaults are ``Variable.start``; inputs' start values are used until set.
    """

    name: str  # full Modelica class name, e.g. "NeuroMechanic.Examples.LinearPress"
    identifier: str  # model identifier / FMU file stem, e.g. "LinearPress"
    description: str
    states: list[Variable]
    inputs: list[Variable]
    outputs: list[Variable]
    parameters: list[Variable]
    f_ode: ca.Function
    f_out: ca.Function
    f_init: ca.Function
    locals: list[Variable] = field(default_factory=list)
    source_files: list[str] = field(default_factory=list)
    # the model's experiment annotation as FMI DefaultExperiment attributes (startTime,
    # stopTime, tolerance, stepSize); {}: none
    experiment: dict[str, float] = field(default_factory=dict)
