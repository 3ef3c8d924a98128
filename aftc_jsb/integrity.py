"""SHA-256 records of data files: taken when a file is written, checked when it is read.

A record is ``{"sha256": <hex digest>, "size": <bytes>}``; it lives in the file's sidecar
(``streams.json`` for ``streams.parquet``) or in a model bundle's ``manifest.json``.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

from aftc_jsb.errors import AftcError

ALGORITHM = "sha256"
_CHUNK = 1 << 20
_HEX = frozenset("0123456789abcdefABCDEF")


def sha256_file(path: str | os.PathLike[str]) -> str:
    """The SHA-256 hex digest of a file's bytes."""
    digest = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            while chunk := fh.read(_CHUNK):
                digest.update(chunk)
    except OSError as exc:
        raise AftcError(f"cannot read {os.fspath(path)}: {exc.strerror}") from None
    return digest.hexdigest()


def file_record(path: str | os.PathLike[str]) -> dict[str, Any]:
    """``{"sha256": ..., "size": ...}`` of a file as it is now."""
    return {"sha256": sha256_file(path), "size": Path(path).stat().st_size}


def is_sha256(value: Any) -> bool:
    """Whether ``value`` is a SHA-256 hex digest: a string of 64 hex digits."""
    return isinstance(value, str) and len(value) == 64 and all(c in _HEX for c in value)


def check_record(record: Any, where: str) -> dict[str, Any]:
    """A well-formed record (a 64-digit hex sha256 and a size), else one AftcError."""
    if not isinstance(record, dict):
        raise AftcError(
            f"{where}: malformed file record {record!r} (need an object with sha256 and size)"
        )
    sha, size = record.get("sha256"), record.get("size")
    if not is_sha256(sha):
        raise AftcError(f"{where}: sha256 must be 64 hex digits (a string), got {sha!r}")
    if isinstance(size, bool) or not isinstance(size, int) or size < 0:
        raise AftcError(f"{where}: size must be a whole number of bytes >= 0, got {size!r}")
    return record


def verify_file(path: str | os.PathLike[str], record: Any, where: str) -> None:
    """Refuse a file whose size or SHA-256 differs from ``record`` (kept in ``where``)."""
    p = Path(path)
    record = check_record(record, where)
    if not p.is_file():
        raise AftcError(f"{p} not found (listed in {where})")
    size = p.stat().st_size
    if size != record["size"]:
        raise AftcError(
            f"{p} is corrupt or was changed: {size} bytes, {where} records {record['size']}"
        )
    got = sha256_file(p)
    if got != record["sha256"]:
        raise AftcError(
            f"{p} is corrupt or was changed: SHA-256 {got[:12]}..., "
            f"{where} records {record['sha256'][:12]}..."
        )
