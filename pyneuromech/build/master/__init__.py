"""The coupled press's inner loop in C (`pnm_master.c`), built with gcc beside the FMUs.

`cosim.CoupledPress` runs it when `pnm_master.so` lies beside the Finger FMU (the FMU build
puts it there) and falls back to its Python loop otherwise: the same FMI calls with the same
values, bit for bit (tests/test_physics.py checks it on every button).
"""
from __future__ import annotations

import subprocess
from pathlib import Path

from ..errors import BuildError

SOURCE = Path(__file__).with_name("pnm_master.c")
LIBRARY = "pnm_master.so"
# -ffp-contract=off: no fused multiply-add, so every value is the Python loop's, bit for bit
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-fPIC", "-shared", "-fvisibility=hidden",
          "-ffp-contract=off"]


def build_master(out_dir: Path) -> Path:
    """Compile pnm_master.c into out_dir/pnm_master.so (written whole, then renamed)."""
    out = Path(out_dir) / LIBRARY
    tmp = out.with_name(f".{LIBRARY}.tmp")
    try:
        r = subprocess.run(["gcc", *CFLAGS, "-o", str(tmp), str(SOURCE)], capture_output=True, text=True)
    except OSError as exc:
        raise BuildError(f"pnm_master: cannot run gcc: {exc}") from exc
    if r.returncode != 0:
        first = [ln for ln in (r.stderr or r.stdout).splitlines() if ln.strip()]
        raise BuildError(f"pnm_master: gcc failed (exit {r.returncode}):\n" + "\n".join(first[:10]))
    tmp.replace(out)
    return out


__all__ = ["build_master", "LIBRARY"]
