"""Command line: ``python -m cyborgsim {scenario,study,bench} ...``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cyborgsim.outputs import default_out_dir, resumable_output, staged_output, write_json
from cyborgsim.schema import ScenarioError

STUDIES = ("gait", "response", "natural", "wallbox", "blob", "imu2d", "imu3d", "fidelity",
           "strategies", "imu-explore")
# Studies whose trials run on cyborgsim.studies.runner: --workers, --scheduler, resumable --out.
RUNNER_STUDIES = ("natural", "wallbox", "fidelity", "strategies", "imu-explore")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m cyborgsim",
                                     description="Cyborg-insect simulator (MuJoCo).")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("scenario", help="run a scenario (a name in scenarios/ or a .toml path)")
    p.add_argument("name")
    p.add_argument("--out", type=Path, help="output folder (default: a new one under runs/)")
    p = sub.add_parser("study", help="run a study protocol and write summary.json and plots")
    p.add_argument("name", choices=STUDIES)
    p.add_argument("--out", type=Path,
                   help="output folder (default: a new one under runs/); for " +
                        ", ".join(RUNNER_STUDIES) + " an interrupted run keeps its finished "
                        "trials in OUT.partial, and the same command with the same --out "
                        "resumes there")
    p.add_argument("--seed", type=_non_negative_int, default=0, help="cohort and noise seed")
    p.add_argument("--insects", type=_positive_int,
                   help="response (default 4), natural (default 4), imu2d/imu3d (default 3), "
                        "wallbox (default 5): insects")
    p.add_argument("--trials", type=_positive_int,
                   help="response: trials per stimulus kind and insect (default 20); "
                        "imu2d/imu3d/imu-explore: trials per insect (default 3); strategies: "
                        "trials per behaviour (default 30)")
    p.add_argument("--duration", type=_positive_float, default=300.0,
                   help="imu2d/imu3d: longest trial, s")
    p.add_argument("--minutes", type=_positive_float,
                   help="natural (default 30), wallbox, fidelity, imu-explore (default 10): "
                        "simulated minutes per insect or trial")
    p.add_argument("--workers", type=_positive_int,
                   help=", ".join(RUNNER_STUDIES) + ": worker processes of the embedded Dask "
                        "cluster (default: one per CPU core)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help=", ".join(RUNNER_STUDIES) + ": run the trials on the existing Dask "
                        "cluster whose scheduler is at ADDRESS (e.g. tcp://host:8786)")
    p.add_argument("--frames", type=_positive_int, default=200,
                   help="blob: noisy frames per distance")
    p.add_argument("--hours", type=_positive_float, default=24.0,
                   help="strategies: simulated hours per trial")
    p = sub.add_parser("bench", help="speed benchmarks; writes summary.json")
    p.add_argument("--out", type=Path, help="output folder (default: a new one under runs/)")
    p.add_argument("--quick", action="store_true", help="shorter runs (less precise)")
    return parser


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _non_negative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {value}")
    return value


def _run_scenario(args: argparse.Namespace) -> dict:
    from cyborgsim import scenario as scenario_mod
    from cyborgsim.runs import run_scenario

    scenario = scenario_mod.load(args.name)
    out = args.out or default_out_dir(f"scenario-{scenario.name}")
    summary = run_scenario(scenario, out)
    print(f"wrote {out}")
    return summary


def _run_study(args: argparse.Namespace) -> dict:
    out = args.out or default_out_dir(f"study-{args.name}")
    if args.name in RUNNER_STUDIES:
        return _run_runner_study(args, out)
    for flag in ("workers", "scheduler"):
        if getattr(args, flag) is not None:
            raise ScenarioError(f"--{flag} applies to the studies on the runner ("
                                f"{', '.join(RUNNER_STUDIES)}), not to {args.name}")
    with staged_output(out) as staging:
        if args.name == "gait":
            from cyborgsim.studies.gait import run_gait_study

            summary = run_gait_study(staging)
        elif args.name == "response":
            from cyborgsim.studies.response import run_response_study

            summary = run_response_study(staging, args.insects or 4, args.trials or 20,
                                         args.seed)
        elif args.name in ("imu2d", "imu3d"):
            from cyborgsim.studies import imu

            run = imu.run_imu2d_study if args.name == "imu2d" else imu.run_imu3d_study
            summary = run(staging, args.insects or 3, args.trials or 3, args.seed,
                          args.duration)
        else:
            from cyborgsim.studies.blob import run_blob_study

            summary = run_blob_study(staging, frames_per_distance=args.frames, seed=args.seed)
    print(f"wrote {out}")
    return summary


def _run_exploration_study(args: argparse.Namespace, staging: Path, runner) -> dict:
    """Issue 11 studies; bad parameters exit 2."""
    try:
        if args.name == "strategies":
            from cyborgsim.studies.strategies import run_strategy_study

            return run_strategy_study(staging, args.trials or 30, args.hours, args.seed, runner)
        if args.name == "fidelity":
            from cyborgsim.studies.fidelity import run_fidelity_study

            return run_fidelity_study(staging, args.minutes or 10.0, args.insects or 3,
                                      seed=args.seed, config=runner)
        from cyborgsim.studies.imu_explore import run_imu_explore_study

        return run_imu_explore_study(staging, args.insects or 3, args.trials or 3,
                                     args.minutes or 10.0, args.seed, runner)
    except ValueError as err:
        raise ScenarioError(f"study {args.name}: {err}") from None


def _run_runner_study(args: argparse.Namespace, out: Path) -> dict:
    """A study on the runner: its trial files survive an interruption in ``out``.partial, and
    the same command with the same ``--out`` resumes there (cyborgsim.outputs.resumable_output)."""
    from cyborgsim.studies.runner import RunnerConfig

    if args.workers is not None and args.scheduler is not None:
        raise ScenarioError("--workers applies to the embedded cluster only; the cluster at "
                            "--scheduler has the workers it was started with")
    runner = RunnerConfig(workers=args.workers, scheduler=args.scheduler)
    with resumable_output(out, f"study {args.name}") as stage:
        if stage.resumed:
            print(f"resuming in {stage.path}", file=sys.stderr)
        if args.name == "natural":
            from cyborgsim.studies.natural import run_natural_study

            summary = run_natural_study(stage.path, minutes=args.minutes or 30.0,
                                        seed=args.seed, insects=args.insects or 4,
                                        runner=runner)
        elif args.name in ("fidelity", "strategies", "imu-explore"):
            summary = _run_exploration_study(args, stage.path, runner)
        else:
            from cyborgsim.studies.natural import run_wall_check

            summary = run_wall_check(stage.path / "trials", args.minutes or 10.0, args.seed,
                                     args.insects or 5, runner)
            write_json(stage.path / "summary.json", summary)
        stage.finished = not summary.get("interrupted")
    if stage.finished:
        print(f"wrote {out}")
    return summary


def _run_bench(args: argparse.Namespace) -> dict:
    from cyborgsim import bench

    out = args.out or default_out_dir("bench")
    steps = 1000 if args.quick else 3000
    from cyborgsim.imu import bench_estimators
    from cyborgsim.thermal.bench import bench_thermal

    with staged_output(out) as staging:
        summary = {**bench.bench_physics(control_steps=steps),
                   **bench.bench_composer(control_steps=steps // 3),
                   **bench.bench_ideal_imu(),
                   **bench.bench_kinematic(0.25 if args.quick else 1.0)}
        estimators = bench_estimators(5000 if args.quick else 20000)
        summary["estimators"] = estimators
        updates = [v for k, v in estimators.items() if "update_us" in v]
        summary["estimator_max_update_us"] = max(v["update_us"] for v in updates)
        summary["estimator_max_state_bytes"] = max(v["state_bytes"] for v in updates)
        summary.update(bench_thermal(repeats=10 if args.quick else 50))
        write_json(staging / "summary.json", summary)
    print(f"wrote {out}")
    return summary


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    handlers = {"scenario": _run_scenario, "study": _run_study, "bench": _run_bench}
    try:
        summary = handlers[args.command](args)
    except ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except FileExistsError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    print(json.dumps({k: v for k, v in summary.items() if not isinstance(v, list | dict)},
                     indent=2, default=str))
    return 130 if summary.get("interrupted") else 0
