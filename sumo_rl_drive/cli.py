"""The ``sumo-rl-drive`` command: argument parsing and calls, nothing else.

Every :class:`~sumo_rl_drive.errors.SumoRlDriveError` becomes one line on stderr and
exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from sumo_rl_drive.errors import SumoRlDriveError

DEFAULT_SCENARIO = "routes/highway.yaml"
DEFAULT_AGENT = "agents/a3c-paper.yaml"
DISTIL_SCENARIOS = tuple(
    f"routes/highway-{name}.yaml" for name in ("curriculum", "sparse", "righthand", "dense")
)
RESULT_SCENARIOS = tuple(
    f"routes/{name}.yaml"
    for name in ("highway", "highway-sparse", "highway-dense", "highway-righthand")
)  # the evaluation table's (as evaluation/results.py's)
RESULT_POLICIES = ("a3c", "a3c+guard", "sumo", "keep-lane", "random")


def _network_build(a: argparse.Namespace) -> int:
    from sumo_rl_drive.sim.network import DrivingSide, RingSpec, build_network

    spec = RingSpec(length_m=a.length, radius_m=a.radius)
    sides: tuple[DrivingSide, ...] = ("left", "right") if a.side == "both" else (a.side,)
    for side in sides:
        out = build_network(spec, side, Path(a.out))
        from sumo_rl_drive.sim.road import RoadGeometry

        length = RoadGeometry.from_net_file(out).length
        print(f"{out}: {side}-hand traffic, centreline {length:.2f} m, curve radius {a.radius:g} m")
    return 0


def _scenario_check(a: argparse.Namespace) -> int:
    from sumo_rl_drive.scenario import load_scenario

    sc = load_scenario(a.file)
    t = sc.traffic
    print(
        f"{a.file}: ok ({sc.name}: {sc.network.driving_side}-hand, traveling "
        f"{t.traveling.speed_kmh:g} km/h × {t.traveling.density_per_km} /km, passing "
        f"{t.passing.speed_kmh:g} km/h × {t.passing.density_per_km} /km, "
        f"reward {sc.reward_spec().name})"
    )
    return 0


def _scenario_build(a: argparse.Namespace) -> int:
    from sumo_rl_drive.sim.scenario_build import build_scenario_files

    for path in build_scenario_files(Path(a.file), Path(a.out), seed=a.seed):
        print(path)
    return 0


def _reward_plot(a: argparse.Namespace) -> int:
    from sumo_rl_drive.reward import load_reward
    from sumo_rl_drive.reward.plot import plot_reward

    if a.scenario:
        from sumo_rl_drive.scenario import load_scenario

        spec = load_scenario(a.scenario).reward_spec()
    else:
        spec = load_reward(a.preset or "highway-paper", source="--preset")
    print(plot_reward(spec, Path(a.out)))
    return 0


def _bench(a: argparse.Namespace) -> int:
    from sumo_rl_drive.bench import bench_env, bench_learner_cli

    if a.learner:
        return bench_learner_cli(a.scenario, a.agent, a.steps, a.seed)
    return bench_env(a.scenario, a.steps, a.seed)


def _train(a: argparse.Namespace) -> int:
    from sumo_rl_drive.training import run_training

    return run_training(
        scenario=a.scenario,
        agent=a.agent,
        workers=a.workers,
        steps=a.steps,
        out=Path(a.out),
        seed=a.seed,
        resume=a.resume,
        init_from=Path(a.init_from) if a.init_from else None,
        progress=not a.no_progress,
    )


def _report(a: argparse.Namespace) -> int:
    from sumo_rl_drive.report.run_report import write_report

    for path in write_report(Path(a.dir)):
        print(path)
    return 0


def _distil(a: argparse.Namespace) -> int:
    from sumo_rl_drive import output_files
    from sumo_rl_drive.distillation import DistilConfig, distil_guard

    cfg = DistilConfig(
        rounds=a.rounds, episodes_per_round=a.episodes, starts_per_round=a.starts, seed=a.seed
    )
    scenarios = a.scenario or list(DISTIL_SCENARIOS)
    for r in distil_guard(a.checkpoint, scenarios, Path(a.out), cfg):
        print(
            f"round {r.round}: {r.steps} steps, guard relabelled {r.override_share:.2%}, "
            f"{r.collisions} collisions, {r.offroad} off-road, loss {r.loss:.4f}"
        )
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
        policies=a.policy or list(RESULT_POLICIES),
        episodes=a.episodes,
        seed=a.seed,
        length_s=a.length_s,
        done=done,
    )
    print(results_table(out))
    return 0


def _results_table(a: argparse.Namespace) -> int:
    from sumo_rl_drive.evaluation.results import results_table

    print(results_table(Path(a.dir)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The whole command line."""
    p = argparse.ArgumentParser(prog="sumo-rl-drive", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    net = sub.add_parser("network", help="the ring network").add_subparsers(
        dest="action", required=True
    )
    nb = net.add_parser("build", help="write the ring's plain XML and build it with netconvert")
    nb.add_argument("--radius", type=float, default=200.0, help="curve radius [m] (default 200)")
    nb.add_argument(
        "--length", type=float, default=1770.0, help="centreline length [m] (default 1770)"
    )
    nb.add_argument(
        "--side", choices=("left", "right", "both"), default="both", help="driving side"
    )
    nb.add_argument("--out", default="networks", help="output folder (default networks/)")
    nb.set_defaults(func=_network_build)

    sc = sub.add_parser("scenario", help="scenario files").add_subparsers(
        dest="action", required=True
    )
    chk = sc.add_parser("check", help="validate a scenario file")
    chk.add_argument("file")
    chk.set_defaults(func=_scenario_check)
    bld = sc.add_parser("build", help="write .net.xml, .rou.xml and .sumocfg for sumo-gui")
    bld.add_argument("file")
    bld.add_argument("--out", required=True, help="output folder")
    bld.add_argument(
        "--seed", type=int, default=None, help="placement seed (default: the scenario's)"
    )
    bld.set_defaults(func=_scenario_build)

    rw = sub.add_parser("reward", help="reward specs").add_subparsers(dest="action", required=True)
    rp = rw.add_parser("plot", help="draw the evaluation functions and the risk map")
    g = rp.add_mutually_exclusive_group()
    g.add_argument("--preset", help="a preset name (default highway-paper)")
    g.add_argument("--scenario", help="a scenario file whose reward to draw")
    rp.add_argument("--out", required=True, help="PNG file")
    rp.set_defaults(func=_reward_plot)

    be = sub.add_parser("bench", help="measure env and SUMO speed (or the learner with --learner)")
    be.add_argument("--scenario", default=DEFAULT_SCENARIO)
    be.add_argument("--agent", default=DEFAULT_AGENT, help="agent file (with --learner)")
    be.add_argument("--steps", type=int, default=5000, help="steps per measurement")
    be.add_argument("--seed", type=int, default=0)
    be.add_argument("--learner", action="store_true", help="A3C with 1 and 2 workers vs bare env")
    be.set_defaults(func=_bench)

    tr = sub.add_parser("train", help="train A3C headless")
    tr.add_argument("--scenario", default=DEFAULT_SCENARIO)
    tr.add_argument("--agent", default=DEFAULT_AGENT)
    tr.add_argument("--workers", type=int, default=2)
    tr.add_argument("--steps", type=int, default=1_000_000, help="global step budget")
    tr.add_argument("--out", required=True, help="run folder (CSVs, checkpoint, plots)")
    tr.add_argument("--seed", type=int, default=0)
    start = tr.add_mutually_exclusive_group()
    start.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    start.add_argument(
        "--init-from",
        metavar="CHECKPOINT",
        help="fine-tune: a new run that starts from this checkpoint's weights",
    )
    tr.add_argument("--no-progress", action="store_true", help="no progress bar")
    tr.set_defaults(func=_train)

    rep = sub.add_parser("report", help="PNG plots of a training or evaluation folder")
    rep.add_argument("dir")
    rep.set_defaults(func=_report)

    di = sub.add_parser("distil", help="teach a checkpoint's actor the cut-in guard (DAgger)")
    di.add_argument("--checkpoint", required=True, help="the A3C checkpoint to start from")
    di.add_argument(
        "--scenario",
        action="append",
        help=f"scenario to drive, repeat for several (default: {' '.join(DISTIL_SCENARIOS)})",
    )
    di.add_argument("--rounds", type=int, default=8)
    di.add_argument("--episodes", type=int, default=60, help="30 s episodes driven per round")
    di.add_argument(
        "--starts", type=int, default=80, help="6 s episodes (starts) driven per round, after them"
    )
    di.add_argument("--seed", type=int, default=3000, help="seed of the first episode")
    di.add_argument("--out", required=True, help="checkpoint file to write")
    di.set_defaults(func=_distil)

    ev = sub.add_parser("evaluate", help="score a policy or a baseline on a scenario")
    ev.add_argument("--policy", choices=("a3c", "sumo", "keep-lane", "random"), required=True)
    ev.add_argument("--checkpoint", help="checkpoint file (a3c)")
    ev.add_argument("--scenario", default=DEFAULT_SCENARIO)
    ev.add_argument("--episodes", type=int, default=10)
    ev.add_argument("--seed", type=int, default=1000)
    ev.add_argument("--length-s", type=float, help="episode length [s] instead of the scenario's")
    ev.add_argument(
        "--guard",
        action="store_true",
        help="veto lane changes in front of faster cars (a rule, reported as POLICY+guard)",
    )
    ev.add_argument("--out", required=True)
    ev.set_defaults(func=_evaluate)

    res = sub.add_parser(
        "results", help="the evaluation table: every policy on every scenario"
    ).add_subparsers(dest="action", required=True)
    rr = res.add_parser(
        "run",
        help="evaluate the policies on the scenarios into DIR/SCENARIO/POLICY/, print the table",
    )
    rr.add_argument(
        "--checkpoint",
        required=True,
        metavar="F",
        help="checkpoint file the a3c and a3c+guard policies act from (required)",
    )
    rr.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="output folder (required): one evaluation folder per scenario file stem and "
        "policy, + written as -, e.g. DIR/highway/a3c-guard/",
    )
    rr.add_argument(
        "--scenario",
        action="append",
        metavar="F",
        help=f"scenario file, repeat for several (default: {' '.join(RESULT_SCENARIOS)})",
    )
    rr.add_argument(
        "--policy",
        action="append",
        choices=RESULT_POLICIES,
        metavar="P",
        help=f"policy to evaluate, one of {' '.join(RESULT_POLICIES)}; repeat for several "
        "(default: all five)",
    )
    rr.add_argument(
        "--episodes", type=int, default=10, metavar="K", help="episodes per evaluation (default 10)"
    )
    rr.add_argument(
        "--seed",
        type=int,
        default=1000,
        metavar="S",
        help="seed of episode 0, episode k uses S + k (default 1000)",
    )
    rr.add_argument(
        "--length-s",
        type=float,
        metavar="S",
        help="episode length [s] (default: each scenario's)",
    )
    rr.set_defaults(func=_results_run)
    rt = res.add_parser("table", help="print the evaluation table of a results run's folder")
    rt.add_argument("dir", metavar="DIR", help="the folder of `results run --out DIR`")
    rt.set_defaults(func=_results_table)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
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


if __name__ == "__main__":
    sys.exit(main())
