"""Small helpers shared by the command-line tools: one-line errors and non-zero exits."""

from __future__ import annotations

import argparse
import math
import os
import sys


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a one-line error and exit code 2 for unknown flags and bad values."""

    def error(self, message: str) -> None:  # type: ignore[override]
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        sys.exit(2)


def fail(prog: str, message: str, code: int = 2) -> int:
    print(f"{prog}: error: {message}", file=sys.stderr)
    return code


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0 or v != v or v == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text}")
    return v


def non_negative_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (v >= 0 and math.isfinite(v)):
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text}")
    return v


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {v}")
    return v


def non_negative_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


class InjectedFault(RuntimeError):
    """Raised on purpose by `--raise-at-tick` (fault injection: a process that dies of an exception)."""


def write_json_atomic(path: str, data: object) -> None:
    """Write JSON so a reader never sees a half-written file."""
    import json
    import os

    tmp = path + ".tmp"
    with open(tmp, "w") as fh:
        json.dump(data, fh, indent=1)
    os.replace(tmp, path)


def run_folder(out: str, match_id: str) -> str:
    """The folder of one match's logs: `out/<match_id>`, or `out` itself when it is named so."""
    return out if os.path.basename(os.path.normpath(out)) == match_id else os.path.join(out, match_id)


def check_writable_dir(path: str) -> None:
    """`path` is (or can be made) a folder this process can write files in; ValueError naming the
    problem otherwise. Creates the folder."""
    probe = path
    while probe and not os.path.exists(probe):
        parent = os.path.dirname(probe)
        if parent == probe:
            break
        probe = parent
    if probe and os.path.exists(probe) and not os.path.isdir(probe):
        raise ValueError(f"{probe} is a file, not a folder")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"cannot create the folder {path}: {exc.strerror}") from None
    test = os.path.join(path, f".write-test-{os.getpid()}")
    try:
        with open(test, "wb") as fh:
            fh.write(b"x")
        os.remove(test)
    except OSError as exc:
        raise ValueError(f"cannot write in the folder {path}: {exc.strerror}") from None


def prepare_out_dir(out: str, match_id: str) -> str:
    """The match's run folder, created and checked writable (ValueError naming the problem)."""
    path = run_folder(out, match_id)
    check_writable_dir(path)
    return path


def die_with_parent(parent_pid: int | None = None) -> None:
    """Ask Linux to send this process SIGTERM when its parent exits (prctl PR_SET_PDEATHSIG), so a
    process started by a launcher never outlives it; exits at once if the parent is already
    gone. Does nothing on other systems."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    pr_set_pdeathsig = 1
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(pr_set_pdeathsig, int(signal.SIGTERM), 0, 0, 0)
    except (OSError, AttributeError):
        return
    if parent_pid is not None and os.getppid() != parent_pid:
        os._exit(1)
