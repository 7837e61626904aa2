"""``sumo-rl-drive report DIR``: PNG plots of a training run or an evaluation folder."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from sumo_rl_drive import output_files
from sumo_rl_drive.config_files import read_yaml_mapping
from sumo_rl_drive.errors import ConfigError


def write_report(run_dir: Path) -> list[Path]:
    """Training plots (return and collisions with the evaluation curves, the learner's
    curves) and/or evaluation plots."""
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: no such folder")
    output_files.check_output_dir(run_dir, "report", create=False)  # the PNGs go there
    written: list[Path] = []
    training = (run_dir / output_files.PROGRESS).exists() or (
        run_dir / output_files.EPISODES
    ).exists()
    evaluation = (run_dir / output_files.TRAJECTORY).exists()
    if training:
        from sumo_rl_drive.report.plots import plot_training

        written += plot_training(run_dir)
    if evaluation:
        written += _evaluation_plots(run_dir)  # nothing to draw if the ego kept its lane
    if not (training or evaluation):
        raise ConfigError(
            f"{run_dir}: no episodes.csv/progress.csv (training) or trajectory.csv (evaluation)"
        )
    return written


def _evaluation_plots(run_dir: Path) -> list[Path]:
    from sumo_rl_drive.report.passing_track import frame_strip, plot_passing_track

    traj = pd.read_csv(run_dir / output_files.TRAJECTORY)
    net_file, ring_length = _network_of(run_dir)
    if net_file is not None and _is_circuit(run_dir):
        return _circuit_plots(run_dir, traj, net_file)
    out: list[Path] = []
    track = plot_passing_track(traj, run_dir / output_files.PASSING_TRACK_PNG, ring_length)
    if track:
        out.append(track)
        if net_file is not None:
            strip = frame_strip(traj, net_file, run_dir / output_files.OVERTAKE_FRAMES_PNG)
            if strip:
                out.append(strip)
    else:
        print(f"{run_dir}: the ego never changed to the passing lane; no passing track drawn")
    out += _worst_episode(run_dir, traj, net_file, ring_length)
    return out


def _worst_episode(
    run_dir: Path, traj: pd.DataFrame, net_file: Path | None, ring_length: float
) -> list[Path]:
    """The last 16 s of the lowest-return episode (its track, and frames of its end)."""
    from sumo_rl_drive.report.passing_track import episode_end, frame_strip, plot_track

    table = run_dir / output_files.EVALUATION
    if not table.exists() or traj.empty:
        return []
    ev = pd.read_csv(table)
    if ev.empty:
        return []
    worst = ev.loc[ev["return"].idxmin()]
    ep = int(worst["episode"])
    end = episode_end(traj, ep)
    how = "collision" if worst["collisions"] else "road exit" if worst["offroad"] else "end"
    title = (
        f"worst episode {ep} (seed {int(worst['seed'])}, return {worst['return']:.0f}): "
        f"last 16 s to the {how} at {end:.1f} s"
    )
    out = []
    track = plot_track(traj, run_dir / output_files.WORST_TRACK_PNG, ring_length, ep,
                       end - 8.0, 16.0, title)  # fmt: skip
    if track:
        out.append(track)
    if net_file is not None:
        strip = frame_strip(traj, net_file, run_dir / output_files.WORST_FRAMES_PNG,
                            frames=6, spacing_s=1.0, at=(ep, round(end - 2.5, 1)))  # fmt: skip
        if strip:
            out.append(strip)
    return out


def _circuit_plots(run_dir: Path, traj: pd.DataFrame, net_file: Path) -> list[Path]:
    """The line through the course's hairpin and S-curve, the apex offsets printed."""
    from sumo_rl_drive.report.circuit_line import plot_circuit_line
    from sumo_rl_drive.sim.road import road_geometry

    title = f"{run_dir.name}: {net_file.name.removesuffix('.net.xml')}"
    png, offsets = plot_circuit_line(
        traj, road_geometry(net_file), run_dir / output_files.CIRCUIT_LINE_PNG, title
    )
    for name, offset in offsets.items():
        print(f"{run_dir}: {name} apex: {offset:+.2f} m from the centreline (+ inside)")
    if png is None:
        print(
            f"{run_dir}: no {output_files.CIRCUIT_LINE_PNG}: episode 0 passed neither the "
            "course's hairpin nor its S-curve",
            file=sys.stderr,
        )
    return [png] if png else []


def _is_circuit(run_dir: Path) -> bool:
    meta = run_dir / output_files.EVALUATION_META
    return meta.exists() and read_yaml_mapping(meta, "evaluation record").get("circuit") is True


def _network_of(run_dir: Path) -> tuple[Path | None, float]:
    meta = run_dir / output_files.EVALUATION_META
    if meta.exists():
        info = read_yaml_mapping(meta, "evaluation record")
        try:
            return Path(info["network"]), float(info["ring_length_m"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"{meta}: no network / ring_length_m ({exc})") from None
    return None, 1770.0
