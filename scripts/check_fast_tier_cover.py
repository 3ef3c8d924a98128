"""Does the fast tier exercise every module of the package? Lists the modules it does not.

    python scripts/check_fast_tier_cover.py [PYTEST ARGS...]

Runs `python -m pytest` (the fast tier: pyproject's addopts deselect `slow`) under coverage,
subprocesses and pool workers included, and compares each module's executed lines with the
lines that merely importing every module executes. A module is *exercised* when the tests ran
at least one line of it that importing does not run (a function body, a method, a branch),
or, for a module that has nothing beyond its import-time statements (re-exports, constants),
when it was imported at all. Lines inside numba-compiled functions are invisible to coverage;
a module is still exercised through its other functions. Exit status 1 when a module is
missed, with the list; 0 and a count otherwise. Needs `coverage` >= 7.10 (in the `test`
extra). Extra arguments go to pytest (e.g. `-m slow`, a test path).
"""

from __future__ import annotations

import importlib.util
import os
import pkgutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "aftc_jsb"

RC = """\
[run]
source_pkgs = {package}
parallel = true
concurrency = thread,multiprocessing
patch = subprocess
data_file = {data}
"""

IMPORT_ALL = f"""
import importlib, pkgutil, {PACKAGE}
for m in pkgutil.walk_packages({PACKAGE}.__path__, "{PACKAGE}."):
    importlib.import_module(m.name)
"""


def modules() -> dict[str, Path]:
    """Every module of the package: dotted name -> source file."""
    pkg = importlib.import_module(PACKAGE)
    found = {PACKAGE: Path(pkg.__file__).resolve()}
    for info in pkgutil.walk_packages(pkg.__path__, f"{PACKAGE}."):
        spec = importlib.util.find_spec(info.name)
        if spec is not None and spec.origin and spec.origin.endswith(".py"):
            found[info.name] = Path(spec.origin).resolve()
    return found


def measure(folder: Path, name: str, argv: list[str]) -> dict[Path, set[int]]:
    """Run ``python -m coverage run ... ARGV`` and return the executed lines per file."""
    import coverage

    data = folder / name / ".coverage"
    data.parent.mkdir()
    rc = folder / f"{name}.rc"
    rc.write_text(RC.format(package=PACKAGE, data=data))
    env = {**os.environ, "COVERAGE_RCFILE": str(rc)}
    cmd = [sys.executable, "-m", "coverage", "run", f"--rcfile={rc}", *argv]
    code = subprocess.run(cmd, cwd=ROOT, env=env).returncode
    if code not in (0, 1) or (name != "tests" and code):
        raise SystemExit(f"{name}: {' '.join(argv)} exited {code}")
    cov = coverage.Coverage(data_file=str(data), config_file=str(rc))
    cov.combine(data_paths=[str(data.parent)], keep=False)
    cov.load()
    got = cov.get_data()
    return {Path(f).resolve(): set(got.lines(f) or ()) for f in got.measured_files()}


def statements(path: Path) -> set[int]:
    import coverage

    cov = coverage.Coverage(data_file=None)
    _, stmts, _, _ = cov.analysis(str(path))
    return set(stmts)


def main(argv: list[str]) -> int:
    try:
        import coverage  # noqa: F401 (only whether it is installed)
    except ImportError:
        print("needs coverage >= 7.10: python -m pip install -e '.[test]'", file=sys.stderr)
        return 2
    mods = modules()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        script = folder / "import_all.py"
        script.write_text(IMPORT_ALL)
        imported = measure(folder, "import", [str(script)])
        ran = measure(folder, "tests", ["-m", "pytest", "-p", "no:cacheprovider", *argv])
    missed = []
    for name, path in sorted(mods.items()):
        at_import = imported.get(path, set())
        lines = ran.get(path)
        if lines is None:
            missed.append((name, "never imported"))
        elif not (lines - at_import) and statements(path) - at_import:
            missed.append((name, "imported, but none of its functions ran"))
    for name, why in missed:
        print(f"NOT EXERCISED {name}: {why}")
    print(f"{len(mods) - len(missed)} of {len(mods)} modules exercised by the tests run")
    return 1 if missed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
