"""A model bundle's ``manifest.json``: every file's SHA-256, size and what it was derived from.

Format (``MANIFEST_FORMAT``)::

    {
      "format": "aftc-jsb model bundle manifest 1",
      "algorithm": "sha256",
      "streams_sha256": "<sha256 of streams/streams.parquet>",
      "files": {
        "trim_point.json": {"sha256": "...", "size": 4242, "derived_from": {}},
        "streams/streams.parquet": {..., "derived_from": {"trim_point.json": "<sha256>"}},
        "gains/K_t_Q10_R1.json": {..., "derived_from": {"streams/streams.parquet": "<sha256>"}},
        ...
      }
    }

``derived_from`` maps each input file to its SHA-256 when the file was made from it, so a
bundle mixing new streams with gains learned from old ones is refused on opening. A bundle
is built in a new hidden folder beside its target and renamed into place whole
(:func:`staged`). ``python -m aftc_jsb.learning.manifest DIR`` (re)builds the manifest of a
bundle whose files are trusted as they are (bundles made before manifests existed).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from aftc_jsb.atomic import honour_umask, temp_prefix, write_json_atomic
from aftc_jsb.errors import AftcError
from aftc_jsb.integrity import ALGORITHM, check_record, file_record, is_sha256, verify_file
from aftc_jsb.sysid.streams import SIDECAR_FILE, STREAMS_FILE, record_parquet_hash

MANIFEST_FILE = "manifest.json"
MANIFEST_FORMAT = "aftc-jsb model bundle manifest 1"
TRIM = "trim_point.json"
JACOBIAN = "linear_model_jacobian.json"
IDENTIFIED = "linear_model_identified.json"
STREAMS = f"streams/{STREAMS_FILE}"
SIDECAR = f"streams/{SIDECAR_FILE}"
GAINS_DIR = "gains"
# what each file of the layout is made from (gains/*.json: from the streams)
DERIVED_FROM: dict[str, tuple[str, ...]] = {
    TRIM: (),
    STREAMS: (TRIM,),
    SIDECAR: (TRIM, STREAMS),
    JACOBIAN: (TRIM,),
    IDENTIFIED: (STREAMS,),
    "linear_model.json": (JACOBIAN, IDENTIFIED),
    "identification.json": (JACOBIAN, IDENTIFIED),
    "identification.png": (JACOBIAN, IDENTIFIED),
}
REBUILD_HINT = "python -m aftc_jsb.learning.manifest"


def _inputs_of(rel: str) -> tuple[str, ...]:
    if rel.startswith(f"{GAINS_DIR}/"):
        return (STREAMS,)
    return DERIVED_FROM.get(rel, ())


def _bundle_files(directory: Path) -> list[str]:
    """Every non-hidden file of the bundle but the manifest, as sorted POSIX paths."""
    out = []
    for p in directory.rglob("*"):
        rel = p.relative_to(directory)
        if p.is_file() and not any(part.startswith(".") for part in rel.parts):
            out.append(rel.as_posix())
    return sorted(r for r in out if r != MANIFEST_FILE)


def build_manifest(directory: str | os.PathLike[str]) -> dict[str, Any]:
    """The manifest of a bundle's files as they are now (the streams' sidecar gets its hash).

    Refuses a gain that records having been learned from other streams than the bundle's.
    """
    d = Path(directory)
    if not (d / TRIM).is_file() or not (d / STREAMS).is_file():
        raise AftcError(f"{d} is not a model bundle (it needs {TRIM} and {STREAMS})")
    record_parquet_hash(d / "streams")
    records = {rel: file_record(d / rel) for rel in _bundle_files(d)}
    records = {r: rec for r, rec in records.items() if set(_inputs_of(r)) <= set(records)}
    streams_sha = records[STREAMS]["sha256"]
    for rel in records:
        if rel.startswith(f"{GAINS_DIR}/"):
            _check_learned_from(d / rel, streams_sha)
    files = {
        rel: {**rec, "derived_from": {i: records[i]["sha256"] for i in _inputs_of(rel)}}
        for rel, rec in records.items()
    }
    return {
        "format": MANIFEST_FORMAT,
        "algorithm": ALGORITHM,
        "streams_sha256": streams_sha,
        "files": files,
    }


def _check_learned_from(path: Path, streams_sha: str) -> None:
    try:
        prov = json.loads(path.read_text(encoding="utf-8")).get("provenance") or {}
    except (OSError, ValueError, AttributeError):
        raise AftcError(f"{path} is not a learned K_t (JSON object)") from None
    learned = prov.get("streams_sha256") if isinstance(prov, dict) else None
    if learned is not None and not is_sha256(learned):
        raise AftcError(f"{path}: provenance.streams_sha256 must be 64 hex digits, got {learned!r}")
    if learned is not None and learned != streams_sha:
        raise AftcError(
            f"{path} was learned from other streams (SHA-256 {learned[:12]}...) than the "
            f"bundle's {STREAMS} ({streams_sha[:12]}...): re-learn it"
        )


def write_manifest(directory: str | os.PathLike[str]) -> Path:
    """(Re)build and write ``manifest.json`` of a bundle from its files as they are."""
    d = Path(directory)
    return write_json_atomic(d / MANIFEST_FILE, build_manifest(d))


def read_manifest(directory: str | os.PathLike[str]) -> dict[str, Any]:
    """A bundle's manifest, checked for form and for files derived from other files' versions.

    A bundle without one (made before manifests existed) is refused, with how to fix it.
    """
    d = Path(directory)
    path = d / MANIFEST_FILE
    if not path.is_file():
        raise AftcError(
            f"model bundle {d} has no {MANIFEST_FILE} (made before files were checksummed): "
            f"rebuild it with 'aftc-jsb pipeline --bundle {d} --no-run', or record its files "
            f"as they are with '{REBUILD_HINT} {d}'"
        )
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise AftcError(f"cannot read {path}: {exc}") from None
    if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT:
        raise AftcError(f"{path} is not a bundle manifest (format {MANIFEST_FORMAT!r})")
    files = _checked_files(manifest, path)
    for rel, entry in files.items():
        for src, sha in entry["derived_from"].items():
            if src not in files or files[src]["sha256"] != sha:
                raise AftcError(
                    f"{d / rel} was made from another {src} than the one in bundle {d} "
                    "(a mixed bundle: rebuild it with 'aftc-jsb pipeline --bundle ...')"
                )
    if manifest.get("streams_sha256") != files[STREAMS]["sha256"]:
        raise AftcError(f"{path}: streams_sha256 does not match its {STREAMS} entry")
    return manifest


def _checked_files(manifest: dict[str, Any], path: Path) -> dict[str, Any]:
    """The manifest's ``files``, every field of the right type, before any is used.

    Parameters
    ----------
    manifest : dict
        The parsed ``manifest.json`` (a JSON object of the right format).
    path : Path
        Its file, for the messages.

    Returns
    -------
    dict
        ``files``: each entry a record (64-digit hex ``sha256``, integer ``size`` >= 0) with a
        ``derived_from`` object of file -> hex SHA-256 (a missing one read as ``{}``).

    Raises
    ------
    AftcError
        Naming the entry and the field that has the wrong type (one line).
    """
    if manifest.get("algorithm", ALGORITHM) != ALGORITHM:
        raise AftcError(
            f"{path}: algorithm must be {ALGORITHM!r}, got {manifest.get('algorithm')!r}"
        )
    files = manifest.get("files")
    if not isinstance(files, dict):
        raise AftcError(
            f"{path}: 'files' must be an object of file -> record, got {type(files).__name__}"
        )
    if STREAMS not in files or TRIM not in files:
        raise AftcError(f"{path} must list {TRIM} and {STREAMS} under 'files'")
    for rel, entry in files.items():
        _check_entry(entry, f"{path} ({rel})")
    if not is_sha256(manifest.get("streams_sha256")):
        raise AftcError(
            f"{path}: streams_sha256 must be a SHA-256 (64 hex digits), "
            f"got {manifest.get('streams_sha256')!r}"
        )
    return files


def _check_entry(entry: Any, where: str) -> None:
    """One ``files`` entry: a record and a ``derived_from`` of file -> SHA-256 (None: ``{}``)."""
    check_record(entry, where)
    if entry.get("derived_from") is None:
        entry["derived_from"] = {}
    derived = entry["derived_from"]
    if not isinstance(derived, dict) or not all(is_sha256(v) for v in derived.values()):
        raise AftcError(
            f"{where}: derived_from must be an object of file -> SHA-256 (64 hex digits), "
            f"got {derived!r}"
        )


def verify_listed(directory: Path, manifest: dict[str, Any], rel: str) -> None:
    """Refuse ``rel`` if the manifest does not list it or its bytes differ from the record."""
    entry = manifest["files"].get(rel)
    if entry is None:
        raise AftcError(
            f"{directory / rel} is not listed in {directory / MANIFEST_FILE} (not written by "
            "the pipeline, or an interrupted write): re-make it with 'aftc-jsb learn ... --out' "
            "or 'aftc-jsb pipeline --bundle'"
        )
    verify_file(directory / rel, entry, str(directory / MANIFEST_FILE))


def add_file(directory: str | os.PathLike[str], rel: str, derived_from: dict[str, str]) -> None:
    """List (or re-list) ``rel`` in the bundle's manifest, made from ``derived_from``."""
    d = Path(directory)
    manifest = read_manifest(d)
    for src, sha in derived_from.items():
        if manifest["files"].get(src, {}).get("sha256") != sha:
            raise AftcError(
                f"{d / rel} was made from another {src} than the one in bundle {d}: re-make it"
            )
    manifest["files"][rel] = {**file_record(d / rel), "derived_from": dict(derived_from)}
    manifest["files"] = dict(sorted(manifest["files"].items()))
    write_json_atomic(d / MANIFEST_FILE, manifest)


def check_replaceable(target: str | os.PathLike[str]) -> Path:
    """A folder a new bundle may replace whole: absent, empty, or a bundle (not the cwd)."""
    t = Path(target)
    if t.exists() and not t.is_dir():
        raise AftcError(f"bundle folder {t} is a file")
    if t.is_dir():
        here = Path.cwd().resolve()
        if t.resolve() == here or t.resolve() in here.parents:
            raise AftcError(f"bundle folder {t} holds the current directory: choose another")
        is_bundle = (t / TRIM).is_file() or (t / MANIFEST_FILE).is_file()
        if not is_bundle and any(t.iterdir()):
            raise AftcError(
                f"{t} is not empty and not a model bundle: refusing to replace it, "
                "choose an empty or new folder"
            )
    return t


@contextmanager
def staged(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a new hidden folder beside ``target``; on success, manifest it and swap it in.

    On any exception (or interrupt) the new folder is removed and ``target`` is untouched;
    one left by a killed process is a stale temporary (``atomic.clean_stale_temps``).
    """
    t = check_replaceable(target)
    t.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=temp_prefix(f"{t.name}.new"), dir=t.parent))
    try:
        yield tmp
        write_manifest(tmp)
        _swap_in(tmp, t)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _swap_in(new: Path, target: Path) -> None:
    """Rename ``new`` to ``target``, the old ``target`` (if any) set aside, then removed."""
    honour_umask(new, folder=True)  # mkdtemp makes 0700
    if not target.exists():
        os.rename(new, target)
        return
    old = Path(tempfile.mkdtemp(prefix=temp_prefix(f"{target.name}.old"), dir=target.parent))
    os.rename(target, old)  # onto the empty placeholder
    try:
        os.rename(new, target)
    except BaseException:
        os.rename(old, target)
        raise
    shutil.rmtree(old, ignore_errors=True)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m aftc_jsb.learning.manifest DIR [...]``: (re)build manifests (bundles) or
    record the Parquet's SHA-256 in the sidecar (a streams folder)."""
    args = list(sys.argv[1:] if argv is None else argv)
    if not args:
        print(f"usage: {REBUILD_HINT} BUNDLE_DIR [...]", file=sys.stderr)
        return 2
    try:
        for a in args:
            d = Path(a)
            if not (d / TRIM).is_file() and (d / SIDECAR_FILE).is_file():  # a streams folder
                record_parquet_hash(d)
                print(f"recorded the SHA-256 of {d / STREAMS_FILE} in {d / SIDECAR_FILE}")
                continue
            print(f"wrote {write_manifest(d)}")
    except AftcError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
