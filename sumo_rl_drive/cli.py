"""The ``sumo-rl-drive`` command: argument parsing and calls, nothing else.

Every :class:`~sumo_rl_drive.errors.SumoRlDriveError` becomes one line on stderr and
exit code 2.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from sumo_rl_drive import cli_parser
from sumo_rl_drive.builtin import resolve_checkpoint, resolve_scenario
from sumo_rl_drive.cli_parser import (
    DEFAULT_POLICIES,
    DISTIL_SCENARIOS,
    RESULT_SCENARIOS,
    Handler,
)
from sumo_rl_drive.errors import ConfigError, SumoRlDriveError, enable_crash_traces

if TYPE_CHECKING:
    from sumo_rl_drive.sim.network import DrivingSide


def _network_build(a: argparse.Namespace) -> int:
    from sumo_rl_drive.sim.network import RingSpec, build_network

    sides: tuple[DrivingSide, ...] = ("left", "right") if a.side == "both" else (a.side,)
    if a.course:
        return _course_build(Path(a.course), sides, Path(a.out))
    spec = RingSpec(length_m=a.length, radius_m=a.radius)
    for side in sides:
        out = build_network(spec, side, Path(a.out))
        from sumo_rl_drive.sim.road import RoadGeometry

        length = RoadGeometry.from_net_file(out).length
        print(f"{out}: {side}-hand traffic, centreline {length:.2f} m, curve radius {a.radius:g} m")
    return 0


def _course_build(file: Path, sides: tuple[DrivingSide, ...], out_dir: Path) -> int:
    from sumo_rl_drive.sim.course import build_course, course_summary, load_course
    from sumo_rl_drive.sim.road import RoadGeometry

    spec = load_course(file)
    for side in sides:
        out = build_course(spec, side, out_dir)
        length = RoadGeometry.from_net_file(out).length
        print(f"{out}: {side}-hand, centreline {length:.2f} m, {course_summary(spec)}")
    return 0


def _scenario_check(a: argparse.Namespace) -> int:
    from sumo_rl_drive.scenario_set import (
        ScenarioSet,
        as_set,
        describe_scenario,
        load_scenario_or_set,
    )

    sc = load_scenario_or_set(resolve_scenario(a.file))
    if not isinstance(sc, ScenarioSet):
        print(f"{a.file}: ok ({describe_scenario(sc)}, reward {sc.reward_spec().name})")
        return 0
    print(
        f"{a.file}: ok (set {sc.name}: {len(sc.members)} members, one drawn per episode, "
        f"reward {sc.reward_spec().name})"
    )
    for line in as_set(sc).describe():
        print(f"  {line}")
    return 0


def _scenario_build(a: argparse.Namespace) -> int:
    from sumo_rl_drive.sim.scenario_build import build_scenario_files

    for path in build_scenario_files(resolve_scenario(a.file), Path(a.out), seed=a.seed):
        print(path)
    return 0


def _scenario_list(a: argparse.Namespace) -> int:
    from sumo_rl_drive import builtin

    print(builtin.format_listing(builtin.listing(builtin.SCENARIO)))
    return 0


def _agent_list(a: argparse.Namespace) -> int:
    from sumo_rl_drive import builtin

    rows = [(name, f"--agent       {text}") for name, text in builtin.listing(builtin.AGENT)]
    rows += [(name, f"--checkpoint  {text}") for name, text in builtin.listing(builtin.CHECKPOINT)]
    print(builtin.format_listing(rows))
    return 0


def _reward_plot(a: argparse.Namespace) -> int:
    from sumo_rl_drive.reward import load_reward
    from sumo_rl_drive.reward.plot import plot_reward

    if a.scenario:
        from sumo_rl_drive.scenario import load_scenario

        spec = load_scenario(resolve_scenario(a.scenario)).reward_spec()
    else:
        spec = load_reward(a.preset or "highway-paper", source="--preset")
    print(plot_reward(spec, Path(a.out)))
    return 0


def _bench(a: argparse.Namespace) -> int:
    from sumo_rl_drive.bench import bench_breakdown_cli, bench_env, bench_learner_cli

    if a.breakdown:
        if a.rounds != 1:
            raise ConfigError("bench: --rounds does not go with --breakdown")
        return bench_breakdown_cli(a.scenario, a.agent, a.steps, a.seed, a.checkpoint)
    if a.checkpoint is not None:
        raise ConfigError("bench: --checkpoint goes with --breakdown")
    if a.learner:
        return bench_learner_cli(a.scenario, a.agent, a.steps, a.seed, a.backend, a.rounds)
    return bench_env(a.scenario, a.steps, a.seed, a.rounds)


def _train(a: argparse.Namespace) -> int:
    from sumo_rl_drive.training import EvalOptions, run_training

    with _stoppable():
        return run_training(
            scenario=a.scenario,
            agent=a.agent,
            workers=a.workers,
            steps=a.steps,
            out=Path(a.out),
            seed=a.seed,
            resume=a.resume,
            init_from=resolve_checkpoint(a.init_from) if a.init_from else None,
            progress=not a.no_progress,
            evaluation=EvalOptions(
                a.eval_every, tuple(a.eval_scenario or ()), a.eval_episodes, a.eval_seed
            ),
            tensorboard=a.tensorboard,
            backend=a.backend,
            address=a.address,
        )


@contextlib.contextmanager
def _stoppable() -> Iterator[None]:
    """SIGTERM, and SIGINT even where the shell ignores it (``nohup ... &``), stop the
    block as Ctrl-C does: a training run then saves its checkpoint on ``kill PID``."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    old_term = signal.signal(signal.SIGTERM, interrupt)
    old_int = signal.getsignal(signal.SIGINT)
    if old_int == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old_term)
        signal.signal(signal.SIGINT, old_int)


def _report(a: argparse.Namespace) -> int:
    from sumo_rl_drive.report.run_report import write_report

    if a.compare is not None:
        from sumo_rl_drive.report.plots import compare_runs

        out = Path(a.compare)
        if out.suffix.lower() != ".png":
            raise ConfigError(f"--compare: {out} should be a .png file")
        try:
            table = compare_runs([Path(d) for d in a.dir], out)
        except (FileNotFoundError, ValueError) as e:
            raise ConfigError(f"report --compare: {e}") from e
        print(table.to_string(float_format=lambda x: f"{x:.1f}"))
        print(out)
        return 0
    if len(a.dir) != 1:
        raise ConfigError("report: one folder (several only with --compare PNG)")
    for path in write_report(Path(a.dir[0])):
        print(path)
    return 0


def _distil(a: argparse.Namespace) -> int:
    from sumo_rl_drive import output_files
    from sumo_rl_drive.distillation import DistilConfig, RoundReport, distil

    cfg = DistilConfig(
        rounds=a.rounds,
        episodes_per_round=a.episodes,
        length_s=a.length,
        random_start=a.random_start,
        starts_per_round=a.starts,
        seed=a.seed,
        teacher=a.teacher,
        epochs=a.epochs,
        lr=a.lr,
        lr_final=a.lr_final,
        lateral_weight=a.lateral_weight,
        loss=a.loss,
        brake_weight=a.brake_weight,
        alongside_weight=a.alongside_weight,
        ignored_car_copies=a.ignored_car_copies,
        mirror=a.mirror,
        line_band=a.line_band,
    )
    scenarios = a.scenario or list(DISTIL_SCENARIOS)

    def show(r: RoundReport) -> None:  # as each round ends: a run takes tens of minutes
        print(
            f"round {r.round}: {r.steps} steps, guard relabelled {r.override_share:.2%}, "
            f"{r.collisions} collisions, {r.offroad} off-road, loss {r.loss:.4f}, "
            f"|teacher - student| {r.disagreement:.3f}",
            flush=True,
        )

    distil(a.checkpoint, scenarios, Path(a.out), cfg, agent=a.agent, on_round=show)
    print(f"wrote {a.out} and {output_files.distil_rounds(Path(a.out))}")
    return 0


def _evaluate(a: argparse.Namespace) -> int:
    from sumo_rl_drive.evaluation.evaluate import run_evaluation_cli

    return run_evaluation_cli(a)


def _results_run(a: argparse.Namespace) -> int:
    from sumo_rl_drive.evaluation.results import results_table, run_results

    out = Path(a.out)

    def done(scenario: str, policy: str, folder: Path) -> None:
        print(f"{scenario} {policy}: wrote {folder}", file=sys.stderr, flush=True)

    run_results(
        out,
        a.checkpoint,
        scenarios=a.scenario or list(RESULT_SCENARIOS),
        policies=a.policy or list(DEFAULT_POLICIES),
        episodes=a.episodes,
        seed=a.seed,
        length_s=a.length_s,
        done=done,
        a3c_folder=a.name,
    )
    print(results_table(out))
    return 0


def _results_table(a: argparse.Namespace) -> int:
    from sumo_rl_drive.evaluation.results import grid_table, lap_table, results_table

    if a.grid is not None:
        print(grid_table(Path(a.dir), a.grid))
    elif a.laps is not None:
        print(lap_table(Path(a.dir), a.laps))
    else:
        print(results_table(Path(a.dir)))
    return 0


HANDLERS: dict[str, Handler] = {
    "agent_list": _agent_list,
    "bench": _bench,
    "distil": _distil,
    "evaluate": _evaluate,
    "network_build": _network_build,
    "report": _report,
    "results_run": _results_run,
    "results_table": _results_table,
    "reward_plot": _reward_plot,
    "scenario_build": _scenario_build,
    "scenario_check": _scenario_check,
    "scenario_list": _scenario_list,
    "train": _train,
}


def build_parser() -> argparse.ArgumentParser:
    """The whole command line (:mod:`sumo_rl_drive.cli_parser`)."""
    return cli_parser.build_parser(HANDLERS)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    enable_crash_traces()
    args = build_parser().parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except SumoRlDriveError as e:
        print(f"sumo-rl-drive: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sumo-rl-drive: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the output went to a reader that stopped (`| head`)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no flush error
        return 1


if __name__ == "__main__":
    sys.exit(main())
