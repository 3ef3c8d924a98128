"""scripts/adaptation_table.py builds its law variants from the shipped scenarios."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "adaptation_table.py"


@pytest.fixture(scope="module")
def table():
    spec = importlib.util.spec_from_file_location("adaptation_table", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


def test_every_variant_changes_only_the_law(table) -> None:
    base = table.variant("fault-loss", {"kind": "adaptive"})
    for label, law in table.LAWS.items():
        sc = table.variant("fault-loss", law)
        assert sc.law.kind == law["kind"], label
        assert sc.faults == base.faults and sc.x0 == base.x0, label
        assert list(sc.law.integral) == law.get("integral", []), label
        if law["kind"] == "adaptive":
            assert (sc.law.r4, sc.law.r5) == (law["r4"], law["r5"])
            assert list(sc.law.guards) == law["guards"]


def test_a_row_names_the_termination_and_the_after_fault_rms(table) -> None:
    row = table.measure("fault-loss", "LQR", "linear")
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[:3] == ["`fault-loss`", "LQR", "completed"]
    assert float(cells[3]) > 0.0
