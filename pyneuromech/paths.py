"""Where the Modelica sources and the built FMUs live, and building them on first use."""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MODELICA_DIR = ROOT / "modelica"
BUILD_SOURCES = Path(__file__).resolve().parent / "build"
#: A scratch folder the supervising `pyneuromech` process makes for its child and removes when
#: the child ends, so FMU extractions go even when the child (or a --jobs worker) dies in
#: native code; `fmi` extracts into it when it is set.
TMP_ENV = "PYNEUROMECH_TMP"


def fmu_dir() -> Path:
    """The folder of built FMUs: $PYNEUROMECH_FMU_DIR, else the repository's fmus/."""
    return Path(os.environ.get("PYNEUROMECH_FMU_DIR", ROOT / "fmus"))


def sources_digest() -> str:
    """A hash of everything an FMU is built from (Modelica, build code, C runtime)."""
    h = hashlib.sha256()
    files = sorted(MODELICA_DIR.rglob("*.mo")) + sorted(MODELICA_DIR.rglob("package.order"))
    files += sorted(p for p in BUILD_SOURCES.rglob("*") if p.suffix in {".py", ".c", ".h"})
    for p in files:
        h.update(str(p.relative_to(ROOT)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def ensure_fmus(progress=print) -> Path:
    """Build the FMU set unless fmus/ already holds a build of the current sources.

    With PYNEUROMECH_NO_BUILD=1 the FMUs found in the folder are used as they are."""
    out = fmu_dir()
    if os.environ.get("PYNEUROMECH_NO_BUILD") == "1":
        if not any(out.glob("*.fmu")):
            from .fmi import FMUError

            raise FMUError(f"PYNEUROMECH_NO_BUILD=1 but {out} holds no FMUs; run 'pyneuromech build-fmus'")
        return out
    stamp = out / ".stamp"
    digest = sources_digest()
    if stamp.is_file() and stamp.read_text().strip() == digest:
        return out
    import fcntl

    from .build.all import build_all

    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = open(out / ".lock", "w")
    except OSError as exc:
        from .build.errors import BuildError

        raise BuildError(f"the FMUs must be (re)built into {out}, which cannot be written "
                         f"({exc.strerror or exc}); set PYNEUROMECH_FMU_DIR to a writable folder") from None
    with lock:  # one build at a time (parallel workers, two shells)
        fcntl.flock(lock, fcntl.LOCK_EX)
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return out  # another process built it while this one waited
        build_all(out, progress=progress)
        stamp.write_text(digest + "\n")
    return out


def fmu_path(identifier: str) -> Path:
    return ensure_fmus() / f"{identifier}.fmu"
