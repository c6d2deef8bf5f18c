#!/usr/bin/env python3
"""Overhead of the Python bindings (medians of repeated timings, one run; not a test):

* Controller.step on Arm4D (scenarios/fig2.toml, 4 joints, 7 parameters), per call,
  numpy arrays in, a ControlOutput out;
* Model.dynamics of 1000 states of crates/iorac-cli/tests/data/arm3.urdf (M, C, C qdot, g,
  the Slotine-Li torque and the regressor: the fields of `iorac dynamics`), per batch;
* for comparison, `iorac dynamics` as a subprocess on the same 1000 states (JSON).

    python crates/iorac-py/bench/overhead.py [--iorac target/release/iorac]
"""

import argparse
import json
import os
import pathlib
import platform
import subprocess
import tempfile
import time

import numpy as np

import iorac

ROOT = pathlib.Path(__file__).resolve().parents[3]


def median_us(f, rounds, calls):
    times = []
    for _ in range(rounds):
        start = time.perf_counter_ns()
        for _ in range(calls):
            f()
        times.append((time.perf_counter_ns() - start) / calls / 1e3)
    return float(np.median(times))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--iorac", default=str(ROOT / "target" / "release" / "iorac"))
    args = parser.parse_args()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}, iorac {iorac.__version__}")

    scenario = iorac.Scenario(ROOT / "scenarios" / "fig2.toml")
    controller, plant = scenario.controller(), scenario.plant()
    q, qdot = plant.q, plant.qdot
    r, rdot, rddot = scenario.reference(0.002)
    step = median_us(lambda: controller.step(0.002, q, qdot, r, rdot, rddot), 31, 2000)
    print(f"Controller.step (Arm4D): median {step:.2f} us per call (target <= 5 us)")

    model = iorac.Model.from_urdf(ROOT / "crates" / "iorac-cli" / "tests" / "data" / "arm3.urdf")
    rng = np.random.default_rng(1)
    Q, QD = rng.uniform(-1.5, 1.5, (1000, 3)), rng.uniform(-1, 1, (1000, 3))
    dyn = median_us(lambda: model.dynamics(Q, QD), 31, 1) / 1e3
    print(f"Model.dynamics, 1000 states (arm3): median {dyn:.2f} ms (target <= 5 ms)")

    if os.path.exists(args.iorac):
        states = [{"q": a.tolist(), "qdot": b.tolist()} for a, b in zip(Q, QD)]
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
            json.dump(states, f)
        cmd = [args.iorac, "dynamics", "--urdf", str(model_path(ROOT)), "--states", f.name]
        sub = median_us(lambda: subprocess.run(cmd, capture_output=True, check=True), 5, 1) / 1e3
        os.unlink(f.name)
        print(f"iorac dynamics subprocess, 1000 states: median {sub:.0f} ms")


def model_path(root):
    return root / "crates" / "iorac-cli" / "tests" / "data" / "arm3.urdf"


if __name__ == "__main__":
    main()
