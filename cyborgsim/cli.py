"""Command line: ``python -m cyborgsim {scenario,study,bench} ...``."""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from cyborgsim.constants import SCENARIO_DIR
from cyborgsim.runs import interrupts
from cyborgsim.runs.outputs import (
    check_out,
    default_out_dir,
    resumable_output,
    staged_output,
    write_json,
)
from cyborgsim.schema import ScenarioError, one_line

SEED_MAX = 2**31 - 1  # as a scenario's seed and cohort_seed
BLOB_MIN_FRAMES = 5  # one frame per bearing (studies.blob.BEARINGS_DEG): the study's floor

# Each study: its description for --help and the options it takes, with their defaults.
# An option given to a study that does not take it is refused.
STUDIES: dict[str, tuple[str, dict[str, object]]] = {
    "gait": ("walks at 3-9 steps/s: speed, body-vibration variance and its frequency "
             "(deterministic: no seed)", {}),
    "response": ("stimulated linear/angular and natural speeds of the cohort against SPEC "
                 "section 6", {"seed": 0, "insects": 4, "trials": 20}),
    "natural": ("natural-walk state machine parameters recovered from simulated walks",
                {"seed": 0, "minutes": 30.0, "insects": 4, "workers": None, "scheduler": None}),
    "wallbox": ("natural walks in a 1 m x 1 m walled box: real-time factor, time along walls",
                {"seed": 0, "minutes": 10.0, "insects": 5, "workers": None, "scheduler": None}),
    "blob": ("blob-detection accuracy and thermal information vs distance, seated and standing "
             "person, distance to the toes and to the body",
             {"seed": 0, "frames": 200}),
    "imu2d": ("IMU-only localization error on a flat 8 m x 12 m arena (natural: free walking, "
              "no stimulation, as in the source; stimulated: random stimulation bursts)",
              {"seed": 0, "insects": 3, "trials": 3, "duration": 300.0,
               "protocol": "natural", "before": None}),
    "imu3d": ("IMU-only localization error with a 7.9 deg slope (guided: natural walking kept "
              "on the path by the experimenter's hand, as in the source; stimulated: steered "
              "through the waypoints by stimulation)",
              {"seed": 0, "insects": 3, "trials": 3, "duration": 300.0,
               "protocol": "guided", "before": None}),
    "oven": ("SPEC 3 oven experiment: thermal-source navigation with tracking (variant A) or "
             "the IMU (variant B)",
             {"seed": 0, "insects": 3, "trials": None, "variant": "tracking",
              "mode": "predictive", "oven_c": 36.0, "workers": None, "scheduler": None}),
    "steering": ("plain vs predictive SPEC 5 steering on the waypoints course",
                 {"seed": 0, "insects": 3, "trials": 3, "workers": None, "scheduler": None}),
    "classifier": ("the shipped human classifier on held-out scenes (other seeds) and on a "
                   "shifted domain, by distance band", {"seed": 0, "scenes": 2000}),
    "fidelity": ("the same controllers, insects and seeds in the physics and the kinematic "
                 "world (sliding along walls, and with the physics' wall pins): speed, turn "
                 "rate, stops, coverage, wall share, arrival time",
                 {"seed": 0, "insects": 3, "trials": 2, "minutes": 10.0, "workers": None,
                  "scheduler": None}),
    "strategies": ("SPEC 7: natural walk and the four Phase I strategies in a 20 m x 20 m "
                   "arena (kinematic world), coverage and search time",
                   {"seed": 0, "trials": 30, "hours": 24.0, "wall_pin_probability": 0.0,
                    "workers": None, "scheduler": None}),
    "search": ("SPEC 9 human search (three-phase explorer), one trial per seed: success, time to "
               "find, false alarms, victim error, warm-air patches",
               {"seed": 0, "trials": 20, "scenario": "indoor", "workers": None,
                "scheduler": None}),
    "imu-explore": ("SPEC 8: IMU-steered Levy exploration on the physics, true vs believed "
                    "coverage of 600 cells", {"seed": 0, "insects": 3, "trials": 3,
                                              "minutes": 10.0, "workers": None,
                                              "scheduler": None}),
}
STUDY_OPTIONS = ("seed", "insects", "trials", "duration", "minutes", "workers", "scheduler",
                 "frames", "variant", "mode", "oven_c", "scenes", "hours", "scenario",
                 "wall_pin_probability", "protocol", "before")
# The --protocol values each study that takes it accepts (its default first).
PROTOCOLS = {"imu2d": ("natural", "stimulated"), "imu3d": ("guided", "stimulated")}
# Studies whose trials run on cyborgsim.studies.runner: --workers, --scheduler, resumable --out.
RUNNER_STUDIES = ("natural", "wallbox", "oven", "steering", "fidelity", "strategies",
                  "imu-explore", "search")


_DEFAULT_TEXT = {"workers": "one per core", "scheduler": "embedded cluster",
                 "trials": "10 tracking / 3 imu per insect"}


class _Parser(argparse.ArgumentParser):
    """Usage errors in one line (exit 2), naming the command and pointing to --help."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _number(kind: type, low: float, high: float, exclusive_low: bool = False
            ) -> Callable[[str], int | float]:
    """An argparse type: ``kind`` (int or float) in [low, high] (low excluded if asked)."""
    noun = "an integer" if kind is int else "a number"
    shown = (lambda v: str(int(v))) if kind is int else (lambda v: f"{v:g}")
    allowed = f"{noun} {'>' if exclusive_low else '>='} {shown(low)} and <= {shown(high)}"

    def parse(text: str) -> int | float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {noun}; allowed: {allowed}"
                                             ) from None
        if not (value > low if exclusive_low else value >= low) or not value <= high:
            raise argparse.ArgumentTypeError(f"{text!r} is out of range; allowed: {allowed}")
        return value
    parse.__name__ = noun
    return parse


def _scenario_names() -> list[str]:
    return sorted(p.stem.replace("_", "-") for p in SCENARIO_DIR.glob("*.toml"))


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m cyborgsim", description="Cyborg-insect simulator (MuJoCo).",
                     epilog="Exit codes: 0 done, 2 bad input (one line on stderr), 130 stopped "
                            "by Ctrl-C (SIGINT), 143 stopped by SIGTERM; a stopped run keeps "
                            "what it recorded.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser(
        "scenario", help="run a scenario (a name in scenarios/ or a .toml path)",
        description="Run a scenario file. Scenarios: " + ", ".join(_scenario_names()) + ".",
        epilog="Two seeds: the scenario's `seed` (or --seed) draws the random streams of a run "
               "(IMU and camera noise, the insects' behaviour and responses); each insect's "
               "`cohort_seed` (with `profile`) chooses which animal it is (body, speeds, "
               "latency), so the same animal can be rerun with new noise.")
    p.add_argument("name", help="scenario name (" + ", ".join(_scenario_names()) +
                   ") or a path to a .toml file")
    p.add_argument("--out", type=Path, help="output folder (default: a new one under runs/)")
    p.add_argument("--seed", type=_number(int, 0, SEED_MAX),
                   help="override the scenario's `seed` (sensor noise and behaviour streams; "
                        "the animals come from each insect's `cohort_seed`)")
    p.add_argument("--video", action="store_true",
                   help="search scenarios: an overhead MP4 with the thermal frame and phase "
                        "inset; others: the thermal frames' MP4")
    lines = [textwrap.fill(f"{name:9s} {text}; options: " + (", ".join(
        f"--{k.replace('_', '-')} {_DEFAULT_TEXT.get(k, v) if v is None else v}"
        for k, v in opts.items()) or "none"),
        width=96, initial_indent="  ", subsequent_indent=" " * 12)
        for name, (text, opts) in STUDIES.items()]
    p = sub.add_parser(
        "study", help="run a study protocol and write summary.json and plots",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run a study protocol; writes summary.json and PNG plots.",
        epilog="studies (and the options each takes, with defaults; other options are "
               "refused):\n" + "\n".join(lines) +
               "\n\n" + textwrap.fill("--seed chooses the cohort (which animals: seed k's "
                                      "insect i is the same animal everywhere) and the random "
                                      "streams of the run.", width=96))
    p.add_argument("name", choices=tuple(STUDIES), metavar="NAME",
                   help="one of " + ", ".join(STUDIES))
    p.add_argument("--out", type=Path,
                   help="output folder (default: a new one under runs/); for " +
                        ", ".join(RUNNER_STUDIES) + " an interrupted run keeps its finished "
                        "trials in OUT.partial, and the same command with the same --out "
                        "resumes there")
    p.add_argument("--seed", type=_number(int, 0, SEED_MAX),
                   help="cohort and random-stream seed (default 0)")
    p.add_argument("--insects", type=_number(int, 1, 1000), help="insects (cohort size)")
    p.add_argument("--trials", type=_number(int, 1, 10000),
                   help="response: trials per stimulus kind and insect; imu2d/imu3d: trials "
                        "per insect; fidelity: seeds per insect and behaviour")
    p.add_argument("--duration", type=_number(float, 1.0, 86400.0),
                   help="imu2d/imu3d: longest trial, s")
    p.add_argument("--minutes", type=_number(float, 0.0, 1440.0, exclusive_low=True),
                   help="natural, wallbox, fidelity, imu-explore: simulated minutes per "
                        "insect or trial")
    p.add_argument("--workers", type=_number(int, 1, 1024),
                   help=", ".join(RUNNER_STUDIES) + ": worker processes of the embedded Dask "
                        "cluster (default: one per CPU core)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help=", ".join(RUNNER_STUDIES) + ": run the trials on the existing Dask "
                        "cluster whose scheduler is at ADDRESS (e.g. tcp://host:8786)")
    p.add_argument("--frames", type=_number(int, BLOB_MIN_FRAMES, 100000),
                   help="blob: noisy frames per distance")
    p.add_argument("--hours", type=_number(float, 0.0, 240.0, exclusive_low=True),
                   help="strategies: simulated hours per trial")
    p.add_argument("--wall-pin-probability", type=_number(float, 0.0, 1.0),
                   help="strategies: the kinematic world's wall pins, per stimulated wall "
                        "contact (default 0: the body slides; study fidelity measures the "
                        "hexapod's)")
    p.add_argument("--scenario", help="search: the search scenario (indoor, outdoor or a .toml)")
    p.add_argument("--scenes", type=_number(int, 10, 1000000),
                   help="classifier: held-out scenes (the shifted domain gets half as many)")
    p.add_argument("--variant", choices=("tracking", "imu", "both"),
                   help="oven: navigation variant (both: same insects and seeds, side by side)")
    p.add_argument("--mode", choices=("plain", "predictive"), help="oven: steering rule")
    p.add_argument("--protocol", metavar="NAME",
                   help="imu2d: natural or stimulated; imu3d: guided or stimulated")
    p.add_argument("--before", type=Path, metavar="DIR",
                   help="imu2d/imu3d: an earlier run's output folder; its regimes, speed-"
                        "variance windows and spectrum are set beside this run's")
    p.add_argument("--oven-c", type=_number(float, 28.0, 50.0),
                   help="oven: oven surface temperature, C (SPEC 3: 28-50)")
    p = sub.add_parser("train", help="train an on-board model (classifier: the human check)")
    p.add_argument("name", choices=("classifier",))
    p.add_argument("--out", type=Path, help="output folder (default: a new one under runs/)")
    p.add_argument("--seed", type=_number(int, 0, SEED_MAX), default=1,
                   help="training data seed (default 1)")
    p.add_argument("--scenes", type=_number(int, 10, 1000000), default=5000,
                   help="training scenes, 2 frames each (default 5000)")
    p.add_argument("--install", action="store_true",
                   help="also make it the shipped model (controllers/data; the previous one "
                        "kept as human_classifier.previous.*), only at >= 90 %% validation "
                        "accuracy at 0.5-1.5 m, which needs --scenes >= 2500")
    p = sub.add_parser("bench", help="speed benchmarks; writes summary.json")
    p.add_argument("--out", type=Path, help="output folder (default: a new one under runs/)")
    p.add_argument("--quick", action="store_true", help="shorter runs (less precise)")
    return parser


def _check_out(out: Path) -> None:
    """Refuse an --out that cannot be a new output folder (cyborgsim.runs.outputs.check_out)."""
    check_out(out)


def _study_options(args: argparse.Namespace) -> dict[str, object]:
    """The study's options: its defaults, overridden by those given; others are refused."""
    _, defaults = STUDIES[args.name]
    given = {k: getattr(args, k) for k in STUDY_OPTIONS if getattr(args, k) is not None}
    refused = sorted(set(given) - set(defaults))
    if refused:
        takes = ", ".join(f"--{k.replace('_', '-')}" for k in defaults) or \
            "no options besides --out"
        raise ScenarioError(f"study {args.name} does not take --{refused[0].replace('_', '-')}; "
                            f"it takes: {takes}")
    protocol = given.get("protocol")
    if protocol is not None and protocol not in PROTOCOLS[args.name]:
        raise ScenarioError(f"--protocol {protocol!r} is not a protocol of study {args.name}; "
                            f"allowed: {', '.join(PROTOCOLS[args.name])}")
    return {**defaults, **given}


def _run_scenario(args: argparse.Namespace) -> dict:
    from cyborgsim.runs.scenario_run import run_scenario
    from cyborgsim.scenario import loader as scenario_mod

    scenario = scenario_mod.load(args.name)
    if args.seed is not None:
        scenario = dataclasses.replace(scenario, data={**scenario.data, "seed": args.seed})
    from cyborgsim.runs.search_run import is_search, run_search

    out = args.out or default_out_dir(f"scenario-{scenario.name}")
    _check_out(out)
    if is_search(scenario):
        summary = run_search(scenario, out, video=args.video)
        print(f"wrote {out}")
        return summary
    if args.video:
        scenario = dataclasses.replace(scenario, data={
            **scenario.data, "outputs": {**scenario.data["outputs"], "video": True}})
    summary = run_scenario(scenario, out)
    print(f"wrote {out}")
    return summary


def _run_study(args: argparse.Namespace) -> dict:
    o = _study_options(args)
    out = args.out or default_out_dir(f"study-{args.name}")
    _check_out(out)
    if args.name in RUNNER_STUDIES:
        return _run_runner_study(args, out, o)
    # Import the study before its output folder exists (a Ctrl-C while importing leaves none).
    study = importlib.import_module("cyborgsim.studies." + (
        "imu" if args.name in ("imu2d", "imu3d") else args.name))
    before = None
    if o.get("before") is not None:  # read (and refuse) it before anything is written
        try:
            before = study.load_earlier_run(o["before"], args.name[-2:])
        except ValueError as err:
            raise ScenarioError(str(err)) from None
    with staged_output(out) as staging:
        if args.name == "gait":
            from cyborgsim.studies.gait import run_gait_study

            summary = run_gait_study(staging)
        elif args.name == "response":
            from cyborgsim.studies.response import run_response_study

            summary = run_response_study(staging, o["insects"], o["trials"], o["seed"])
        elif args.name in ("imu2d", "imu3d"):
            from cyborgsim.studies import imu

            run = imu.run_imu2d_study if args.name == "imu2d" else imu.run_imu3d_study
            summary = run(staging, o["insects"], o["trials"], o["seed"], o["duration"],
                          o["protocol"], before)
        elif args.name == "classifier":
            from cyborgsim.studies.classifier import run_classifier_study

            summary = run_classifier_study(staging, seed=o["seed"], n_scenes=o["scenes"])
        else:
            from cyborgsim.studies.blob import run_blob_study

            summary = run_blob_study(staging, frames_per_distance=o["frames"], seed=o["seed"])
    print(f"wrote {out}")
    return summary


def _run_runner_study(args: argparse.Namespace, out: Path, o: dict[str, object]) -> dict:
    """A study on the runner: its trial files survive an interruption in ``out``.partial, and
    the same command with the same ``--out`` resumes there
    (cyborgsim.runs.outputs.resumable_output)."""
    from cyborgsim.studies.runner import RunnerConfig

    if o["workers"] is not None and o["scheduler"] is not None:
        raise ScenarioError("--workers applies to the embedded cluster only; the cluster at "
                            "--scheduler has the workers it was started with")
    runner = RunnerConfig(workers=o["workers"], scheduler=o["scheduler"])
    shaping = {k: v for k, v in o.items() if k not in ("workers", "scheduler")}
    with resumable_output(out, f"study {args.name}", shaping) as stage:
        if stage.resumed:
            print(f"resuming in {stage.path}", file=sys.stderr)
        if args.name == "natural":
            from cyborgsim.studies.natural import run_natural_study

            summary = run_natural_study(stage.path, minutes=o["minutes"], seed=o["seed"],
                                        insects=o["insects"], runner=runner)
        elif args.name == "oven":
            from cyborgsim.studies.oven import run_oven_study

            summary = run_oven_study(stage.path, o["variant"], o["insects"], o["trials"],
                                     o["seed"], o["oven_c"], o["mode"], runner)
        elif args.name == "steering":
            from cyborgsim.studies.steering import run_steering_study

            summary = run_steering_study(stage.path, o["insects"], o["trials"], o["seed"],
                                         runner)
        elif args.name in ("fidelity", "strategies", "imu-explore", "search"):
            summary = _run_exploration_study(args.name, stage.path, o, runner)
        else:
            from cyborgsim.studies.natural import run_wall_check

            summary = run_wall_check(stage.path / "trials", o["minutes"], o["seed"],
                                     o["insects"], runner)
            with interrupts.signals_deferred():
                write_json(stage.path / "summary.json", summary)
        stage.finished = not summary.get("interrupted")
    if stage.finished:
        print(f"wrote {out}")
    return summary


def _run_train(args: argparse.Namespace) -> dict:
    from cyborgsim.training.human_classifier import train_classifier

    out = args.out or default_out_dir("train-classifier")
    _check_out(out)
    with staged_output(out) as staging:
        summary = train_classifier(staging, data_seed=args.seed, n_scenes=args.scenes,
                                   install=args.install)
    print(f"wrote {out}")
    return summary


def _run_exploration_study(name: str, staging: Path, o: dict, runner) -> dict:
    """The exploration and search studies; a bad parameter is a one-line error (exit 2)."""
    try:
        if name == "search":
            from cyborgsim.studies.search import run_search_study

            return run_search_study(staging, o["scenario"], o["trials"], o["seed"], runner)
        if name == "strategies":
            from cyborgsim.studies.strategies import run_strategy_study

            return run_strategy_study(staging, o["trials"], o["hours"], o["seed"], runner,
                                      wall_pin_probability=o["wall_pin_probability"])
        if name == "fidelity":
            from cyborgsim.studies.fidelity import run_fidelity_study

            return run_fidelity_study(staging, o["minutes"], o["insects"], seeds=o["trials"],
                                      seed=o["seed"], config=runner)
        from cyborgsim.studies.imu_explore import run_imu_explore_study

        return run_imu_explore_study(staging, o["insects"], o["trials"], o["minutes"],
                                     o["seed"], runner)
    except ValueError as err:
        raise ScenarioError(f"study {name}: {err}") from None


def _run_bench(args: argparse.Namespace) -> dict:
    from cyborgsim.bench import loop as bench

    out = args.out or default_out_dir("bench")
    _check_out(out)
    steps = 1000 if args.quick else 3000
    from cyborgsim.bench.thermal import bench_thermal
    from cyborgsim.sensors.imu import bench_estimators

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
        from cyborgsim.studies.classifier import bench_classifier

        summary.update(bench_classifier(repeats=5 if args.quick else 20))
        from cyborgsim.runs.search_run import bench_search

        summary.update(bench_search(30.0 if args.quick else 120.0))
        write_json(staging / "summary.json", summary)
    print(f"wrote {out}")
    return summary


def main(argv: list[str] | None = None) -> int:
    """Run one command; return the exit code (0, 2 bad input, 130 SIGINT, 143 SIGTERM)."""
    interrupts.install()
    try:
        args = _parser().parse_args(argv)
    except SystemExit as done:  # --help, or a usage error already printed in one line
        return int(done.code or 0)
    handlers = {"scenario": _run_scenario, "study": _run_study, "train": _run_train,
                "bench": _run_bench}
    try:
        summary = handlers[args.command](args)
    except (ScenarioError, FileExistsError) as err:
        print(f"error: {one_line(str(err))}", file=sys.stderr)
        return 2
    except OSError as err:  # a file that cannot be read or written: one line, not a traceback
        print(one_line(f"error: {err.filename or ''}: {err.strerror or err}"), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return interrupts.exit_code()
    print(json.dumps({k: v for k, v in summary.items() if not isinstance(v, list | dict)},
                     indent=2, default=str))
    if summary.get("interrupted") or interrupts.received():
        print("interrupted: the output keeps what was recorded", file=sys.stderr)
        return interrupts.exit_code()
    return 0
