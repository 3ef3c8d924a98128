"""Atomic writes: a failed write leaves neither a partial file nor a temporary one."""

from __future__ import annotations

import pytest

from aftc_jsb.atomic import write_atomic, write_json_atomic


def test_failed_write_leaves_nothing(tmp_path) -> None:
    target = tmp_path / "out.bin"

    def boom(tmp) -> None:  # noqa: ANN001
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
