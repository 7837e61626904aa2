"""``sumo-rl-drive results``: the README's evaluation table, run and printed.

:func:`run_results` evaluates each policy of :data:`RESULT_POLICIES` on each scenario
file into ``OUT/<scenario file stem>/<policy, + as ->/`` (``OUT/highway/a3c-guard/``);
:func:`results_table` turns such a folder into the markdown table. A row is named by its
policy, and by its folder too when that is not the policy's name (``a3c-rl-only/``
holding an evaluation of another checkpoint: ``a3c (a3c-rl-only)``), so evaluations added
by hand beside the run's own show up as their own rows.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from pathlib import Path

import pandas as pd

from sumo_rl_drive import output_files
from sumo_rl_drive.builtin import resolve_checkpoint, resolve_scenario
from sumo_rl_drive.errors import ConfigError
from sumo_rl_drive.evaluation.evaluate import evaluate
from sumo_rl_drive.scenario import NAME_PATTERN, load_scenario
from sumo_rl_drive.seeds import check_seed

RESULT_SCENARIOS = ("highway", "highway-sparse", "highway-dense", "highway-righthand")
"""The evaluation scenarios: shipped names (:mod:`sumo_rl_drive.builtin`), as the CLI's
defaults."""

RESULT_POLICIES = (
    "a3c", "a3c+guard", "sumo", "keep-lane", "cruise", "random", "curve-speed", "racing-line"
)  # fmt: skip
"""The table's policies, in run order: the checkpoint alone and behind the cut-in guard,
the highway's baselines and the circuits' (``curve-speed``, ``racing-line``)."""

DEFAULT_POLICIES = RESULT_POLICIES[:-2]
"""What ``results run`` evaluates unless told: all but the circuits' baselines."""

GUARD_SUFFIX = "+guard"

COLUMNS = [
    ("return", "return", 0),
    ("collisions_per_1000s", "coll./1000 s", 2),
    ("offroad", "off-road", 1),
    ("sim_time_s", "episode s", 1),
    ("mean_speed_kmh", "km/h", 1),
    ("traveling_lane_share", "trav. lane", 2),
    ("lane_changes", "lane ch.", 1),
    ("overtakes", "overtakes", 1),
    ("lane_change_gap_m", "gap at change m", 1),
    ("mean_abs_jerk", "jerk m/s³", 2),
    ("min_headway_s", "min headway s", 2),
    ("min_ttc_s", "min TTC s", 1),
    ("held_up_veh_s", "held up veh·s", 0),
]
"""The table's columns: summary metric, header, digits of ``mean ± std``."""

SUMMARY_GLOB = f"*/*/{output_files.SUMMARY}"


def policy_folder(policy: str) -> str:
    """The folder name of a policy's evaluation: ``a3c+guard`` -> ``a3c-guard``."""
    return policy.replace("+", "-")


def run_results(
    out: Path,
    checkpoint: str | Path | None,
    scenarios: Sequence[str | Path] = RESULT_SCENARIOS,
    policies: Sequence[str] = DEFAULT_POLICIES,
    episodes: int = 10,
    seed: int = 1000,
    length_s: float | None = None,
    done: Callable[[str, str, Path], None] | None = None,
    a3c_folder: str = "a3c",
) -> list[Path]:
    """Evaluate each of ``policies`` on each scenario file; returns the folders written.

    Runs scenario by scenario, the policies in :data:`RESULT_POLICIES` order (each one once,
    however often given), every evaluation with ``episodes`` episodes from ``seed`` into
    ``out/<scenario stem>/<policy folder>/``. The ``a3c`` policies act from
    ``checkpoint`` and are written into ``a3c_folder`` (and ``a3c_folder-guard``).
    Scenarios and the checkpoint are files or shipped names
    (:mod:`sumo_rl_drive.builtin`); a folder stands for its ``*.yaml`` files.
    ``length_s`` replaces the scenarios' episode length.
    ``done(scenario, policy, folder)`` is called after each evaluation. Every scenario file
    is loaded before the first evaluation starts, so a bad one stops the run before
    anything is written; so are the seeds and every output folder.
    """
    if episodes < 1:
        raise ConfigError(f"--episodes: {episodes} must be >= 1")
    check_seed(seed, "--seed", last=seed + episodes - 1)
    unknown = [p for p in policies if p not in RESULT_POLICIES]
    if unknown:
        raise ConfigError(
            f"--policy: {unknown[0]!r} unknown; allowed: {', '.join(RESULT_POLICIES)}"
        )
    chosen = [p for p in RESULT_POLICIES if p in policies]
    if not chosen:
        raise ConfigError("--policy: no policy to evaluate")
    if not scenarios:
        raise ConfigError("--scenario: no scenario to evaluate")
    if not checkpoint and any(p.startswith("a3c") for p in chosen):
        raise ConfigError("--checkpoint: required with the a3c policies")
    if checkpoint:
        checkpoint = resolve_checkpoint(checkpoint)
    if not re.fullmatch(NAME_PATTERN, a3c_folder) or a3c_folder.startswith("."):
        raise ConfigError(f"--name: {a3c_folder!r} is not a folder name (letters, digits, .+-_)")
    names: dict[str, Path] = {}
    given: dict[str, str | Path] = {}
    for scenario, file in _scenario_files(scenarios):
        name = file.stem
        if name in names:
            raise ConfigError(
                f"--scenario: {given[name]} and {scenario} would both be evaluated into {name}/"
            )
        names[name], given[name] = file, scenario
        load_scenario(file)
    output_files.check_output_dir(out, "--out", create=False)

    def folder_of(label: str) -> str:
        return policy_folder(label.replace("a3c", a3c_folder, 1))

    for name in names:
        for label in chosen:
            output_files.check_output_dir(out / name / folder_of(label), "--out", create=False)
    folders = []
    for name, file in names.items():
        for label in chosen:
            policy = label.removesuffix(GUARD_SUFFIX)
            folder = out / name / folder_of(label)
            evaluate(
                policy,
                file,
                episodes,
                seed,
                folder,
                checkpoint=checkpoint if policy == "a3c" else None,
                length_s=length_s,
                guard=label.endswith(GUARD_SUFFIX),
            )
            folders.append(folder)
            if done is not None:
                done(name, label, folder)
    return folders


def _scenario_files(scenarios: Sequence[str | Path]) -> list[tuple[str | Path, Path]]:
    """(as given, file) per scenario file; a folder gives its ``*.yaml``, sorted."""
    files: list[tuple[str | Path, Path]] = []
    for scenario in scenarios:
        if Path(scenario).is_dir():
            found = sorted(Path(scenario).glob("*.yaml"))
            if not found:
                raise ConfigError(f"--scenario: {scenario}: no scenario files (*.yaml) in it")
            files += [(f, f) for f in found]
        else:
            files.append((scenario, resolve_scenario(scenario)))
    return files


def results_table(root: Path) -> str:
    """The markdown table of every ``root/<scenario>/<folder>/summary.csv`` (no final
    newline): one row per summary, sorted by scenario and folder, ``mean ± std`` per
    column (``–`` where the metric never occurred, e.g. no lane change)."""
    summaries = sorted(  # not the hidden temporary folders of a running (or killed) evaluate
        p for p in root.glob(SUMMARY_GLOB) if not p.parent.name.startswith(".")
    )
    if not summaries:
        raise ConfigError(f"{root}: no evaluation summaries ({SUMMARY_GLOB})")
    lines = [
        "| scenario | policy | " + " | ".join(c[1] for c in COLUMNS) + " |",
        "|" + "---|" * (len(COLUMNS) + 2),
    ]
    for summary in summaries:
        row = pd.read_csv(summary).iloc[0]
        cells = []
        for col, _, digits in COLUMNS:  # summaries written before a metric existed: –
            mean, std = row.get(f"{col}_mean", float("nan")), row.get(f"{col}_std")
            cells.append("–" if pd.isna(mean) else f"{mean:.{digits}f} ± {std:.{digits}f}")
        label, folder = str(row["policy"]), summary.parent.name
        if folder != policy_folder(label):  # e.g. another checkpoint's a3c evaluation
            label = f"{label} ({folder})"
        lines.append(f"| {summary.parent.parent.name} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def grid_table(root: Path, folders: Sequence[str] | None = None) -> str:
    """One row per scenario, one column per evaluation folder (``folders``, in this order;
    default: every folder found, sorted): ``mean return (C/O)``, with C and O the episodes
    that ended in a collision and off the road, from each ``evaluation.csv`` (no final
    newline). ``–`` where a scenario has no such folder."""
    tables = sorted(
        p for p in root.glob(f"*/*/{output_files.EVALUATION}") if not p.parent.name.startswith(".")
    )
    if not tables:
        raise ConfigError(f"{root}: no evaluations (*/*/{output_files.EVALUATION})")
    cells: dict[str, dict[str, str]] = {}
    for table in tables:
        ev = pd.read_csv(table)
        crashed = int((ev["collisions"] > 0).sum())
        off = int((ev["offroad"] > 0).sum())
        scenario, folder = table.parent.parent.name, table.parent.name
        cells.setdefault(scenario, {})[folder] = f"{ev['return'].mean():.0f} ({crashed}/{off})"
    found = sorted({f for row in cells.values() for f in row})
    columns = list(folders) if folders else found
    lines = [
        "| scenario | " + " | ".join(columns) + " |",
        "|" + "---|" * (len(columns) + 1),
    ]
    for scenario, row in sorted(cells.items()):
        lines.append(f"| {scenario} | " + " | ".join(row.get(c, "–") for c in columns) + " |")
    return "\n".join(lines)


BASELINE_LAP = "curve-speed"
"""The folder :func:`lap_table` compares every other folder's best lap with."""


def lap_table(root: Path, folders: Sequence[str] | None = None) -> str:
    """The circuits' table: one row per scenario, per evaluation folder (``folders``, in
    this order; default: all, sorted) the best lap over its episodes ``[s]`` with the laps
    driven and the episodes that left the track, and each folder's best lap over the
    ``curve-speed`` folder's where both exist (no final newline; ``–``: no such folder,
    no lap)."""
    tables = sorted(
        p for p in root.glob(f"*/*/{output_files.EVALUATION}") if not p.parent.name.startswith(".")
    )
    if not tables:
        raise ConfigError(f"{root}: no evaluations (*/*/{output_files.EVALUATION})")
    best: dict[str, dict[str, float]] = {}
    cells: dict[str, dict[str, str]] = {}
    for table in tables:
        ev = pd.read_csv(table)
        if "best_lap_s" not in ev:
            continue  # written before the lap metrics existed
        scenario, folder = table.parent.parent.name, table.parent.name
        lap = float(ev["best_lap_s"].min())
        off = int((ev["offroad"] > 0).sum())
        best.setdefault(scenario, {})[folder] = lap
        lap_s = "–" if math.isnan(lap) else f"{lap:.1f}"
        cells.setdefault(scenario, {})[folder] = f"{lap_s} ({int(ev['laps'].sum())}/{off})"
    found = sorted({f for row in cells.values() for f in row})
    columns = list(folders) if folders else found
    ratios = [c for c in columns if c != BASELINE_LAP] if BASELINE_LAP in columns else []
    lines = [
        "| scenario | " + " | ".join(columns + [f"{c} / {BASELINE_LAP}" for c in ratios]) + " |",
        "|" + "---|" * (len(columns) + len(ratios) + 1),
    ]
    for scenario, row in sorted(cells.items()):
        laps = best[scenario]
        base = laps.get(BASELINE_LAP, math.nan)
        quotients = [laps.get(c, math.nan) / base for c in ratios]
        shown = [row.get(c, "–") for c in columns] + [
            "–" if math.isnan(q) else f"{q:.3f}" for q in quotients
        ]
        lines.append(f"| {scenario} | " + " | ".join(shown) + " |")
    return "\n".join(lines)
