"""The package as a new user gets it: a wheel built from the checkout, installed into a
fresh folder, run from an empty directory (so nothing of the checkout can be found).

The wheel is built without network (``pip wheel --no-deps --no-build-isolation``) from a
copy of the checkout's project files, so no stale ``build/`` of the checkout gets in; it
is installed with ``pip install --no-deps --target``, and every command runs with
``PYTHONPATH`` on that folder only (the dependencies are the current environment's).
Marked ``install`` (and ``sumo``): ``-m "not install"`` skips it; CI runs it.
"""

from __future__ import annotations

import fnmatch
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pandas as pd
import pytest
import yaml

from sumo_rl_drive import builtin

pytestmark = [pytest.mark.install, pytest.mark.sumo]

ROOT = Path(__file__).resolve().parents[1]
PROJECT_FILES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md")
PROJECT_DIRS = ("sumo_rl_drive", *builtin.SHIPPED_DATA)
DATA = "sumo_rl_drive/data"
MAX_WHEEL_BYTES = 15_000_000  # four shipped policies, ~4.5 MB each, ~2.5 MB compressed


def _run(args: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    res = subprocess.run(
        args, cwd=cwd, env=env, capture_output=True, text=True, timeout=300, check=False
    )
    assert res.returncode == 0, f"{' '.join(args)}\n{res.stdout}\n{res.stderr}"
    return res


def _shipped_from_checkout() -> set[str]:
    """The data paths the wheel must hold: SHIPPED_DATA's patterns over the checkout."""
    return {
        f"{DATA}/{p.relative_to(ROOT).as_posix()}"
        for folder, patterns in builtin.SHIPPED_DATA.items()
        for pattern in patterns
        for p in (ROOT / folder).glob(pattern)
    }


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel, built from a copy of the checkout's project files (plus junk a build
    must leave out: a run folder, bytecode)."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")
    src.mkdir()
    for name in PROJECT_FILES:
        shutil.copy2(ROOT / name, src / name)
    for name in PROJECT_DIRS:
        shutil.copytree(ROOT / name, src / name, ignore=ignore)
    (src / "runs" / "junk").mkdir(parents=True)
    (src / "runs" / "junk" / "checkpoint.pt").write_bytes(b"junk")
    out = tmp / "dist"
    env = {**os.environ, "PIP_NO_INDEX": "1", "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    _run(
        [sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation"]
        + ["-q", "-w", str(out)],
        cwd=tmp,
        env=env,
    )
    (found,) = out.glob("sumo_rl_drive-*.whl")
    return found


@pytest.fixture(scope="module")
def installed(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder the wheel is installed into."""
    target = tmp_path_factory.mktemp("site")
    env = {**os.environ, "PIP_NO_INDEX": "1", "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    _run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target)]
        + [str(wheel)],
        cwd=target,
        env=env,
    )
    return target


@pytest.fixture()
def user(installed: Path, tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """An empty working directory and the environment that sees only the installed copy."""
    cwd = tmp_path / "empty"
    cwd.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env.update({"PYTHONPATH": str(installed), "TMPDIR": str(tmp_path), "OMP_NUM_THREADS": "1"})
    return cwd, env


def _cli(installed: Path, cwd: Path, env: dict[str, str], *args: str) -> str:
    """``sumo-rl-drive ARGS``, through the installed console script."""
    script = installed / "bin" / "sumo-rl-drive"
    return _run([sys.executable, str(script), *args], cwd=cwd, env=env).stdout


def test_the_wheel_carries_the_data_and_nothing_else(wheel: Path) -> None:
    assert wheel.stat().st_size < MAX_WHEEL_BYTES
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        data = {n for n in names if n.startswith(f"{DATA}/")}
        assert data == _shipped_from_checkout()
        assert {f"{DATA}/routes/highway.yaml", f"{DATA}/agents/highway-a3c.pt"} <= data
        for name in data:  # the same bytes as the checkout's
            rel = name.removeprefix(f"{DATA}/")
            assert z.read(name) == (ROOT / rel).read_bytes(), name
    tops = {n.split("/")[0] for n in names}
    assert tops == {"sumo_rl_drive", "sumo_rl_drive-0.1.0.dist-info"}
    junk = (
        "*/runs/*",
        "runs/*",
        "tests/*",
        "*__pycache__*",
        "*.pyc",
        "*/highway-a3c/*",
        "*/highway-a3c-v1/*",
        "*/highway-a3c-s14/*",
        "*/highway-a3c-s15/*",
        "*/highway-a3c-s16/*",
        "*/highway-a3c-s17/*",
    )
    assert [n for n in names if any(fnmatch.fnmatch(n, p) for p in junk)] == []
    code = {n for n in names if n.startswith("sumo_rl_drive/") and n not in data}
    assert code == {p.relative_to(ROOT).as_posix() for p in (ROOT / "sumo_rl_drive").rglob("*.py")}


def test_installed_elsewhere(installed: Path, user: tuple[Path, dict[str, str]]) -> None:
    """From an empty directory: the env's default, ``scenario check highway``, the list
    commands, ``evaluate --policy a3c`` with the default checkpoint and a short ``train``
    with shipped names, all from the installed copy."""
    cwd, env = user
    probe = (
        "import gymnasium, sumo_rl_drive\n"
        "print(sumo_rl_drive.__file__)\n"
        "env = gymnasium.make('sumo_rl_drive/HighwayCruise-v0')\n"
        "print(env.unwrapped.scenario.source)\n"
        "obs, _ = env.reset()\n"
        "obs, *_ = env.step(env.action_space.sample())\n"
        "print(obs.shape)\n"
        "env.close()\n"
    )
    package, source, shape = _run([sys.executable, "-c", probe], cwd, env).stdout.split("\n")[:3]
    assert Path(package) == installed / "sumo_rl_drive" / "__init__.py"
    assert Path(source) == installed / DATA / "routes" / "highway.yaml"
    assert shape == "(54,)"

    check = _cli(installed, cwd, env, "scenario", "check", "highway")
    assert check.startswith("highway: ok (highway: left-hand")
    listed = _cli(installed, cwd, env, "scenario", "list").splitlines()
    assert [line.split()[0] for line in listed] == sorted(
        p.stem for p in (ROOT / "routes").glob("*.yaml")
    )
    agents = _cli(installed, cwd, env, "agent", "list")
    assert "a3c-road-frame" in agents and "highway-a3c" in agents

    _cli(installed, cwd, env, "evaluate", "--policy", "a3c", "--episodes", "1", "--out", "ev")
    meta = yaml.safe_load((cwd / "ev" / "evaluation.yaml").read_text(encoding="utf-8"))
    assert Path(meta["checkpoint"]) == installed / DATA / "agents" / "highway-a3c.pt"
    assert Path(meta["scenario"]) == installed / DATA / "routes" / "highway.yaml"
    assert Path(meta["network"]) == installed / DATA / "networks" / "ring-r200-lefthand.net.xml"
    rows = pd.read_csv(cwd / "ev" / "evaluation.csv")
    assert len(rows) == 1 and rows["policy"].tolist() == ["a3c"]

    _cli(installed, cwd, env, "train", "--scenario", "highway", "--agent", "a3c-road-frame",
         "--steps", "2000", "--out", "run", "--no-progress")  # fmt: skip
    config = yaml.safe_load((cwd / "run" / "config.yaml").read_text(encoding="utf-8"))
    assert Path(config["scenario_file"]) == installed / DATA / "routes" / "highway.yaml"
    assert Path(config["agent_file"]) == installed / DATA / "agents" / "a3c-road-frame.yaml"
    assert (cwd / "run" / "checkpoint.pt").is_file()
    progress = pd.read_csv(cwd / "run" / "progress.csv")
    assert progress["global_step"].iloc[-1] == 2000
    assert sorted(p.name for p in cwd.iterdir()) == ["ev", "run"]  # nothing else written here
