"""Atomic writes: a failed write leaves neither a partial file nor a temporary one."""

from __future__ import annotations

import pytest

from aftc_jsb.atomic import write_atomic, write_json_atomic


def test_failed_write_leaves_nothing(tmp_path) -> None:
    target = tmp_path / "out.bin"

    def boom(tmp) -> None:
        tmp.write_bytes(b"half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        write_atomic(target, boom)
    assert list(tmp_path.iterdir()) == []


def test_existing_file_survives_a_failed_rewrite(tmp_path) -> None:
    target = write_json_atomic(tmp_path / "a.json", {"v": 1})
    with pytest.raises(ValueError):
        write_json_atomic(target, {"v": float("nan")})  # NaN is not JSON: refused
    assert target.read_text().strip().endswith("}") and '"v": 1' in target.read_text()


# --- output paths checked before the work ---------------------------------

import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from aftc_jsb.atomic import (  # noqa: E402
    INCOMPLETE_MARKER,
    TEMP_MARK,
    clean_stale_temps,
    prepare_output_dir,
    prepare_output_file,
    replace_as_set,
    temp_prefix,
    write_text_atomic,
)
from aftc_jsb.errors import AftcError  # noqa: E402


def _one_line_error(call, *args, **kwargs) -> str:
    with pytest.raises(AftcError) as info:
        call(*args, **kwargs)
    text = str(info.value)
    assert "\n" not in text
    return text


def test_an_output_folder_that_cannot_be_one_is_refused(tmp_path: Path) -> None:
    afile = tmp_path / "afile"
    afile.write_text("x")
    msg = _one_line_error(prepare_output_dir, afile)
    assert str(afile) in msg and "not a folder" in msg
    msg = _one_line_error(prepare_output_dir, afile / "sub" / "deeper")
    assert f"{afile} is a file, not a folder" in msg
    (tmp_path / "run" / "log.parquet").mkdir(parents=True)
    msg = _one_line_error(prepare_output_dir, tmp_path / "run", files=["log.parquet"])
    assert "log.parquet is a folder, where a file is written" in msg
    created = prepare_output_dir(tmp_path / "new" / "deep")
    assert created.is_dir() and list(created.iterdir()) == []  # the probe leaves nothing


def test_an_output_file_that_cannot_be_one_is_refused(tmp_path: Path) -> None:
    msg = _one_line_error(prepare_output_file, tmp_path)
    assert "is a folder, expected a file" in msg
    afile = tmp_path / "afile"
    afile.write_text("x")
    msg = _one_line_error(prepare_output_file, afile / "k.json")
    assert f"{afile} is a file, not a folder" in msg
    target = prepare_output_file(tmp_path / "a" / "k.json")
    assert target.parent.is_dir() and not target.exists()  # the file itself is not created


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_a_read_only_output_folder_is_refused(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert "cannot write in" in _one_line_error(prepare_output_dir, ro)
        assert "cannot create" in _one_line_error(prepare_output_dir, ro / "sub")
    finally:
        ro.chmod(0o755)


# --- permissions and stale temporaries (item 13) ---------------------------------------------


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_files_honour_the_umask(tmp_path: Path, umask: int) -> None:
    old = os.umask(umask)
    try:
        plain = write_text_atomic(tmp_path / "a.txt", "x")
        with replace_as_set(tmp_path / "set") as stage:
            write_text_atomic(stage / "b.txt", "y")
    finally:
        os.umask(old)
    assert plain.stat().st_mode & 0o777 == 0o666 & ~umask
    assert (tmp_path / "set" / "b.txt").stat().st_mode & 0o777 == 0o666 & ~umask


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_temporaries_of_dead_writers_are_removed(tmp_path: Path) -> None:
    dead, mine = _dead_pid(), os.getpid()
    stale = tmp_path / (temp_prefix("log.parquet").replace(f"-{mine}.", f"-{dead}.") + "abc123")
    stale.write_bytes(b"half")
    stale_dir = tmp_path / (temp_prefix("outputs").replace(f"-{mine}.", f"-{dead}.") + "x_1")
    (stale_dir / "sub").mkdir(parents=True)
    alive = tmp_path / (temp_prefix("other") + "zz9")  # this process: still writing
    alive.write_bytes(b"busy")
    foreign = tmp_path / ".log.parquet.abcd1234.tmp"  # not our naming: left alone
    foreign.write_bytes(b"?")
    write_text_atomic(tmp_path / "summary.json", "{}")
    assert not stale.exists() and not stale_dir.exists()
    assert alive.exists() and foreign.exists()
    assert clean_stale_temps(tmp_path) == []


def test_a_killed_writer_leaves_a_recognisable_temporary_that_is_cleaned(tmp_path: Path) -> None:
    code = (
        "import time, sys\n"
        "from aftc_jsb.atomic import write_atomic\n"
        "def slow(tmp):\n"
        "    tmp.write_bytes(b'x' * 1000)\n"
        "    print('writing', flush=True)\n"
        "    time.sleep(60)\n"
        f"write_atomic({str(tmp_path / 'big.bin')!r}, slow)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "writing"
    proc.kill()
    proc.wait(timeout=10)
    left = [p.name for p in tmp_path.iterdir()]
    assert len(left) == 1 and left[0].startswith(".big.bin" + TEMP_MARK)
    assert left[0].split(TEMP_MARK)[1].split(".")[0].endswith(f"-{proc.pid}")
    time.sleep(0.01)
    write_text_atomic(tmp_path / "next.txt", "x")
    assert [p.name for p in tmp_path.iterdir()] == ["next.txt"]


# --- a set of files replaced as one (item 10) ------------------------------------------------


def test_a_set_is_replaced_whole_or_not_at_all(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with replace_as_set(out, retire=["a.txt", "b.txt", "old.txt"]) as stage:
        for name in ("a.txt", "b.txt", "old.txt"):
            write_text_atomic(stage / name, "first")
    (out / "mine.txt").write_text("not part of the set")
    with (
        pytest.raises(KeyboardInterrupt),
        replace_as_set(out, retire=["a.txt", "b.txt"]) as stage,
    ):
        write_text_atomic(stage / "a.txt", "second")
        raise KeyboardInterrupt  # e.g. while the figures are written
    assert {p.name for p in out.iterdir()} == {"a.txt", "b.txt", "old.txt", "mine.txt"}
    assert (out / "a.txt").read_text() == "first"
    with replace_as_set(out, retire=["a.txt", "b.txt", "old.txt"]) as stage:
        write_text_atomic(stage / "a.txt", "third")
        write_text_atomic(stage / "b.txt", "third")
    assert {p.name for p in out.iterdir()} == {"a.txt", "b.txt", "mine.txt"}
    assert (out / "b.txt").read_text() == "third"
    assert not (out / INCOMPLETE_MARKER).exists()
