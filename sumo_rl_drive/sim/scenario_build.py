"""``scenario build``: the files that let ``sumo-gui`` show a scenario's traffic."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from sumo_rl_drive.output_files import check_output_dir
from sumo_rl_drive.scenario import load_scenario
from sumo_rl_drive.seeds import check_seed
from sumo_rl_drive.sim.road import RoadGeometry
from sumo_rl_drive.sim.routes import plan_traffic, write_route_file, write_sumocfg


def build_scenario_files(scenario_file: Path, out_dir: Path, seed: int | None = None) -> list[Path]:
    """Write ``NAME.net.xml``, ``NAME.rou.xml`` and ``NAME.sumocfg`` into ``out_dir``.

    The seed, the output folder and the scenario are checked first and the files are
    written to a temporary folder and moved in whole, so a bad input writes nothing.
    """
    if seed is not None:
        check_seed(seed, "--seed")
    check_output_dir(out_dir, "--out", create=False)
    sc = load_scenario(scenario_file)
    geometry = RoadGeometry.from_net_file(sc.network_path)
    plan = plan_traffic(
        sc, geometry, np.random.default_rng(sc.seed if seed is None else seed), tag="v"
    )
    ego = sc.ego.vehicle_params()
    out_dir.mkdir(parents=True, exist_ok=True)
    names = [f"{sc.name}.net.xml", f"{sc.name}.rou.xml", f"{sc.name}.sumocfg"]
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=".build-") as tmp:
        t = Path(tmp)
        shutil.copyfile(sc.network_path, t / names[0])
        write_route_file(t / names[1], sc, geometry, ego.length, ego.width, plan)
        write_sumocfg(t / names[2], t / names[0], t / names[1], sc.episode.step_length_s, sc.seed)
        for name in names:
            (t / name).replace(out_dir / name)
    return [out_dir / n for n in names]
