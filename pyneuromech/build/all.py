"""Build the whole FMU set: front end for each model, then C generation and gcc in parallel."""
from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from .errors import BuildError
from .frontend import load_model
from .models import FMU_MODELS


def build_all(out_dir: Path, models: list[str] | None = None, *, jobs: int | None = None,
              modelica_dir: Path | None = None, extra: tuple[Path, ...] = (), master: bool = True,
              fmi_version: str = "2.0", fmi_type: str = "cs", progress=print) -> list[Path]:
    """Build ``models`` (default: every FMU of the project) into ``out_dir``; ``extra`` .mo
    files join the package (a user's own models); ``master``: also the coupled loop in C;
    ``fmi_version``: "2.0" or "3.0"; ``fmi_type``: "cs" (co-simulation), "me" (model exchange)
    or "me_cs" (both; fmu.FMI_TYPES), in either version."""
    from ..paths import MODELICA_DIR
    from .fmu import build_fmu

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    models = list(models or FMU_MODELS)
    t0 = time.perf_counter()
    irs = []
    for name in models:
        irs.append(load_model(name, Path(modelica_dir or MODELICA_DIR), tuple(extra)))
        progress(f"  flattened {name}")
    jobs = jobs or max(1, min(len(irs), os.cpu_count() or 1))
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        paths = list(pool.map(lambda ir: build_fmu(ir, out_dir, fmi_version=fmi_version, fmi_type=fmi_type), irs))
    for p in paths:
        progress(f"  built {p}")
    if master:
        from .master import build_master

        progress(f"  built {build_master(out_dir)} (the coupled press's loop in C)")
    progress(f"built {len(paths)} FMUs in {time.perf_counter() - t0:.1f} s into {out_dir}")
    return paths


def build_model(files, cls: str | None = None, out: Path | None = None, *, fmi_version: str = "2.0",
                fmi_type: str = "cs", progress=print) -> Path:
    """A model of the user's own (a button, or a whole press model), in the Modelica ``files``
    (which may use the NeuroMechanic package's classes), built into ``out/<Identifier>.fmu``
    (default: beside the first file) as an FMI ``fmi_version`` ("2.0" or "3.0") co-simulation
    FMU (``fmi_type`` "me": model exchange, "me_cs": both). ``cls``: its class; default the one
    non-partial model the files define. With no files, ``cls`` is a class of the package itself
    (``NeuroMechanic.Examples.PressLinearSwitch``, say) and ``out`` defaults to the current
    folder. Check a button with `contract.exercise_button` (the CLI's build-button
    does), a press model with `contract.check_press` (build-press)."""
    from ..paths import MODELICA_DIR, fmu_dir
    from .frontend import classes_in
    from .models import identifier

    files = [Path(f) for f in files]
    if files:
        cls, named = _file_class(files, cls)
    else:  # a class of the NeuroMechanic package itself (an Example, say)
        cls = _package_class(cls, classes_in(sorted(Path(MODELICA_DIR).rglob("*.mo"))))
        named = "the NeuroMechanic package"
    out = Path(out) if out is not None else files[0].parent if files else Path.cwd()
    if out.exists() and not out.is_dir():
        raise BuildError(f"--out {out}: a file, not a folder; give the folder to write the FMU to")
    ident = identifier(cls)
    if ident in {identifier(m) for m in FMU_MODELS} and out.resolve() == fmu_dir().resolve():
        raise BuildError(f"{out / (ident + '.fmu')} is one of the project's own FMUs, which build-fmus "
                         f"builds; rename the class or give another --out")
    progress(f"building {cls} from {named}")
    return build_all(out, [cls], extra=tuple(files), master=False, jobs=1, fmi_version=fmi_version,
                     fmi_type=fmi_type, progress=progress)[0]


def _file_class(files: list[Path], cls: str | None) -> tuple[str, str]:
    """(the class to build, the files' names) of a model in the user's ``files``."""
    from .frontend import classes_in

    for f in files:
        if f.is_dir():
            raise BuildError(f"{f}: a folder; give the .mo file that defines the model")
        if not f.is_file():
            raise BuildError(f"{f}: no such Modelica file; check the path")
        if f.suffix != ".mo":
            raise BuildError(f"{f}: not a Modelica file (.mo); give the .mo file that defines the model")
    found = classes_in(files)
    models = [n for n, kind, partial in found if kind in ("model", "block") and not partial]
    named = ", ".join(map(str, files))
    if cls is not None:
        kinds = {n: kind for n, kind, _ in found}
        if cls not in kinds:
            raise BuildError(f"--class {cls}: not defined in {named} (it defines {', '.join(models) or 'no model'}); "
                             f"give a class of these files")
        if cls not in models:
            raise BuildError(f"--class {cls}: a {'partial ' if kinds[cls] in ('model', 'block') else ''}"
                             f"{kinds[cls]}, not a model to build; give one of {', '.join(models) or 'its models'}")
    elif len(models) == 1:
        cls = models[0]
    elif not models:
        raise BuildError(f"{named} define{'s' if len(files) == 1 else ''} no model to build; write it as "
                         f"a model (see tests/data/MyButtons.mo)")
    else:
        raise BuildError(f"{named} define{'s' if len(files) == 1 else ''} {len(models)} models "
                         f"({', '.join(models) or 'none'}); name the one to build with --class")
    return cls, f"{named} (with the NeuroMechanic package)"


def _package_class(cls: str | None, found) -> str:
    """``cls``, checked to be a model of the package (``found``: its classes_in)."""
    examples = sorted((n for n, kind, partial in found if n.startswith("NeuroMechanic.Examples.Press")
                       and kind in ("model", "block") and not partial), key=lambda n: "Linear" not in n)
    if cls is None:
        raise BuildError(f"no Modelica file given; give the .mo file that defines the model, or --class "
                         f"NAME of a NeuroMechanic class (its examples: {', '.join(examples)})")
    kinds = {n: (kind, partial) for n, kind, partial in found}
    if cls not in kinds:
        raise BuildError(f"--class {cls}: not a class of the NeuroMechanic package; give its full name "
                         f"(e.g. {examples[0]}) or the .mo file that defines it")
    kind, partial = kinds[cls]
    if kind not in ("model", "block") or partial:
        raise BuildError(f"--class {cls}: a {'partial ' if partial else ''}{kind}, not a model to build; "
                         f"give a model such as {examples[0]}")
    return cls


#: the name the CLI's build-button and the package export
build_button = build_model

__all__ = ["build_all", "build_model", "build_button", "BuildError"]
