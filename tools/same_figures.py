"""Are a change's figures the same as before it? Run the must-show commands, then compare the
summaries key for key, apart from timing and path keys.

    python tools/same_figures.py run OUT [--repo DIR]     # each command into OUT/<label>
    python tools/same_figures.py compare BEFORE AFTER [--new KEY ...]
                                                          # exit 1 if any figure differs

``--repo`` runs another checkout's code (e.g. a ``git worktree`` of the commit before the
change) with this interpreter; its own models and scenarios are used.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

COMMANDS: dict[str, list[str]] = {
    **{f"scenario-{name}": ["scenario", name] for name in
       ("walk", "waypoints", "thermal-view", "oven-tracking", "indoor", "outdoor")},
    **{f"study-{name}": ["study", name] for name in
       ("gait", "response", "blob", "classifier", "steering")},
    "study-oven-both": ["study", "oven", "--variant", "both"],
}
# Keys whose values measure the machine, not the model (wall and CPU time, throughput), or
# record where a run wrote: left out of the comparison wherever they appear.
# (``calibration_s`` is the oven study's calibration wall time.)
TIMING_KEYS = {"wall_clock_s", "cpu_s", "cpu_s_per_run", "cpu_s_per_trial", "real_time_factor",
               "cpu_real_time_factor", "runtime_s", "cluster_start_s", "calibration_s",
               "inference_us", "runner", "workers", "study_wall_clock_s"}
PATH_KEYS = {"scenario_file", "out", "out_dir", "path"}


def run(out: Path, repo: Path) -> int:
    """Run every command of COMMANDS with ``repo``'s code; write OUT/times.txt."""
    out.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(repo), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    failed = 0
    with open(out / "times.txt", "a", encoding="utf-8") as times:
        for label, args in COMMANDS.items():
            t0 = time.perf_counter()
            with open(out / f"{label}.log", "w", encoding="utf-8") as log:
                rc = subprocess.call([sys.executable, "-m", "cyborgsim", *args, "--out",
                                      str(out / label)], cwd=repo, env=env, stdout=log,
                                     stderr=subprocess.STDOUT)
            failed += rc != 0
            times.write(f"{label} rc={rc} {time.perf_counter() - t0:.0f}s\n")
            times.flush()
    return 1 if failed else 0


def differences(before: object, after: object, where: str = "",
                new_ok: frozenset[str] = frozenset()) -> list[str]:
    """Each place where ``after`` differs from ``before`` (timing and path keys skipped; a key
    of ``new_ok`` that only ``after`` has is an addition, not a difference)."""
    if isinstance(before, dict) and isinstance(after, dict):
        out = []
        for key in sorted(set(before) | set(after)):
            if key in TIMING_KEYS or key in PATH_KEYS:
                continue
            here = f"{where}.{key}" if where else key
            if key not in after:
                out.append(f"{here}: missing after")
            elif key not in before:
                if key not in new_ok:
                    out.append(f"{here}: new after")
            else:
                out.extend(differences(before[key], after[key], here, new_ok))
        return out
    if isinstance(before, list) and isinstance(after, list):
        if len(before) != len(after):
            return [f"{where}: {len(before)} items before, {len(after)} after"]
        return [d for i, (b, a) in enumerate(zip(before, after, strict=True))
                for d in differences(b, a, f"{where}[{i}]", new_ok)]
    if isinstance(before, float) and isinstance(after, float) and \
            math.isnan(before) and math.isnan(after):
        return []
    if isinstance(before, str) and isinstance(after, str) and "/" in before and "/" in after:
        same = Path(before).name == Path(after).name
        return [] if same else [f"{where}: {before!r} -> {after!r}"]
    return [] if before == after else [f"{where}: {before!r} -> {after!r}"]


def compare(before: Path, after: Path, new_ok: frozenset[str] = frozenset()) -> int:
    """Print one line per summary (same, or its differences); 1 if any differs or is missing.
    Keys of ``new_ok`` that only ``after`` has are listed as additions."""
    bad = 0
    for label in COMMANDS:
        files = [d / label / "summary.json" for d in (before, after)]
        if not all(f.exists() for f in files):
            missing = ", ".join(str(f) for f in files if not f.exists())
            print(f"{label}: summary missing ({missing})")
            bad += 1
            continue
        b, a = (json.loads(f.read_text(encoding="utf-8")) for f in files)
        diffs = differences(b, a, new_ok=new_ok)
        bad += bool(diffs)
        added = sorted(k for k in new_ok if k in a and k not in b)
        print(f"{label}: " + ("identical" if not diffs else f"{len(diffs)} differences")
              + (f" (new keys: {', '.join(added)})" if added else ""))
        for d in diffs[:20]:
            print(f"    {d}")
    print(f"{len(COMMANDS) - bad} of {len(COMMANDS)} summaries identical "
          f"(timing keys {sorted(TIMING_KEYS)} and path keys skipped)")
    return 1 if bad else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run")
    p.add_argument("out", type=Path)
    p.add_argument("--repo", type=Path, default=Path(__file__).resolve().parents[1])
    p = sub.add_parser("compare")
    p.add_argument("before", type=Path)
    p.add_argument("after", type=Path)
    p.add_argument("--new", nargs="*", default=[], metavar="KEY",
                   help="keys the change adds: listed, not counted as differences")
    args = parser.parse_args()
    if args.command == "run":
        return run(args.out.resolve(), args.repo.resolve())
    return compare(args.before, args.after, frozenset(args.new))


if __name__ == "__main__":
    sys.exit(main())
