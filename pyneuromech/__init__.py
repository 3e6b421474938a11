"""pyneuromech: neuromechanical simulation of a button press (Oulasvirta, Kim & Lee, CHI 2018).

One-call functions: `simulate_press`, `train` and `model_parameters` (what
``Settings.model`` may set; `pyneuromech.protocol`); `table2`, `compare` and `sweep`
(`pyneuromech.experiments`; `Design` a design of a comparison, ``Design("tactile")`` the
tactile button, and `designs_of` designs read from text as ``pyneuromech compare`` reads them);
`compare_seeds` and `sweep_seeds` (over several seeds, paired differences;
`pyneuromech.seeds`); and
`build_button` (a button of your own in Modelica -> an FMU; `pyneuromech.build.all`);
`animate_press` (a press as an animated GIF; `pyneuromech.animation`) and `recorded_press`
(a test press of a finished run, read back).
"""
__version__ = "0.1.0"

import os as _os
import platform as _platform

#: OpenBLAS chooses its kernels by the CPU it finds (Haswell's on AVX2 machines, SkylakeX's on
#: AVX-512 ones), and the learner's GP fits round differently under each: one seed's learner
#: path, and so its Table 2, would differ from one machine to the next (seed 1's linear error
#: was 70 ms under one, 47 ms under the other). On x86-64 every run takes the AVX2 kernels,
#: which every x86-64 machine of this decade has, so that a seed gives the same results bit
#: for bit on any of them. It must be set before numpy loads OpenBLAS, i.e. before numpy is
#: first imported; an OPENBLAS_CORETYPE of your own is kept.
BLAS_CORETYPE = "Haswell"
#: True when this import chose the kernels (x86-64, no OPENBLAS_CORETYPE of the user's):
#: `optimizer.blas_problem` then says so if numpy had loaded OpenBLAS before it.
BLAS_PINNED = _platform.machine().lower() in ("x86_64", "amd64") and "OPENBLAS_CORETYPE" not in _os.environ
if BLAS_PINNED:
    _os.environ["OPENBLAS_CORETYPE"] = BLAS_CORETYPE


def _line_buffered() -> None:
    """Flush stdout and stderr at every newline (the command line, and each worker of a
    parallel table): progress shows at once through a pipe or in a log file, and each line is
    one write, so the lines of two jobs never merge (a pipe takes writes up to 4 KiB whole)."""
    import sys

    for stream in (sys.stdout, sys.stderr):
        try:
            stream.reconfigure(line_buffering=True)
        except (AttributeError, ValueError, OSError):  # replaced streams (pytest capture, ...)
            pass


def __getattr__(name):  # lazy: importing the package must not load fmpy/skopt
    if name in {"simulate_press", "train", "model_parameters", "Settings", "recorded_press"}:
        from . import protocol

        return getattr(protocol, name)
    if name in {"table2", "compare", "sweep", "Design", "designs_of"}:
        from . import experiments

        return getattr(experiments, name)
    if name in {"compare_seeds", "sweep_seeds"}:
        from . import seeds

        return getattr(seeds, name)
    if name == "animate_press":
        from . import animation

        return animation.animate_press
    if name == "build_button":
        from .build import all as build

        return build.build_button
    raise AttributeError(name)
