"""Atomic file writes: a reader never sees half a file, a crash never leaves one for long.

* Temporary files and folders are named ``.<name>.aftc-tmp-<host>-<pid>.<random>``, beside their
  target. A writer that is killed (SIGKILL, power loss) leaves one behind; the next write into
  that folder, or :func:`prepare_output_dir`, removes those of processes on this host that no
  longer exist (:func:`clean_stale_temps`).
* Files are created with the permissions of ``open()``: ``0o666`` less the umask (not the
  ``0o600`` of :func:`tempfile.mkstemp`), so a shared results folder stays readable.
* :func:`prepare_output_dir` / :func:`prepare_output_file` check an output path before any work
  is done (it can be created, it is a folder or a file as expected, it can be written to) and
  fail with a one-line :class:`~aftc_jsb.errors.AftcError` naming the path and the cause.
* :func:`replace_as_set` replaces a set of files in a folder as one: they are written into a
  hidden staging folder inside it, then renamed into place in one step that SIGINT and
  SIGTERM cannot split (deferred until it is done). An interruption while writing leaves the
  previous set untouched; a crash during the renames leaves an ``INCOMPLETE`` marker file.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import socket
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from aftc_jsb.errors import AftcError
from aftc_jsb.interrupts import deferred_signals

TEMP_MARK = ".aftc-tmp-"
INCOMPLETE_MARKER = "INCOMPLETE"
_TEMP_RE = re.compile(r"^\..*\.aftc-tmp-(?P<host>[^/]*)-(?P<pid>\d+)\.[A-Za-z0-9_]+$")
_HOST = re.sub(r"[^A-Za-z0-9.-]", "_", socket.gethostname()) or "host"


def temp_prefix(name: str) -> str:
    """The prefix of this process's temporary files for target ``name``."""
    return f".{name}{TEMP_MARK}{_HOST}-{os.getpid()}."


def current_umask() -> int:
    """The process umask (read from /proc where possible: ``os.umask`` has to set it)."""
    with (
        contextlib.suppress(OSError, ValueError),
        open("/proc/self/status", encoding="ascii") as status,
    ):
        for line in status:
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def honour_umask(path: str | os.PathLike[str], folder: bool = False) -> None:
    """Give ``path`` the mode a plain ``open()`` (``mkdir()``) would have given it."""
    os.chmod(path, (0o777 if folder else 0o666) & ~current_umask())


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def is_stale_temp(name: str) -> bool:
    """Whether ``name`` is a temporary of ours left by a process of this host that is gone."""
    match = _TEMP_RE.match(name)
    return match is not None and match["host"] == _HOST and not _pid_alive(int(match["pid"]))


def clean_stale_temps(folder: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporary files and folders of dead writers in ``folder``; returns them."""
    removed: list[Path] = []
    try:
        entries = [e for e in os.scandir(folder) if TEMP_MARK in e.name]
    except OSError:
        return removed
    for entry in entries:
        if not is_stale_temp(entry.name):
            continue
        path = Path(entry.path)
        with contextlib.suppress(OSError):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(path)
            else:
                path.unlink()
            removed.append(path)
    return removed


# ---------------------------------------------------------------------------------------------
# output paths, checked before the work


def _cause(exc: OSError) -> str:
    return exc.strerror or " ".join(str(exc).split()) or type(exc).__name__


def _blocking_file(path: Path) -> Path | None:
    """The first ancestor of ``path`` (or ``path``) that exists and is not a folder."""
    for p in [*reversed(path.parents), path]:
        if p.exists() and not p.is_dir():
            return p
    return None


def _prepare_dir(path: Path, label: str) -> None:
    if path.exists() and not path.is_dir():
        raise AftcError(f"{label}: {path} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        blocker = _blocking_file(path)
        raise AftcError(f"{label}: {blocker or path} is a file, not a folder") from None
    except OSError as exc:
        raise AftcError(f"{label}: cannot create {path}: {_cause(exc)}") from None
    try:  # a probe: permissions, a read-only mount, a full disk of inodes
        fd, probe = tempfile.mkstemp(prefix=temp_prefix("probe"), dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise AftcError(f"{label}: cannot write in {path}: {_cause(exc)}") from None
    clean_stale_temps(path)


def prepare_output_dir(
    path: str | os.PathLike[str], files: Iterable[str] = (), what: str = "output folder"
) -> Path:
    """Create the output folder ``path`` (and its parents) and check that it can be written to
    and that none of ``files`` inside it is a folder; fails with a one-line AftcError."""
    folder = Path(path)
    label = f"{what} {folder}"
    _prepare_dir(folder, label)
    for name in files:
        if (folder / name).is_dir():
            raise AftcError(f"{label}: {folder / name} is a folder, where a file is written")
    return folder


def prepare_output_file(path: str | os.PathLike[str], what: str = "output file") -> Path:
    """Check that the file ``path`` can be written (atomically): it is not a folder or a special
    file, its folder exists (created if needed) and is writable. The file is not created."""
    target = Path(path)
    label = f"{what} {target}"
    if target.is_dir():
        raise AftcError(f"{label}: is a folder, expected a file")
    if target.exists() and not target.is_file():
        raise AftcError(f"{label}: exists and is not a regular file")
    _prepare_dir(target.parent, label)
    return target


# ---------------------------------------------------------------------------------------------
# writing


def write_atomic(path: str | os.PathLike[str], writer: Callable[[Path], object]) -> Path:
    """Call ``writer(tmp)`` on a temporary file beside ``path``, then rename it into place."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    clean_stale_temps(target.parent)
    fd, tmp_name = tempfile.mkstemp(prefix=temp_prefix(target.name), dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        writer(tmp)
        honour_umask(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` atomically."""
    return write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_json_atomic(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON to ``path`` atomically (NaN refused: it is not JSON)."""
    text = json.dumps(obj, indent=2, allow_nan=False) + "\n"
    return write_text_atomic(path, text)


@contextlib.contextmanager
def replace_as_set(folder: str | os.PathLike[str], retire: Iterable[str] = ()) -> Iterator[Path]:
    """Yield a staging folder; write the new set of files there. On a normal exit they replace
    the files of the same names in ``folder`` as one set, and the names in ``retire`` that the
    new set does not have are removed (a stale file of the previous set). On an exception
    (an interrupt) nothing in ``folder`` changes and the staging folder is removed.

    The commit is: write ``INCOMPLETE``, rename each file into place, remove the retired ones,
    remove ``INCOMPLETE``, with SIGINT/SIGTERM deferred until the end. Only a crash there leaves
    the marker (and the staging folder, cleaned later as a stale temporary)."""
    target = prepare_output_dir(folder)
    stage = Path(tempfile.mkdtemp(prefix=temp_prefix("outputs"), dir=target))
    try:
        yield stage
        with deferred_signals():
            _commit(stage, target, set(retire))
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _commit(stage: Path, target: Path, retire: set[str]) -> None:
    """Move every file of ``stage`` into ``target`` under the INCOMPLETE marker."""
    staged = sorted(p.name for p in stage.iterdir() if TEMP_MARK not in p.name)
    marker = target / INCOMPLETE_MARKER
    write_text_atomic(
        marker,
        f"outputs being replaced by process {os.getpid()} on {_HOST} at "
        f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}; if this file stays, the files here are "
        "not one complete set\n",
    )
    for name in staged:
        os.replace(stage / name, target / name)
    for name in retire.difference(staged):
        with contextlib.suppress(FileNotFoundError, IsADirectoryError):
            (target / name).unlink()
    marker.unlink()
