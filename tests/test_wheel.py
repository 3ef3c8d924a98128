"""The wheel works from anywhere: build it, install it into a fresh virtual environment and
run the command line from an unrelated folder, with no AFTC_JSB_ROOT (slow: builds a wheel).

The environment sees this interpreter's packages for the dependencies, through a ``.pth`` file
listing this interpreter's site-packages (not ``--system-site-packages``, which would see the
base interpreter's, not those of the virtual environment the tests may run in, and not through
its ``.pth`` hooks, so an editable install of the checkout stays out); aftc-jsb itself is
installed from the wheel (by this pip, ``--python``: pip >= 22.3),
and the test proves that the package, the aircraft and the shipped data it uses are the wheel's
copy inside the environment, not the checkout's.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import tomllib
import venv
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parent.parent
# Not copied into the build: version control, caches, earlier builds and outputs.
NOT_SOURCES = shutil.ignore_patterns(
    ".git", "build", "dist", "*.egg-info", "__pycache__", ".*cache", ".hypothesis",
    ".benchmarks", ".venv", "out", "runs", "tests", "benchmarks", "docs",
)  # fmt: skip


def _run(cmd: list[str], cwd: Path, timeout: float = 300.0) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("AFTC_JSB_ROOT", "PYTHONPATH")}
    res = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, f"{' '.join(cmd)}\n{res.stdout}\n{res.stderr}"
    return res


def _see_our_packages(python: Path) -> None:
    """Put this interpreter's site-packages on the new environment's path, as plain path lines
    (a .pth line that is a folder is appended to sys.path; its own .pth files are not run)."""
    res = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
               REPO)  # fmt: skip
    ours = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")} | set(site.getsitepackages())
    lines = sorted(p for p in ours if Path(p).is_dir())
    (Path(res.stdout.strip()) / "aftc_jsb_test_deps.pth").write_text("\n".join(lines) + "\n")


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(bin folder of a venv with the wheel installed, an unrelated working folder)."""
    root = tmp_path_factory.mktemp("wheel")
    source = root / "source"  # a clean copy: no stale build/ of the checkout gets in
    shutil.copytree(REPO, source, ignore=NOT_SOURCES)
    dist = root / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), "."], source)
    (wheel,) = dist.glob("aftc_jsb-*.whl")
    env_dir = root / "venv"
    venv.create(env_dir)  # no pip inside: ours installs (--python)
    bin_dir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    _see_our_packages(bin_dir / "python")
    pip = [sys.executable, "-m", "pip", "--python", str(bin_dir / "python"), "install", "-q"]
    _run([*pip, "--no-deps", "--ignore-installed", str(wheel)], root)
    work = root / "elsewhere"
    work.mkdir()
    return bin_dir, work


def test_the_installed_package_is_the_wheels_copy(installed: tuple[Path, Path]) -> None:
    bin_dir, work = installed
    code = (
        "import json, aftc_jsb, aftc_jsb.resources as r\n"
        "print(json.dumps([aftc_jsb.__file__, str(r.aircraft_dir()), str(r.bundle_dir()),\n"
        "    sorted(p.name for p in r.scenarios_dir().glob('*.toml')),\n"
        "    sorted(p.name for p in r.campaigns_dir().glob('*.toml'))]))\n"
    )
    res = _run([str(bin_dir / "python"), "-c", code], work)
    package, aircraft, bundle, scenarios, campaigns = json.loads(res.stdout)
    env_dir = bin_dir.parent.resolve()
    for path in (package, aircraft, bundle):
        assert Path(path).resolve().is_relative_to(env_dir), path
    assert (Path(aircraft) / "cvf" / "cvf.xml").is_file()
    assert (Path(aircraft) / "profiles" / "F4N.toml").is_file()
    assert (Path(bundle) / "streams" / "streams.parquet").is_file()
    assert scenarios == sorted(p.name for p in (REPO / "data" / "scenarios").glob("*.toml"))
    assert campaigns == sorted(p.name for p in (REPO / "data" / "campaigns").glob("*.toml"))


def test_check_and_a_short_run_from_an_unrelated_folder(installed: tuple[Path, Path]) -> None:
    bin_dir, work = installed
    cli = str(bin_dir / "aftc-jsb")
    checked = json.loads(_run([cli, "check", "paper-fig"], work).stdout)
    assert checked["name"] == "paper-fig"
    raw = tomllib.loads(Path(checked["source"]).read_text(encoding="utf-8"))
    assert raw["aircraft"]["models"] == "data/cvf"  # not a folder here: the shipped bundle
    short = Path(checked["source"]).with_name("paper-fig-slow.toml").read_text(encoding="utf-8")
    for long, brief in (("duration_s = 60.0", "duration_s = 2.0"), ("_s = 15.0", "_s = 1.0")):
        assert long in short
        short = short.replace(long, brief)  # 2 s, with the R switch and the faults at 1 s
    (work / "short.toml").write_text(short)
    _run([cli, "run", "short.toml", "--out", "Y"], work)
    summary = json.loads((work / "Y" / "summary.json").read_text())
    for plant in ("6dof", "linear"):
        assert summary["plants"][plant]["termination"] == "completed", plant
    assert not (work / "data").exists()


def test_pipeline_identifies_into_the_given_folder(installed: tuple[Path, Path]) -> None:
    bin_dir, work = installed
    _run([str(bin_dir / "aftc-jsb"), "pipeline", "--no-run", "--out", "X"], work)
    bundle = work / "X" / "bundle"
    for name in ("trim_point.json", "streams/streams.parquet", "gains/K_t_Q10_R1.json"):
        assert (bundle / name).is_file(), name
    # the behaviour policy is described by the constants that made it, in the shipped bundle too
    meta = json.loads((bundle / "streams" / "streams.json").read_text())
    shipped = json.loads((REPO / "data" / "cvf" / "streams" / "streams.json").read_text())
    assert meta["excitation"]["behaviour"] == "LQR Q=1 I, R=10 I on the Jacobian"
    assert shipped["excitation"]["behaviour"] == meta["excitation"]["behaviour"]
    assert np.allclose(meta["behaviour_gain"], shipped["behaviour_gain"], rtol=0, atol=1e-6)
