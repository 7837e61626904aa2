"""Training plots: written atomically as PNGs from the CSVs, and tolerant of no data."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from sumo_rl_drive.a3c.episodes import EPISODE_COLUMNS
from sumo_rl_drive.a3c.run_stats import PROGRESS_COLUMNS
from sumo_rl_drive.cli import main
from sumo_rl_drive.report.plots import compare_runs, plot_training

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _write_run(run: Path) -> None:
    eps = [",".join(EPISODE_COLUMNS)]
    for i in range(1, 41):
        eps.append(f"{i % 2},{i},{i * 25},25,2.5,{i * 0.5},time_limit,0,100.0,{i * 0.1}")
    (run / "episodes.csv").write_text("\n".join(eps) + "\n1,41,10")  # torn last line
    prog = [",".join(PROGRESS_COLUMNS)]
    for k in range(1, 5):
        prog.append(f"{k * 250},{k * 10},{k * 25.0},{k * 2.0},{4.0 / k},1000.0,{k * 1.0}")
    prog.append("1250,50,125.0,,,900.0,5.0")  # a window without episodes
    (run / "progress.csv").write_text("\n".join(prog) + "\n")


def test_plots_are_pngs_in_the_run_dir(tmp_path: Path) -> None:
    _write_run(tmp_path)
    paths = plot_training(tmp_path)
    assert [p.name for p in paths] == ["return.png", "collisions.png"]
    for p in paths:
        assert p.parent == tmp_path
        assert p.read_bytes()[:8] == PNG_MAGIC
        assert p.stat().st_size > 5000
    assert sorted(q.name for q in tmp_path.iterdir()) == [
        "collisions.png",
        "episodes.csv",
        "progress.csv",
        "return.png",
    ]  # no temp files


def test_run_without_data_still_gets_plots(tmp_path: Path) -> None:
    (tmp_path / "episodes.csv").write_text(",".join(EPISODE_COLUMNS) + "\n")
    paths = plot_training(tmp_path)
    assert all(p.read_bytes()[:8] == PNG_MAGIC for p in paths)


def test_not_a_directory(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        plot_training(tmp_path / "missing")


def test_learner_and_evaluation_curves(tmp_path: Path) -> None:
    from sumo_rl_drive.a3c.periodic_eval import EVALUATION_COLUMNS
    from sumo_rl_drive.a3c.run_stats import LEARNER_COLUMNS

    _write_run(tmp_path)
    learner = [",".join(LEARNER_COLUMNS)]
    for k in range(1, 5):
        learner.append(f"{k * 250},{10 * k},0.0,{-0.1 * k},{1.0 / k},1.2,{5.0 * k},3.0,2.0,{k}")
    learner.append("1250,0,,,,,,,,5.0")  # a window without updates
    (tmp_path / "learner.csv").write_text("\n".join(learner) + "\n")
    evals = [",".join(EVALUATION_COLUMNS)]
    for k in range(1, 4):
        evals.append(f"{k * 400},highway,5,{100.0 * k},{3 - k},0,{1.0 * (3 - k)},100.0,{k}")
    (tmp_path / "evaluations.csv").write_text("\n".join(evals) + "\n")
    paths = plot_training(tmp_path)
    assert [p.name for p in paths] == ["return.png", "collisions.png", "learner.png"]
    assert all(p.read_bytes()[:8] == PNG_MAGIC and p.stat().st_size > 5000 for p in paths)


def test_compare_bins_each_run_and_writes_png_and_csv(tmp_path: Path) -> None:
    runs = [tmp_path / "a", tmp_path / "b"]
    for run in runs:
        run.mkdir()
        _write_run(run)  # episodes end at steps 25 .. 1000, return i * 0.5
    (runs[1] / "episodes.csv").write_text(
        ",".join(EPISODE_COLUMNS) + "\n0,1,300,25,2.5,7.0,time_limit,0,100.0,0.1\n"
    )
    out = tmp_path / "cmp.png"
    table = compare_runs(runs, out, bin_steps=500)
    assert list(table.columns) == ["a", "b"] and list(table.index) == [500, 1000]
    # run a: steps 25..500 are i = 1..20 (mean return 5.25), 525..1000 are i = 21..40
    assert table.loc[500, "a"] == pytest.approx(5.25) and table.loc[1000, "a"] == 15.25
    assert table.loc[500, "b"] == 7.0 and math.isnan(table.loc[1000, "b"])
    assert out.read_bytes()[:8] == PNG_MAGIC
    assert (tmp_path / "cmp.csv").read_text().splitlines()[0] == "global_step,a,b"
    with pytest.raises(FileNotFoundError, match="no episodes"):
        compare_runs([tmp_path / "missing"], out)


def test_compare_takes_the_runs_of_a_table_it_wrote_before(tmp_path: Path) -> None:
    runs = [tmp_path / "a", tmp_path / "b", tmp_path / "c"]
    for run in runs:
        run.mkdir()
        _write_run(run)
    first = compare_runs(runs[:2], tmp_path / "first.png", bin_steps=500)
    for run in runs[:2]:  # their folders are gone: the table stands for them
        (run / "episodes.csv").unlink()
    table = compare_runs([tmp_path / "first.csv", runs[2]], tmp_path / "both.png", bin_steps=500)
    assert list(table.columns) == ["a", "b", "c"]
    assert table["a"].tolist() == first["a"].tolist() == table["c"].tolist()
    with pytest.raises(ValueError, match="second run named 'c'"):
        compare_runs([tmp_path / "both.csv", runs[2]], tmp_path / "x.png", bin_steps=500)
    (tmp_path / "bad.csv").write_text("step,a\n1,2\n")
    with pytest.raises(ValueError, match="not a --compare table"):
        compare_runs([tmp_path / "bad.csv"], tmp_path / "x.png")


def test_report_cli_compare_and_its_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = tmp_path / "run"
    run.mkdir()
    _write_run(run)
    out = tmp_path / "cmp.png"
    assert main(["report", "--compare", str(out), str(run)]) == 0
    assert out.is_file() and str(out) in capsys.readouterr().out
    assert main(["report", str(run), str(run)]) == 2  # several folders need --compare
    assert main(["report", "--compare", str(tmp_path / "cmp.svg"), str(run)]) == 2
    assert main(["report", "--compare", str(out), str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert "one folder" in err and ".png" in err and "no episodes" in err
