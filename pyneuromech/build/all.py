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
              progress=print) -> list[Path]:
    """Build ``models`` (default: every FMU of the project) into ``out_dir``; ``extra`` .mo
    files join the package (a user's own models); ``master``: also the coupled loop in C."""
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
        paths = list(pool.map(lambda ir: build_fmu(ir, out_dir), irs))
    for p in paths:
        progress(f"  built {p}")
    if master:
        from .master import build_master

        progress(f"  built {build_master(out_dir)} (the coupled press's loop in C)")
    progress(f"built {len(paths)} FMUs in {time.perf_counter() - t0:.1f} s into {out_dir}")
    return paths


__all__ = ["build_all", "BuildError"]
