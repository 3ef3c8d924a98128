"""aftc_jsb.units: each constant from its exact definition, and the only place one is written."""

from __future__ import annotations

import ast
import io
import math
import tokenize
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from aftc_jsb import units

PACKAGE = Path(units.__file__).resolve().parent

EXACT = {  # name: its exact value in SI (or in the unit its name says)
    "FT_TO_M": Fraction("0.3048"),
    "FT_PER_M": 1 / Fraction("0.3048"),
    "IN_TO_M": Fraction("0.0254"),
    "IN_PER_FT": Fraction(12),
    "IN_PER_M": 1 / Fraction("0.0254"),
    "NM_TO_M": Fraction(1852),
    "NM_TO_FT": Fraction(1852) / Fraction("0.3048"),
    "S_PER_HOUR": Fraction(3600),
    "KT_TO_MPS": Fraction(1852, 3600),
    "KT_TO_FPS": Fraction(1852, 3600) / Fraction("0.3048"),
    "G0_MPS2": Fraction("9.80665"),
    "G0_FPS2": Fraction("9.80665") / Fraction("0.3048"),
    "LB_TO_KG": Fraction("0.45359237"),
    "LBF_TO_N": Fraction("0.45359237") * Fraction("9.80665"),
    "SLUG_TO_KG": Fraction("0.45359237") * Fraction("9.80665") / Fraction("0.3048"),
}


def _ulp_error(value: float, exact: Fraction) -> float:
    return float(abs(Fraction(value) - exact) / Fraction(math.ulp(value)))


@pytest.mark.parametrize("name", sorted(EXACT))
def test_each_constant_is_its_definition_to_an_ulp_or_two(name: str) -> None:
    value = getattr(units, name)
    exact = EXACT[name]
    if exact.denominator == 1 or name in ("FT_TO_M", "IN_TO_M", "G0_MPS2", "LB_TO_KG"):
        assert value == float(exact)  # a decimal definition: the nearest double
    assert _ulp_error(value, exact) <= 2.0  # derived: a few correctly rounded steps


def test_the_exact_definitions() -> None:
    assert units.FT_TO_M == 0.3048
    assert units.NM_TO_M == 1852.0
    assert units.KT_TO_MPS == 1852.0 / 3600.0
    assert pytest.approx(units.FT_TO_M, rel=1e-16) == units.IN_TO_M * units.IN_PER_FT
    assert units.G0_MPS2 == 9.80665
    assert units.LB_TO_KG == 0.45359237
    assert pytest.approx(4.4482216152605, rel=1e-16) == units.LBF_TO_N


def test_angles_are_pythons_own() -> None:
    assert units.DEG_TO_RAD == math.radians(1.0) == np.deg2rad(1.0)
    assert units.RAD_TO_DEG == math.degrees(1.0) == np.rad2deg(1.0)
    assert math.pi / 180.0 == units.DEG_TO_RAD
    assert 180.0 / math.pi == units.RAD_TO_DEG


def test_the_values_the_package_flew_with_before_this_module() -> None:
    # bit-identical to the literals the modules wrote: the shipped outputs depend on them
    assert units.KT_TO_FPS == 1.6878098571011957
    assert units.NM_TO_FT == 6076.115485564304
    assert units.FT_PER_M == 1.0 / 0.3048
    assert units.IN_PER_M == 39.37007874015748


# -- no other module writes a conversion factor ----------------------------------------------------

# Doubles that are conversion factors (and their usual shortened decimals): a number token with
# one of these values, or starting with one of these digits, is a conversion written out.
_VALUES = (
    {
        float(v)
        for name, v in EXACT.items()
        if name not in ("IN_PER_FT", "S_PER_HOUR")  # 12 and 3600 are too common to mean a unit
    }
    | {getattr(units, name) for name in EXACT if name not in ("IN_PER_FT", "S_PER_HOUR")}
    | {units.DEG_TO_RAD, units.RAD_TO_DEG}
)
_PREFIXES = (
    "0.3048",
    "1852",
    "6076.1",
    "1.6878",
    "0.51444",
    "3.2808",
    "57.29",
    "0.01745",
    "39.37",
    "0.0254",
    "9.80665",
    "32.174",
    "4.4482",
    "14.59",
    "0.45359",
)
# (file, what): a known exception, each with its reason.
ALLOWED = {
    ("sysid/structured.py", "pi / 180"): (
        "kinematic_rows multiplies by math.pi and then divides by 180: another rounding than "
        "* DEG_TO_RAD, kept so the identified bundles stay bit-identical (units docstring)"
    ),
    ("loop/ship.py", "39.37007874015748"): (
        "inches per metre in hook_offset_ft (units.IN_PER_M): loop/ is another engineer's; "
        "to be replaced there, then this entry struck"
    ),
}


def _is_pi(node: ast.AST) -> bool:
    return (isinstance(node, ast.Attribute) and node.attr == "pi") or (
        isinstance(node, ast.Name) and node.id == "pi"
    )


def _is_180(node: ast.AST) -> bool:
    return isinstance(node, ast.Constant) and node.value in (180, 180.0)


def _last_factor(node: ast.AST) -> ast.AST:
    while isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult):
        node = node.right
    return node


def conversions_written_out(source: str) -> list[str]:
    """The conversion factors that ``source`` writes as numbers, or as pi and 180."""
    found = []
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type != tokenize.NUMBER:
            continue
        text = tok.string.replace("_", "").lower()
        try:
            value = float(text)
        except ValueError:  # complex or other: not a conversion
            continue
        if value in _VALUES or text.startswith(_PREFIXES):
            found.append(tok.string)
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            left, right = _last_factor(node.left), node.right
            if (_is_pi(left) and _is_180(right)) or (_is_180(left) and _is_pi(right)):
                found.append("pi / 180")
    return found


def test_the_scan_finds_what_it_looks_for() -> None:
    assert conversions_written_out("A = 0.3048\nB = 1 / 0.3048\n") == ["0.3048", "0.3048"]
    assert conversions_written_out("K = 1.68781\nN = 1852\nR = 57.2958\n") == [
        "1.68781",
        "1852",
        "57.2958",
    ]
    assert conversions_written_out("D = np.pi / 180.0\nr = x * math.pi / 180\n") == [
        "pi / 180",
        "pi / 180",
    ]
    assert conversions_written_out("R = 180.0 / math.pi\n") == ["pi / 180"]
    assert (
        conversions_written_out('"""0.3048 m"""\nS = 3600.0\nF = 12.0\nx = math.radians(y)\n') == []
    )


def test_no_module_but_units_writes_a_conversion_factor() -> None:
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel == "units.py":
            continue
        for what in conversions_written_out(path.read_text(encoding="utf-8")):
            if (rel, what) not in ALLOWED:
                offenders.append(f"{rel}: {what}")
    assert not offenders, "use aftc_jsb.units instead: " + ", ".join(offenders)
