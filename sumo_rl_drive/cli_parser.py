"""The ``sumo-rl-drive`` command line: every command, option, default and help text.

:mod:`sumo_rl_drive.cli` holds what each command does; this module only says what it
takes. The defaults are shipped names (:mod:`sumo_rl_drive.builtin`).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping

from sumo_rl_drive.builtin import DEFAULT_AGENT, DEFAULT_CHECKPOINT, DEFAULT_SCENARIO

Handler = Callable[[argparse.Namespace], int]

DISTIL_SCENARIOS = tuple(
    f"highway-{name}" for name in ("curriculum", "sparse", "righthand", "dense")
)  # shipped scenario names
RESULT_SCENARIOS = (
    "highway",
    "highway-sparse",
    "highway-dense",
    "highway-righthand",
)  # the evaluation table's (as evaluation/results.py's)
RESULT_POLICIES = (
    "a3c", "a3c+guard", "sumo", "keep-lane", "cruise", "random", "curve-speed", "racing-line"
)  # fmt: skip
DEFAULT_POLICIES = RESULT_POLICIES[:-2]  # results run's unless told (as results.py's)

SCENARIO_ARG = "FILE|NAME"
SCENARIO_HELP = "a scenario file, or the name of a shipped one (`scenario list`)"
AGENT_HELP = "an agent file, or the name of a shipped one (`agent list`)"
CHECKPOINT_HELP = "a checkpoint file, or the name of a shipped policy (`agent list`)"


def build_parser(handlers: Mapping[str, Handler]) -> argparse.ArgumentParser:
    """The whole command line; ``handlers`` maps each command (``network_build``, …) to
    the function that runs it."""
    p = argparse.ArgumentParser(
        prog="sumo-rl-drive",
        description="Reinforcement learning for highway cruising on SUMO traffic.",
        epilog="Scenario, agent and checkpoint options take a file path, or the bare name of "
        "a shipped file (no / and no extension): `scenario list`, `agent list`.",
    )
    sub = p.add_subparsers(dest="command", required=True)

    net = sub.add_parser("network", help="the ring network").add_subparsers(
        dest="action", required=True
    )
    nb = net.add_parser("build", help="write the ring's plain XML and build it with netconvert")
    nb.add_argument(
        "--radius",
        type=float,
        default=200.0,
        metavar="M",
        help="curve radius [m] (default: %(default)g)",
    )
    nb.add_argument(
        "--length",
        type=float,
        default=1770.0,
        metavar="M",
        help="centreline length [m] (default: %(default)g)",
    )
    nb.add_argument(
        "--course",
        metavar="FILE",
        help="build a circuit from a course file (straights, arcs, S-curves, hairpins; "
        "docs/circuits.md) instead of the oval ring; --radius and --length do not apply "
        "(default: the ring)",
    )
    nb.add_argument(
        "--side",
        choices=("left", "right", "both"),
        default="both",
        help="driving side: left, right or both (default: %(default)s)",
    )
    nb.add_argument(
        "--out",
        default="networks",
        metavar="DIR",
        help="output folder (default: %(default)s/ in the current directory)",
    )
    nb.set_defaults(func=handlers["network_build"])

    sc = sub.add_parser("scenario", help="scenario files").add_subparsers(
        dest="action", required=True
    )
    chk = sc.add_parser("check", help="validate a scenario file")
    chk.add_argument("file", metavar=SCENARIO_ARG, help=f"{SCENARIO_HELP} (required)")
    chk.set_defaults(func=handlers["scenario_check"])
    bld = sc.add_parser("build", help="write .net.xml, .rou.xml and .sumocfg for sumo-gui")
    bld.add_argument("file", metavar=SCENARIO_ARG, help=f"{SCENARIO_HELP} (required)")
    bld.add_argument(
        "--out", required=True, metavar="DIR", help="output folder (required; created)"
    )
    bld.add_argument(
        "--seed",
        type=int,
        default=None,
        metavar="S",
        help="traffic placement seed (default: the scenario's seed)",
    )
    bld.set_defaults(func=handlers["scenario_build"])
    sl = sc.add_parser("list", help="the shipped scenarios' names, one line each")
    sl.set_defaults(func=handlers["scenario_list"])

    ag = sub.add_parser("agent", help="agent files and policies").add_subparsers(
        dest="action", required=True
    )
    al = ag.add_parser(
        "list",
        help="the shipped agent files' and policy checkpoints' names, one line each",
    )
    al.set_defaults(func=handlers["agent_list"])

    rw = sub.add_parser("reward", help="reward specs").add_subparsers(dest="action", required=True)
    rp = rw.add_parser("plot", help="draw the evaluation functions and the risk map")
    g = rp.add_mutually_exclusive_group()
    g.add_argument(
        "--preset",
        metavar="NAME",
        help="a reward preset's name (default: highway-paper, unless --scenario is given)",
    )
    g.add_argument(
        "--scenario",
        metavar=SCENARIO_ARG,
        help=f"draw this scenario's reward: {SCENARIO_HELP} (default: none, the preset)",
    )
    rp.add_argument("--out", required=True, metavar="FILE", help="PNG file to write (required)")
    rp.set_defaults(func=handlers["reward_plot"])

    be = sub.add_parser("bench", help="measure env and SUMO speed (or the learner with --learner)")
    be.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        metavar=SCENARIO_ARG,
        help=f"{SCENARIO_HELP} (default: %(default)s)",
    )
    be.add_argument(
        "--agent",
        default=DEFAULT_AGENT,
        metavar="FILE|NAME",
        help=f"with --learner: {AGENT_HELP} (default: %(default)s)",
    )
    be.add_argument(
        "--steps",
        type=int,
        default=5000,
        metavar="N",
        help="steps per measurement (default: %(default)s)",
    )
    be.add_argument("--seed", type=int, default=0, metavar="S", help="seed (default: %(default)s)")
    be.add_argument(
        "--learner",
        action="store_true",
        help="measure A3C with 1 and 2 workers against the bare env (default: off, the env "
        "against raw SUMO)",
    )
    be.add_argument(
        "--backend",
        choices=("mp", "ray"),
        default="mp",
        help="with --learner: ray also measures 2 workers on the Ray backend and prints "
        "ray_over_mp (default: %(default)s)",
    )
    be.add_argument(
        "--rounds",
        type=int,
        default=1,
        metavar="N",
        help="repeat the measurements N times and print the medians, each ratio the "
        "median of the rounds' own (the env's or, with --learner, the learner's; "
        "default: %(default)s)",
    )
    be.add_argument(
        "--breakdown",
        action="store_true",
        help="where a training step's time goes: the worker loop of the agent in this "
        "process, µs per step per part (default: off)",
    )
    be.add_argument(
        "--checkpoint",
        metavar="FILE",
        help="with --breakdown: start from this checkpoint's agent, weights and optimizer "
        "statistics (a resumed run's state) instead of fresh networks (default: fresh)",
    )
    be.set_defaults(func=handlers["bench"])

    tr = sub.add_parser("train", help="train A3C headless")
    tr.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        metavar=SCENARIO_ARG,
        help=f"{SCENARIO_HELP}, or a scenario set file (a member drawn per episode) "
        "(default: %(default)s)",
    )
    tr.add_argument(
        "--agent",
        default=DEFAULT_AGENT,
        metavar="FILE|NAME",
        help=f"{AGENT_HELP} (default: %(default)s)",
    )
    tr.add_argument(
        "--workers",
        type=int,
        default=2,
        metavar="N",
        help="worker processes, one env each (default: %(default)s)",
    )
    tr.add_argument(
        "--steps",
        type=int,
        default=1_000_000,
        metavar="N",
        help="global step budget, over all sessions of the run (default: %(default)s)",
    )
    tr.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="run folder: CSVs, checkpoint, config.yaml (required)",
    )
    tr.add_argument(
        "--seed", type=int, default=0, metavar="S", help="run seed (default: %(default)s)"
    )
    start = tr.add_mutually_exclusive_group()
    start.add_argument(
        "--resume",
        action="store_true",
        help="continue the run from DIR/checkpoint.pt (default: off, a fresh run)",
    )
    start.add_argument(
        "--init-from",
        metavar="FILE|NAME",
        help=f"fine-tune: a new run that starts from this checkpoint's weights; "
        f"{CHECKPOINT_HELP} (default: none, fresh weights)",
    )
    tr.add_argument(
        "--no-progress", action="store_true", help="no progress bar (default: a progress bar)"
    )
    ev_group = tr.add_argument_group("evaluation during training (evaluations.csv, best.pt)")
    ev_group.add_argument(
        "--eval-every",
        type=int,
        default=200_000,
        metavar="N",
        help="evaluate the current weights every N global steps and at the end; 0: never "
        "(default: %(default)s)",
    )
    ev_group.add_argument(
        "--eval-scenario",
        nargs="+",
        metavar="FILE|NAME",
        help=f"scenarios to evaluate on, {SCENARIO_HELP}; a set file stands for its members "
        "(default: the training scenario)",
    )
    ev_group.add_argument(
        "--eval-episodes",
        type=int,
        default=5,
        metavar="K",
        help="episodes per scenario, the policy's mean action (default: %(default)s)",
    )
    ev_group.add_argument(
        "--eval-seed",
        type=int,
        default=1_000_000,
        metavar="S",
        help="seeds S..S+K-1, the same at every evaluation; the workers' seeds are drawn "
        "from the run seed (default: %(default)s)",
    )
    tr.add_argument(
        "--tensorboard",
        action="store_true",
        help="also write the scalars as TensorBoard events into DIR/tensorboard (needs "
        "pip install -e '.[tensorboard]'; default: off)",
    )
    tr.add_argument(
        "--backend",
        choices=("mp", "ray"),
        default="mp",
        help="where the workers run: mp, processes of this machine sharing memory; ray, "
        "Ray actors with a parameter server (pip install -e '.[ray]') (default: %(default)s)",
    )
    tr.add_argument(
        "--address",
        metavar="ADDR",
        help="with --backend ray: join this Ray cluster (`ray start --head` prints it; "
        "default: start a local Ray with one CPU per worker)",
    )
    tr.set_defaults(func=handlers["train"])

    rep = sub.add_parser("report", help="PNG plots of a training or evaluation folder")
    rep.add_argument(
        "dir",
        metavar="DIR",
        nargs="+",
        help="a `train --out` or `evaluate --out` folder (required; several with --compare)",
    )
    rep.add_argument(
        "--compare",
        metavar="PNG",
        help="instead: the learning curves of the `train --out` folders DIR ... in one plot "
        "(mean return per 50,000 steps), written to PNG and beside it as CSV; a DIR that is "
        "such a CSV adds the runs it holds (default: the plots of one DIR)",
    )
    rep.set_defaults(func=handlers["report"])

    di = sub.add_parser(
        "distil", help="teach a checkpoint's actor a teacher's driving (DAgger, see --teacher)"
    )
    start = di.add_mutually_exclusive_group(required=True)
    start.add_argument(
        "--checkpoint",
        metavar="FILE|NAME",
        help=f"the A3C checkpoint to start from: {CHECKPOINT_HELP} (this or --agent is required)",
    )
    start.add_argument(
        "--agent",
        metavar="FILE|NAME",
        help="or an agent file (or a shipped agent's name): its fresh networks, seeded by "
        "--seed, with a rule --teacher (this or --checkpoint is required)",
    )
    di.add_argument(
        "--scenario",
        action="append",
        metavar=SCENARIO_ARG,
        help=f"scenario to drive, repeat for several: {SCENARIO_HELP}, or a set file (its "
        f"members) (default: {' '.join(DISTIL_SCENARIOS)})",
    )
    di.add_argument(
        "--teacher",
        choices=("guard", "cruise", "curve-speed", "racing-line"),
        default="guard",
        help="guard: the checkpoint's own policy behind the cut-in guard; cruise, "
        "curve-speed, racing-line: the rule drivers of evaluate --policy (the circuits' two "
        "with a grip margin and as far as the rays see) (default: %(default)s)",
    )
    di.add_argument(
        "--rounds", type=int, default=8, metavar="N", help="DAgger rounds (default: %(default)s)"
    )
    di.add_argument(
        "--episodes",
        type=int,
        default=60,
        metavar="N",
        help="episodes of --length driven per round (default: %(default)s)",
    )
    di.add_argument(
        "--length",
        type=float,
        default=30.0,
        metavar="S",
        help="length of those episodes [s] (default: %(default)s)",
    )
    di.add_argument(
        "--random-start",
        action="store_true",
        help="start every episode anywhere on the road, not where the scenario says "
        "(default: the scenario's start)",
    )
    di.add_argument(
        "--starts",
        type=int,
        default=80,
        metavar="N",
        help="6 s episodes (starts) driven per round, after them (default: %(default)s)",
    )
    di.add_argument(
        "--epochs",
        type=int,
        default=8,
        metavar="N",
        help="passes over all data after each round (default: %(default)s)",
    )
    di.add_argument(
        "--lr", type=float, default=1e-4, metavar="LR", help="Adam's step (default: %(default)s)"
    )
    di.add_argument(
        "--lateral-weight",
        type=float,
        default=1.0,
        metavar="W",
        help="loss weight of the lateral action against the longitudinal (default: %(default)s)",
    )
    di.add_argument(
        "--brake-weight",
        type=float,
        default=0.0,
        metavar="W",
        help="with a rule teacher, a sample's longitudinal label weighs 1 + W x the "
        "teacher's braking (-a_x in action units): hard braking, rare in the data, counts "
        "more (default: %(default)s)",
    )
    di.add_argument(
        "--alongside-weight",
        type=float,
        default=0.0,
        metavar="W",
        help="with a rule teacher, a sample's lateral label weighs 1 + W where a car of "
        "the other lane is within 30 m ahead or behind: the lane choices that decide a "
        "crash, rare in the data, count more (default: %(default)s)",
    )
    di.add_argument(
        "--ignored-car-copies",
        type=int,
        default=0,
        metavar="K",
        help="with --teacher cruise, each state where the rule looks at no car but its "
        "leader (in the traveling lane, behind no leader worth passing) is also fitted K "
        "times with the other cars (the passing lane's, those behind) moved, re-timed or "
        "gone, same label and sharing its weight: the student's speed stops following cars "
        "the rule does not look at (default: %(default)s)",
    )
    di.add_argument(
        "--loss",
        choices=("mse", "l1", "smooth-l1"),
        default="mse",
        help="the fit's error per action: squared (mse: the mean of the labels where the "
        "teacher's choice is not a function of what the student sees), absolute (l1: "
        "their median, one of the teacher's choices, e.g. a lane, not the line between "
        "two) or smooth-l1 (absolute beyond 0.05, squared within: the median, settled "
        "on precisely) (default: %(default)s)",
    )
    di.add_argument(
        "--mirror",
        action="store_true",
        help="also fit every sample in its mirror image (left and right swapped): circuits "
        "only (default: off)",
    )
    di.add_argument(
        "--line-band",
        type=float,
        default=0.5,
        metavar="P",
        help="with --teacher racing-line, the line's band |p| <= P (p: -1 .. 1 from edge to "
        "edge): a narrower line leaves the student more of the track (default: %(default)s)",
    )
    di.add_argument(
        "--lr-final",
        type=float,
        metavar="LR",
        help="Adam's step in the last round, geometric from --lr (default: --lr throughout)",
    )
    di.add_argument(
        "--seed",
        type=int,
        default=3000,
        metavar="S",
        help="seed of the first episode (default: %(default)s)",
    )
    di.add_argument(
        "--out",
        required=True,
        metavar="FILE",
        help="checkpoint file to write, F.pt; the rounds go to F.csv (required)",
    )
    di.set_defaults(func=handlers["distil"])

    ev = sub.add_parser("evaluate", help="score a policy or a baseline on a scenario")
    ev.add_argument(
        "--policy",
        choices=("a3c", "sumo", "keep-lane", "cruise", "curve-speed", "racing-line", "random"),
        required=True,
        help="a3c (a checkpoint's policy), sumo (SUMO's driver), keep-lane, cruise (a rule driver "
        "that overtakes), curve-speed (circuits: the centreline at the grip's speed profile), "
        "racing-line (the same on the least-bent line within |p| <= 0.5) or random (required)",
    )
    ev.add_argument(
        "--checkpoint",
        metavar="FILE|NAME",
        help=f"with --policy a3c: {CHECKPOINT_HELP} (default: {DEFAULT_CHECKPOINT}, the "
        "shipped policy)",
    )
    ev.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        metavar=SCENARIO_ARG,
        help=f"{SCENARIO_HELP} (default: %(default)s)",
    )
    ev.add_argument(
        "--episodes",
        type=int,
        default=10,
        metavar="K",
        help="episodes to drive (default: %(default)s)",
    )
    ev.add_argument(
        "--seed",
        type=int,
        default=1000,
        metavar="S",
        help="seed of episode 0, episode k uses S + k (default: %(default)s)",
    )
    ev.add_argument(
        "--length-s",
        type=float,
        metavar="S",
        help="episode length [s] (default: the scenario's)",
    )
    ev.add_argument(
        "--guard",
        action="store_true",
        help="veto lane changes in front of faster cars (a rule, reported as POLICY+guard; "
        "default: off)",
    )
    ev.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="output folder: evaluation.csv, summary.csv, trajectory.csv (required)",
    )
    ev.set_defaults(func=handlers["evaluate"])

    res = sub.add_parser(
        "results", help="the evaluation table: every policy on every scenario"
    ).add_subparsers(dest="action", required=True)
    rr = res.add_parser(
        "run",
        help="evaluate the policies on the scenarios into DIR/SCENARIO/POLICY/, print the table",
    )
    rr.add_argument(
        "--checkpoint",
        metavar="FILE|NAME",
        help=f"the checkpoint the a3c and a3c+guard policies act from: {CHECKPOINT_HELP} "
        "(required with them)",
    )
    rr.add_argument(
        "--name",
        default="a3c",
        metavar="NAME",
        help="folder name of the a3c policies' evaluations, so that several checkpoints "
        "share one table: DIR/SCENARIO/NAME/ and NAME-guard/, rows 'a3c (NAME)' "
        "(default: %(default)s)",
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
        metavar=SCENARIO_ARG,
        help=f"{SCENARIO_HELP}, or a folder of them (every *.yaml in it); repeat for "
        f"several (default: {' '.join(RESULT_SCENARIOS)})",
    )
    rr.add_argument(
        "--policy",
        action="append",
        choices=RESULT_POLICIES,
        metavar="P",
        help=f"policy to evaluate, one of {' '.join(RESULT_POLICIES)}; repeat for several "
        f"(default: {' '.join(DEFAULT_POLICIES)})",
    )
    rr.add_argument(
        "--episodes",
        type=int,
        default=10,
        metavar="K",
        help="episodes per evaluation (default: %(default)s)",
    )
    rr.add_argument(
        "--seed",
        type=int,
        default=1000,
        metavar="S",
        help="seed of episode 0, episode k uses S + k (default: %(default)s)",
    )
    rr.add_argument(
        "--length-s",
        type=float,
        metavar="S",
        help="episode length [s] (default: each scenario's)",
    )
    rr.set_defaults(func=handlers["results_run"])
    rt = res.add_parser("table", help="print the evaluation table of a results run's folder")
    rt.add_argument("dir", metavar="DIR", help="the folder of `results run --out DIR` (required)")
    rt.add_argument(
        "--grid",
        nargs="*",
        metavar="FOLDER",
        help="one row per scenario and a column per policy folder (these, in order; none "
        "given: all): mean return (episodes ending in a collision / off the road) "
        "(default: the long table, a row per scenario and policy)",
    )
    rt.add_argument(
        "--laps",
        nargs="*",
        metavar="FOLDER",
        help="the circuits' table: one row per course, per policy folder (these, in order; "
        "none given: all) the best lap [s] (laps driven / episodes off the track) and its "
        "ratio to the curve-speed folder's (default: the long table)",
    )
    rt.set_defaults(func=handlers["results_table"])
    return p
