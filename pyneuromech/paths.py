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


def folder_problem(text: str) -> str | None:
    """Why no folder can be written at ``text`` (a non-empty path), as the rest of a sentence
    whose subject is the folder ("is a file, not a folder; ..."), or None if one can: not a
    file, not under one, not through a link to nothing, and the nearest existing folder
    writable. Found before a training, not after it."""
    if os.path.exists(text) and not os.path.isdir(text):
        return "is a file, not a folder; give a folder to write to"
    here = os.path.abspath(text)
    while not os.path.exists(here):
        if os.path.islink(here):  # a link to nothing: no folder can be made in its place
            return (f"goes through {here}, which is a symbolic link to {os.readlink(here)} and does not exist; "
                    f"remove the link or give another folder")
        here = os.path.dirname(here)
    if not os.path.isdir(here):
        return f"lies under the file {here}, not a directory; give a folder to write to"
    if not os.access(here, os.W_OK | os.X_OK):
        return f"cannot be written: {here} is not writable (permission denied); give a folder you may write to"
    return None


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
