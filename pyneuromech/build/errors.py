"""Errors of the build step."""
from __future__ import annotations


class BuildError(Exception):
    """A Modelica model cannot be built into an explicit ODE / FMU.

    The message names the construct and, where it can be located, ``file:line``.
    """
