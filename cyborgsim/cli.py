"""Command line: ``python -m cyborgsim {scenario,study,bench} ...``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cyborgsim.outputs import default_out_dir, resumable_output, staged_output, write_json
from cyborgsim.schema import ScenarioError

STUDIES = ("gait", "response", "natural", "wallbox", "blob", "imu2d", "imu3d", "oven",
           "steering", "fidelity", "strategies", "imu-explore")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m cyborgsim",
                                     description="Cyborg-insect simulator (MuJoCo).")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("scenario", help="run a scenario (a name in scenarios/ or a .toml path)")
    p.add_argument("name")
    p.add_argument("--out", type=Path, help="output folder (default: a new one under runs/)")
    p = sub.add_parser("study", help="run a study protocol and write summary.json and plots")
    p.add_argument("name", choices=STUDIES)
    p.add_argument("--out", type=Path, help="output folder (default: a new one under runs/)")
    p.add_argument("--seed", type=_non_negative_int, default=0, help="cohort and noise seed")
    p.add_argument("--insects", type=_positive_int,
                   help="response (default 4), natural (default 4), imu2d/imu3d (default 3), "
                        "wallbox (default 5): insects")
    p.add_argument("--trials", type=_positive_int,
                   help="response: trials per stimulus kind and insect (default 20); "
                        "imu2d/imu3d: trials per insect (default 3); oven: trials per "
                        "insect (default 10 tracking, 3 imu); steering: seeds (default 3)")
    p.add_argument("--duration", type=_positive_float, default=300.0,
                   help="imu2d/imu3d: longest trial, s")
    p.add_argument("--minutes", type=_positive_float,
                   help="natural (default 30), wallbox (default 10): simulated minutes per "
                        "insect")
    p.add_argument("--jobs", type=_positive_int,
                   help="natural, wallbox: worker processes (default: one per insect, at most "
                        "one per CPU core)")
    p.add_argument("--frames", type=_positive_int, default=200,
                   help="blob: noisy frames per distance")
    p.add_argument("--variant", choices=("tracking", "imu", "both"), default="tracking",
                   help="oven: navigation variant (both: same insects and seeds, side by side)")
    p.add_argument("--mode", choices=("plain", "predictive"), default="predictive",
                   help="oven: steering rule")
    p.add_argument("--oven-c", type=_positive_float, default=36.0,
                   help="oven: oven surface temperature, C")
    p.add_argument("--hours", type=_positive_float, default=24.0,
                   help="strategies: simulated hours per trial")
    p.add_argument("--workers", type=_positive_int,
                   help="oven, steering, fidelity, strategies, imu-explore: Dask worker processes "
                        "(default: one per core)")
    p.add_argument("--scheduler", help="oven, steering, fidelity, strategies, imu-explore: "
                                       "address of an existing Dask scheduler "
                                       "(default: a local cluster)")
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
    if args.name in ("fidelity", "strategies", "imu-explore"):
        with resumable_output(out, f"study {args.name}") as stage:
            summary = _run_exploration_study(args, stage.path)
            stage.finished = not summary.get("interrupted", False)
        print(f"wrote {out if stage.finished else stage.path}")
        return summary
    with staged_output(out) as staging:
        if args.name == "gait":
            from cyborgsim.studies.gait import run_gait_study

            summary = run_gait_study(staging)
        elif args.name == "response":
            from cyborgsim.studies.response import run_response_study

            summary = run_response_study(staging, args.insects or 4, args.trials or 20,
                                         args.seed)
        elif args.name == "natural":
            from cyborgsim.studies.natural import run_natural_study

            summary = run_natural_study(staging, minutes=args.minutes or 30.0, seed=args.seed,
                                        insects=args.insects or 4, jobs=args.jobs)
        elif args.name == "wallbox":
            from cyborgsim.studies.natural import run_wall_check

            summary = run_wall_check(args.minutes or 10.0, args.seed, args.insects or 5,
                                     args.jobs)
            write_json(staging / "summary.json", summary)
        elif args.name in ("imu2d", "imu3d"):
            from cyborgsim.studies import imu

            run = imu.run_imu2d_study if args.name == "imu2d" else imu.run_imu3d_study
            summary = run(staging, args.insects or 3, args.trials or 3, args.seed,
                          args.duration)
        elif args.name in ("oven", "steering"):
            from cyborgsim.studies.runner import RunnerConfig

            runner = RunnerConfig(workers=args.workers, scheduler=args.scheduler)
            if args.name == "oven":
                from cyborgsim.studies.oven import run_oven_study

                summary = run_oven_study(staging, args.variant, args.insects or 3, args.trials,
                                         args.seed, args.oven_c, args.mode, runner)
            else:
                from cyborgsim.studies.steering import run_steering_study

                summary = run_steering_study(staging, args.insects or 3, args.trials or 3,
                                             args.seed, runner)
        else:
            from cyborgsim.studies.blob import run_blob_study

            summary = run_blob_study(staging, frames_per_distance=args.frames, seed=args.seed)
    print(f"wrote {out}")
    return summary


def _run_exploration_study(args: argparse.Namespace, staging: Path) -> dict:
    """Issue 11 studies, on the Dask study runner; bad parameters exit 2."""
    from cyborgsim.studies.runner import RunnerConfig

    config = RunnerConfig(workers=args.workers, scheduler=args.scheduler)
    try:
        if args.name == "strategies":
            from cyborgsim.studies.strategies import run_strategy_study

            return run_strategy_study(staging, args.trials or 30, args.hours, args.seed, config)
        if args.name == "fidelity":
            from cyborgsim.studies.fidelity import run_fidelity_study

            return run_fidelity_study(staging, args.minutes or 10.0, args.insects or 3,
                                      seed=args.seed, config=config)
        from cyborgsim.studies.imu_explore import run_imu_explore_study

        return run_imu_explore_study(staging, args.insects or 3, args.trials or 3,
                                     args.minutes or 10.0, args.seed, config)
    except ValueError as err:
        raise ScenarioError(f"study {args.name}: {err}") from None


def _run_bench(args: argparse.Namespace) -> dict:
    from cyborgsim import bench

    out = args.out or default_out_dir("bench")
    steps = 1000 if args.quick else 3000
    from cyborgsim.imu import bench_estimators
    from cyborgsim.thermal.bench import bench_thermal

    with staged_output(out) as staging:
        summary = {**bench.bench_physics(control_steps=steps),
                   **bench.bench_composer(control_steps=steps // 3),
                   **bench.bench_ideal_imu()}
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
