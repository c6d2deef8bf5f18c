#!/usr/bin/env python3
"""Times iorac's dynamics kernels against Pinocchio's on the same URDF files.

Serial chains of n = 2, 4, 8, 16, 32 revolute joints (written here; axes z, y, x and a
general one in turn, rotated joint origins, offset centres of mass) and the repository's
descriptions with fixed links and massless frames. Both sides load the same file and run
the same random states. By default the two are timed in one process: the C++ probe is built
a second time, linked with iorac's static library (`cargo build --profile fast -p iorac-ffi`,
the whole-program build of Cargo.toml's `fast` profile), and in each of ROUNDS rounds
every kernel pair is timed in BATCHES batches of CALLS calls a side, the two sides batch
by batch in turn (iorac through its C interface). With --separate-processes each kernel is
timed by the Rust program (`kernel_times`) and then by the C++ probe (or the other way
round, alternating by round), one process a kernel. The table gives the median batch of
each side and the ratio iorac / Pinocchio (below 1: iorac is faster).

Run from the repository root (see bench/pinocchio/README.md):

    python3 -m venv target/pinocchio-venv
    target/pinocchio-venv/bin/pip install "pin>=4.1,<4.2" cmeel-eigen cmeel-urdfdom-headers
    target/pinocchio-venv/bin/python bench/pinocchio/compare.py

Without Pinocchio (any python3) it prints iorac's times alone.

With --instructions it counts instructions instead of timing (valgrind's callgrind, one
kernel at a time; the count does not depend on the load of the machine, so it compares two
versions or the two libraries where the times are too noisy): a call's count is the
difference of two runs that differ by a number of calls, and of a Pinocchio kernel with two
conventions the smaller count of the two.
"""

import argparse
import math
import os
import random
import site
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
WORK = ROOT / "target" / "bench-pinocchio"
DESCRIPTIONS = [
    ("upper_limb_exo", ROOT / "models/upper_limb/upper_limb_exo.urdf"),
    ("ur5_like", ROOT / "crates/iorac-dynamics/tests/data/ur5_like.urdf"),
    ("human_body", ROOT / "crates/iorac-dynamics/tests/data/human_body.urdf"),
]
CHAINS = [2, 4, 8, 16, 32]
# iorac kernel -> Pinocchio kernel it is compared with. Pinocchio has no Slotine-Li kernel:
# slotine_li_2rnea is the same torque from two rnea calls (probe.cpp), and the row against
# one rnea, which computes less (M a + C qdot + g), is a bound (BOUNDS), not an equivalent.
PAIRS = [
    ("crba", "crba"),
    ("coriolis_christoffel", "coriolis"),
    ("coriolis_body_jacobian", "coriolis"),
    ("rnea", "rnea"),
    ("slotine_li", "slotine_li_2rnea"),
    ("slotine_li", "rnea"),
    ("gravity", "gravity"),
    ("regressor", "regressor"),
    ("forward_dynamics", "forward_dynamics"),
]
BOUNDS = {("slotine_li", "rnea")}
# Pinocchio kernels the probe runs in two conventions (LOCAL, WORLD)
CONVENTIONS = {"crba": 2, "forward_dynamics": 2}


def chain_urdf(n):
    """A serial chain of n revolute joints, axes z, y, x, (0, 0.6, 0.8) in turn."""
    axes = ["0 0 1", "0 1 0", "1 0 0", "0 0.6 0.8"]
    links = ['<link name="base"/>']
    joints = []
    for i in range(n):
        links.append(
            f'<link name="link{i}"><inertial><origin xyz="0.02 0.01 0.15" rpy="0 0 0"/>'
            f'<mass value="2.0"/><inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.018" '
            f'iyz="0.0005" izz="0.01"/></inertial></link>'
        )
        parent = "base" if i == 0 else f"link{i - 1}"
        joints.append(
            f'<joint name="joint{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="link{i}"/><origin xyz="0 0.02 0.3" rpy="0.1 -0.2 0.3"/>'
            f'<axis xyz="{axes[i % 4]}"/>'
            f'<limit lower="-3" upper="3" effort="100" velocity="10"/></joint>'
        )
    return f'<robot name="chain{n}">\n' + "\n".join(links + joints) + "\n</robot>\n"


def cmeel_prefix():
    """The cmeel prefix of the pin wheel, or None if Pinocchio is not installed."""
    try:
        import pinocchio  # noqa: F401
    except ImportError:
        return None
    for base in site.getsitepackages() + [site.getusersitepackages()]:
        prefix = Path(base) / "cmeel.prefix"
        if (prefix / "include/pinocchio/algorithm/crba.hpp").exists():
            return prefix
    return None


def build_probe(prefix):
    """Compiles probe.cpp with g++ -O3 against the wheel's headers and libraries."""
    out = WORK / "pinocchio-probe"
    src = Path(__file__).with_name("probe.cpp")
    if out.exists() and out.stat().st_mtime > src.stat().st_mtime:
        return out
    print("building the Pinocchio probe (g++ -O3, about a minute)", file=sys.stderr)
    subprocess.run(probe_command(prefix, src, out), check=True)
    return out


def probe_command(prefix, src, out):
    """The g++ command that builds the probe `src` into `out` against the wheel at `prefix`."""
    inc = prefix / "include"
    lib = prefix / "lib"
    return [
        "g++", "-O3", "-DNDEBUG", "-std=c++17",
        "-DPINOCCHIO_WITH_URDFDOM",
        "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
        "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
        "-DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3",
        "-DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0",
        "-DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0",
        f"-I{inc}", f"-I{inc / 'eigen3'}", f"-I{inc / 'urdfdom_headers'}", f"-I{inc / 'urdfdom'}",
        str(src), "-o", str(out),
        f"-L{lib}", f"-Wl,-rpath,{lib}",
        "-lpinocchio_parsers", "-lpinocchio_default", "-lurdfdom_model",
        "-lconsole_bridge", "-ltinyxml2",
    ]


def build_iorac_probe(prefix):
    """The probe built with -DPROBE_WITH_IORAC and linked with iorac's static library
    (rebuilt when probe.cpp or the library is newer)."""
    subprocess.run(
        ["cargo", "build", "--profile", "fast", "--quiet", "-p", "iorac-ffi"],
        cwd=ROOT, check=True,
    )
    library = ROOT / "target/fast/libiorac_ffi.a"
    out = WORK / "pinocchio-iorac-probe"
    src = Path(__file__).with_name("probe.cpp")
    newest = max(src.stat().st_mtime, library.stat().st_mtime)
    if out.exists() and out.stat().st_mtime > newest:
        return out
    command = probe_command(prefix, src, out)
    at = command.index("-o")
    command[at:at] = ["-DPROBE_WITH_IORAC", f"-I{ROOT / 'crates/iorac-ffi/include'}"]
    command += [str(library), "-lpthread", "-ldl", "-lm"]
    print("building the Pinocchio probe with iorac (g++ -O3, about a minute)", file=sys.stderr)
    subprocess.run(command, check=True)
    return out


def build_rust():
    subprocess.run(
        ["cargo", "build", "--profile", "fast", "--quiet", "-p", "iorac-dynamics",
         "--example", "kernel_times"],
        cwd=ROOT, check=True,
    )
    return ROOT / "target/fast/examples/kernel_times"


def nq_of(urdf):
    """Number of moving joints of a URDF (revolute, continuous, prismatic)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(urdf).getroot()
    return sum(
        1 for j in root.iter("joint") if j.get("type") in ("revolute", "continuous", "prismatic")
    )


def write_states(path, nq, count, seed):
    rng = random.Random(seed)
    with open(path, "w") as f:
        for _ in range(count):
            q = [rng.uniform(-math.pi, math.pi) * 0.5 for _ in range(nq)]
            rest = [rng.uniform(-2.0, 2.0) for _ in range(4 * nq)]
            f.write(" ".join(repr(x) for x in q + rest) + "\n")
    return path


def run(program, urdf, states, batches, calls, kernel, *more):
    """Times one kernel (and, with `more`, the iorac kernel the probe times beside it): the
    batches of one run of `program`, by kernel name."""
    out = subprocess.run(
        [str(program), str(urdf), str(states), str(batches), str(calls), kernel, *more],
        check=True, capture_output=True, text=True,
    ).stdout
    times = {}
    for line in out.splitlines():
        name, *values = line.split()
        times[name] = [float(v) for v in values]
    return times


def instructions(program, urdf, states, kernel, calls=(100, 300)):
    """Instructions of one call of `kernel` (callgrind): two runs of a warm-up batch and one
    batch of `calls[0]` and `calls[1]` calls, the difference over the extra calls."""
    counts = []
    for c in calls:
        out = WORK / "callgrind.out"
        subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}",
             str(program), str(urdf), str(states), "1", str(c), kernel],
            check=True, capture_output=True, text=True,
        )
        summary = [l for l in out.read_text().splitlines() if l.startswith("summary:")]
        counts.append(int(summary[0].split()[1]))
    return (counts[1] - counts[0]) / (2 * (calls[1] - calls[0]))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3,
                        help="rounds; in each, every kernel is timed on both sides back to back")
    parser.add_argument("--batches", type=int, default=41, help="batches a kernel a round")
    parser.add_argument("--calls", type=int, default=2000, help="calls a batch")
    parser.add_argument("--states", type=int, default=64, help="random states a model")
    parser.add_argument("--only", default=None, help="comma-separated model names")
    parser.add_argument("--kernels", default=None,
                        help="comma-separated iorac kernel names (default: all)")
    parser.add_argument("--instructions", action="store_true",
                        help="count instructions a call (valgrind) instead of timing")
    parser.add_argument("--separate-processes", action="store_true",
                        help="time iorac (kernel_times) and Pinocchio (the probe) in separate "
                             "processes, back to back, instead of batch by batch in one")
    args = parser.parse_args()
    WORK.mkdir(parents=True, exist_ok=True)
    models = []
    for n in CHAINS:
        path = WORK / f"chain{n}.urdf"
        path.write_text(chain_urdf(n))
        models.append((f"chain{n}", path))
    models += DESCRIPTIONS
    if args.only:
        keep = set(args.only.split(","))
        models = [m for m in models if m[0] in keep]
    pairs = PAIRS
    if args.kernels:
        keep = args.kernels.split(",")
        unknown = [k for k in keep if k not in dict(PAIRS)]
        if unknown:
            parser.error(f"unknown kernel {unknown[0]!r}; the kernels are "
                         + ", ".join(k for k, _ in PAIRS))
        pairs = [p for p in PAIRS if p[0] in keep]
    kernels = list(dict.fromkeys(k for k, _ in pairs))  # each iorac kernel once
    rust = build_rust()
    prefix = cmeel_prefix()
    probe = build_probe(prefix) if prefix else None
    together = bool(probe) and not args.instructions and not args.separate_processes
    joint_probe = build_iorac_probe(prefix) if together else None
    if probe is None:
        print("Pinocchio not found (pip install pin cmeel-eigen cmeel-urdfdom-headers): "
              "iorac's times only", file=sys.stderr)
    rows = []
    for name, urdf in models:
        nq = nq_of(urdf)
        states = write_states(WORK / f"{name}.states", nq, args.states, seed=nq)
        if args.instructions:
            ours = {k: instructions(rust, urdf, states, k) for k in kernels}
            theirs = {}
            for kernel, reference in pairs:
                if probe and reference not in theirs:
                    theirs[reference] = min(
                        instructions(probe, urdf, states, f"{reference}:{v}")
                        for v in range(CONVENTIONS.get(reference, 1))
                    ) if reference in CONVENTIONS else instructions(probe, urdf, states, reference)
                rows.append((name, nq, kernel, reference, ours[kernel], theirs.get(reference)))
            print(f"{name}: done", file=sys.stderr)
            continue
        if together:
            # Each pair in one process, the two sides batch by batch in turn; each ratio
            # from the batches of its own runs.
            for kernel, reference in pairs:
                a, b = [], []
                for _ in range(args.rounds):
                    got = run(joint_probe, urdf, states, args.batches, args.calls, reference,
                              kernel)
                    b.extend(got[reference])
                    a.extend(got[f"iorac:{kernel}"])
                rows.append((name, nq, kernel, reference, statistics.median(a),
                             statistics.median(b)))
            print(f"{name}: done", file=sys.stderr)
            continue
        ours = {}
        theirs = {}
        # Kernel by kernel, the two sides back to back (their order alternating by round),
        # so that a drift of the host's speed between runs falls on both sides of a ratio.
        # A Pinocchio kernel compared with two of iorac's (coriolis, rnea) is timed next to
        # each, and its median is over all of its batches.
        references = {k: [r for kk, r in pairs if kk == k] for k in kernels}
        for r in range(args.rounds):
            for kernel in kernels:
                sides = [(ours, rust, kernel)]
                if probe:
                    sides += [(theirs, probe, ref) for ref in references[kernel]]
                if r % 2 == 1:
                    sides.reverse()
                for target, program, name_run in sides:
                    got = run(program, urdf, states, args.batches, args.calls, name_run)
                    for k, v in got.items():
                        target.setdefault(k, []).extend(v)
        for kernel, reference in pairs:
            a = statistics.median(ours[kernel])
            b = statistics.median(theirs[reference]) if probe else None
            rows.append((name, nq, kernel, reference, a, b))
        print(f"{name}: done", file=sys.stderr)
    unit = "instructions" if args.instructions else "ns"
    print(f"| model | nq | kernel (Pinocchio's) | iorac {unit} | Pinocchio {unit} | ratio |")
    print(f"|---|---|---|---|---|---|")
    worst = 0.0
    for name, nq, kernel, reference, a, b in rows:
        if b is None:
            if (kernel, reference) not in BOUNDS:
                print(f"| {name} | {nq} | {kernel} | {a:.0f} | | |")
        else:
            bound = (kernel, reference) in BOUNDS
            if not bound:
                worst = max(worst, a / b)
            label = f"{reference}, a bound: computes less" if bound else reference
            print(f"| {name} | {nq} | {kernel} ({label}) | {a:.0f} | {b:.0f} | {a / b:.2f} |")
    if probe:
        print(f"\nlargest ratio against an equivalent kernel: {worst:.2f}")


if __name__ == "__main__":
    main()
