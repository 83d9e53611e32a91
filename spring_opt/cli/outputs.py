"""Output paths checked before any computing, and write failures said in one line.

``check_file`` and ``check_folder`` try the path for real (create and remove a file) rather than
trusting permission bits, which say yes to root everywhere, /proc included.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from ..errors import SpringOptError


def _reason(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def check_file(flag: str, path, suffixes: tuple[str, ...]) -> Path:
    """``path`` for ``flag`` (e.g. --plot): a known suffix, not a folder, in an existing folder, writable."""
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        names = suffixes[0] if len(suffixes) == 1 else f"{', '.join(suffixes[:-1])} or {suffixes[-1]}"
        raise SpringOptError(f"{flag} {path}: use a {names} file name")
    if p.is_dir():
        raise SpringOptError(f"{flag} {path}: is a folder, give a file name")
    if not p.parent.exists():
        raise SpringOptError(f"{flag} {path}: folder {p.parent} does not exist")
    if not p.parent.is_dir():
        raise SpringOptError(f"{flag} {path}: {p.parent} is not a folder")
    try:
        if p.exists():
            with open(p, "r+b"):
                pass
        else:
            with open(p, "xb"):
                pass
            p.unlink()
    except OSError as exc:
        raise SpringOptError(f"{flag} {path}: cannot write there ({_reason(exc)})") from None
    return p


def check_folder(flag: str, path) -> Path:
    """``path`` for ``flag`` (e.g. --out): a folder, or one that can be created; writable. Nothing is
    created: the nearest existing folder above it is tried instead."""
    if not str(path).strip():
        raise SpringOptError(f"{flag} '{path}': empty; give a folder name (e.g. {flag} results)")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise SpringOptError(f"{flag} {path}: exists and is not a folder")
    existing = p
    while not existing.exists():
        if existing.is_symlink():  # dangling: creating the folder would fail with "File exists"
            raise SpringOptError(f"{flag} {path}: {existing} is a symbolic link to {os.readlink(existing)}, "
                                 "which does not exist; create that folder or give another")
        existing = existing.parent
    if not existing.is_dir():
        raise SpringOptError(f"{flag} {path}: {existing} is not a folder")
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as exc:
        raise SpringOptError(f"{flag} {path}: cannot write in {existing} ({_reason(exc)})") from None
    return p


@contextlib.contextmanager
def writing(flag: str, path):
    """An OSError inside the block becomes one line naming ``flag`` and ``path``."""
    try:
        yield
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename and str(exc.filename) != str(path) else ""
        raise SpringOptError(f"{flag} {path}: writing{where} failed ({_reason(exc)})") from None
