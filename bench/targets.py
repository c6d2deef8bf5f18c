#!/usr/bin/env python3
"""Measures the step and end-to-end speed figures against their targets, in one run.

The figures (each the median of criterion's samples, or one timed run):

- the Arm4D IO-RAC control step, skew-consistent Coriolis form
  (`cargo bench -p iorac-control --bench arm4d_step -- arm4d_iorac_step_christoffel`);
- the wrist-exoskeleton control step with wrist identification and tremor canceller, and
  its plant's RK4 step (`cargo bench -p iorac-sim --bench closed_chain_step`);
- the wall time of `iorac reproduce` of the paper's scenarios (every `scenarios/fig*.toml`;
  studies added beside them, such as `long_run.toml`, are not the paper's and are left out).

The benches and the CLI are built by Cargo.toml's `bench` and `fast` profiles (the whole
program optimised as one unit). It prints a Markdown table (figure, measured, target, met)
and the host it ran on. A criterion median is read from
`target/criterion/<id>/new/estimates.json` after the bench ran. Run from the repository
root:

    python3 bench/targets.py                 # all figures (about 15 minutes, builds included)
    python3 bench/targets.py --skip-reproduce

It is a measurement, not a test: CI does not run it, and on a shared machine the same
figure can differ by a factor of 2 between runs (run it twice; compare runs of one host).
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CRITERION = ROOT / "target" / "criterion"

# (label, cargo bench arguments, criterion benchmark id, target in ns)
STEPS = [
    (
        "Arm4D IO-RAC step",
        ["-p", "iorac-control", "--bench", "arm4d_step", "--", "arm4d_iorac_step_christoffel"],
        "arm4d_iorac_step_christoffel",
        1_000.0,
    ),
    (
        "TAWE control step (wrist identification, tremor canceller)",
        ["-p", "iorac-sim", "--bench", "closed_chain_step", "--", "tawe_control_step/wki_bmflc"],
        "tawe_control_step/wki_bmflc",
        10_000.0,
    ),
    (
        "TAWE plant RK4 step",
        ["-p", "iorac-sim", "--bench", "closed_chain_step", "--", "tawe_plant_rk4_step"],
        "tawe_plant_rk4_step",
        15_000.0,
    ),
]
REPRODUCE_TARGET_S = 10.0


def run(command):
    """Runs a command from the repository root; exits with its message if it fails."""
    result = subprocess.run(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    if result.returncode != 0:
        sys.exit(f"`{' '.join(command)}` failed ({result.returncode}):\n{result.stderr[-2000:]}")
    return result


def criterion_median_ns(benchmark_id):
    """The median point estimate of a criterion benchmark's last run, in ns."""
    path = CRITERION / benchmark_id / "new" / "estimates.json"
    try:
        return json.loads(path.read_text())["median"]["point_estimate"]
    except (OSError, KeyError, ValueError) as error:
        sys.exit(f"no criterion estimate at {path}: {error}")


def paper_scenarios():
    """The names of the paper's scenario files (`scenarios/fig*.toml`), sorted."""
    names = sorted(p.stem for p in (ROOT / "scenarios").glob("fig*.toml"))
    if not names:
        sys.exit("no scenarios/fig*.toml: run from a checkout of the repository")
    return names


def reproduce_wall_s(names):
    """Wall time of one `iorac reproduce --only NAMES` into a temporary folder, in s."""
    run(["cargo", "build", "--profile", "fast", "-p", "iorac-cli", "--quiet"])
    binary = ROOT / "target" / "fast" / "iorac"
    with tempfile.TemporaryDirectory() as out:
        start = time.monotonic()
        run([str(binary), "reproduce", "--only", ",".join(names), "--out", out])
        return time.monotonic() - start


def host():
    """CPU model and number of logical CPUs, as far as the system says."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} logical CPU(s)"


def format_time(ns):
    """A duration in ns in µs, ms or s."""
    if ns < 1e6:
        return f"{ns / 1e3:.2f} µs"
    if ns < 1e9:
        return f"{ns / 1e6:.2f} ms"
    return f"{ns / 1e9:.1f} s"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--skip-reproduce", action="store_true",
                        help="time the three steps only")
    parser.add_argument("--skip-steps", action="store_true",
                        help="time the reproduction only")
    args = parser.parse_args()
    rows = []
    if not args.skip_steps:
        for label, bench_args, benchmark_id, target_ns in STEPS:
            print(f"cargo bench {' '.join(bench_args)}", file=sys.stderr)
            run(["cargo", "bench", *bench_args])
            rows.append((label, criterion_median_ns(benchmark_id), target_ns))
    if not args.skip_reproduce:
        names = paper_scenarios()
        print(f"iorac reproduce --only {','.join(names)}", file=sys.stderr)
        wall = reproduce_wall_s(names)
        rows.append((f"iorac reproduce, {len(names)} paper scenarios (wall)", wall * 1e9,
                     REPRODUCE_TARGET_S * 1e9))
    print(f"Host: {host()}\n")
    print("| figure | measured | target | met |")
    print("|---|---|---|---|")
    for label, measured, target in rows:
        met = "yes" if measured <= target else "no"
        print(f"| {label} | {format_time(measured)} | {format_time(target)} | {met} |")


if __name__ == "__main__":
    main()
