"""What `sphere-tools` exits with, the scheme `sphere` uses too (README, "Exit codes"):

0 done; 1 the checks failed (thresholds, a regression, a default off the Pareto front); 2 bad input or usage,
with one line naming the file, argument or field; 101 an internal error (a bug: the line says so, and the
traceback follows). A user's mistake never gets a traceback."""

import os
from pathlib import Path

OK, CHECKS_FAILED, BAD_INPUT, INTERNAL = 0, 1, 2, 101


class UserError(Exception):
    """A user's mistake (a missing file, a wrong size, an unknown name): one line, exit 2."""


def input_file(path, what: str) -> Path:
    """`path` as a Path if it is a readable file, else a UserError naming it and `what` it should be."""
    p = Path(path)
    if not p.exists():
        raise UserError(f"{what} {p}: no such file")
    if not p.is_file():
        raise UserError(f"{what} {p}: not a file")
    try:
        with p.open("rb"):
            pass
    except OSError as e:
        raise UserError(f"{what} {p}: cannot read it ({e.strerror})") from None
    return p


def output_path(path, what: str, suffixes: tuple[str, ...] = ()) -> Path:
    """`path` as a Path if a file can be written there (its extension one of `suffixes` when given; its folder
    writable, made if missing), checked before any work so that a long run does not fail at its end."""
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise UserError(f"{what} {p}: expected a {' or '.join(suffixes)} file name")
    if p.is_dir():
        raise UserError(f"{what} {p}: is a folder, not a file name")
    _writable_folder(p.parent, what, p)
    p.parent.mkdir(parents=True, exist_ok=True)
    return p


def output_folder(path, what: str) -> Path:
    """`path` as a Path if it is or can be made a writable folder (its parent exists)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UserError(f"{what} {p}: exists and is not a folder")
    _writable_folder(p if p.exists() else p.parent, what, p)
    return p


def _writable_folder(folder: Path, what: str, p: Path) -> None:
    probe = folder
    while not probe.exists():  # a folder the tool will create: its nearest existing parent must be writable
        probe = probe.parent
    if not probe.is_dir():
        raise UserError(f"{what} {p}: {probe} is not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise UserError(f"{what} {p}: {probe} is not writable")
