"""The coupled press's inner loop in C (`pnm_master.c`), built with gcc beside the FMUs.

`cosim.CoupledPress` runs it when `pnm_master.so` lies beside the Finger FMU (the FMU build
puts it there) and falls back to its Python loop otherwise: the same FMI calls with the same
values, bit for bit (tests/test_physics.py checks it on every button).
"""
from __future__ import annotations

from pathlib import Path

from ..fmu import CFLAGS as FMU_CFLAGS
from ..fmu import run_gcc

SOURCE = Path(__file__).with_name("pnm_master.c")
LIBRARY = "pnm_master.so"
# the FMUs' flags, and -ffp-contract=off: no fused multiply-add, so every value is the
# Python loop's, bit for bit
CFLAGS = [*FMU_CFLAGS, "-ffp-contract=off"]


def build_master(out_dir: Path) -> Path:
    """Compile pnm_master.c into out_dir/pnm_master.so (written whole, then renamed)."""
    out = Path(out_dir) / LIBRARY
    tmp = out.with_name(f".{LIBRARY}.tmp")
    run_gcc("pnm_master", [*CFLAGS, "-o", str(tmp), str(SOURCE)])
    tmp.replace(out)
    return out


__all__ = ["build_master", "LIBRARY"]
