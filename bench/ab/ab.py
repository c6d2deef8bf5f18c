#!/usr/bin/env python3
"""Times the dynamics kernels of a git revision against the working tree, in one process.

Where two versions of a kernel differ by a few per cent, timing them in separate processes
on a shared machine cannot tell them apart. This script exports `crates/iorac-dynamics` of
REVISION into `target/ab/old/`, builds `harness.rs` linked with both builds (the old one
under the package name `iorac-dynamics-old`), and for each model and kernel times the two
sides batch by batch in turn (`harness.rs`). Models and states are those of
`bench/pinocchio/compare.py` (serial chains of 2-32 joints, the repository's
descriptions). It prints one line a model and kernel: the median batch of each side, their
ratio (working tree over REVISION; below 1: the working tree is faster) and the median of
the per-pair ratios, and notes when the two give different numbers. Run from the
repository root:

    python3 bench/ab/ab.py 07f84f2 --kernels crba,rnea --only chain8,ur5_like

It is a measurement for development, not a test: CI does not run it.
"""

import argparse
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench" / "pinocchio"))
import compare  # noqa: E402  (the models and states of the Pinocchio comparison)

WORK = ROOT / "target" / "ab"
KERNELS = ["crba", "coriolis_christoffel", "coriolis_body_jacobian", "rnea", "slotine_li",
           "gravity", "regressor", "forward_dynamics"]


def workspace_tables():
    """The [workspace.package] and [workspace.dependencies] tables of the root manifest."""
    text = (ROOT / "Cargo.toml").read_text()
    tables = []
    for name in ("workspace.package", "workspace.dependencies"):
        match = re.search(r"^\[" + re.escape(name) + r"\]\n(.*?)(?=^\[|\Z)", text, re.M | re.S)
        if not match:
            sys.exit(f"ab.py: no [{name}] in Cargo.toml")
        tables.append(f"[{name}]\n{match.group(1)}")
    return "\n".join(tables)


def build(revision):
    """Exports REVISION's iorac-dynamics, writes the harness workspace and builds it."""
    old = WORK / "old"
    subprocess.run(["rm", "-rf", str(old)], check=True)
    old.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", revision,
                              "crates/iorac-dynamics/Cargo.toml", "crates/iorac-dynamics/src"],
                             capture_output=True)
    if archive.returncode != 0:
        sys.exit(f"ab.py: git archive {revision}: {archive.stderr.decode().strip()}")
    subprocess.run(["tar", "-x", "-C", str(old), "--strip-components=2"], input=archive.stdout,
                   check=True)
    manifest = (old / "Cargo.toml").read_text()
    manifest = manifest.replace('name = "iorac-dynamics"', 'name = "iorac-dynamics-old"', 1)
    # the old package is built as a library only
    manifest = manifest.split("\n[dev-dependencies]")[0].split("\n[[bench]]")[0] + "\n"
    (old / "Cargo.toml").write_text(manifest)
    harness = WORK / "harness"
    (harness / "src").mkdir(parents=True, exist_ok=True)
    (harness / "src" / "main.rs").write_text((Path(__file__).parent / "harness.rs").read_text())
    (harness / "Cargo.toml").write_text(
        '[package]\nname = "harness"\nversion = "0.1.0"\nedition = "2021"\n\n[dependencies]\n'
        'old = { package = "iorac-dynamics-old", path = "../old" }\n'
        f'new = {{ package = "iorac-dynamics", path = "{ROOT / "crates" / "iorac-dynamics"}" }}\n')
    (WORK / "Cargo.toml").write_text(
        '[workspace]\nmembers = ["old", "harness"]\nresolver = "2"\n\n' + workspace_tables()
        + "\n[profile.release]\ndebug = false\n")
    print(f"building the harness (iorac-dynamics of {revision} and of the working tree)",
          file=sys.stderr)
    subprocess.run(["cargo", "build", "--release", "--quiet", "--manifest-path",
                    str(WORK / "Cargo.toml"), "-p", "harness"], check=True)
    return WORK / "target" / "release" / "harness"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("revision", help="git revision to compare the working tree with")
    parser.add_argument("--kernels", default="crba,rnea",
                        help="comma-separated kernels (" + ", ".join(KERNELS) + ")")
    parser.add_argument("--only", default=None, help="comma-separated model names")
    parser.add_argument("--pairs", type=int, default=300, help="batch pairs a kernel")
    parser.add_argument("--calls", type=int, default=200, help="calls a batch")
    args = parser.parse_args()
    kernels = args.kernels.split(",")
    unknown = [k for k in kernels if k not in KERNELS]
    if unknown:
        parser.error(f"unknown kernel {unknown[0]!r}; the kernels are " + ", ".join(KERNELS))
    compare.WORK.mkdir(parents=True, exist_ok=True)
    models = []
    for n in compare.CHAINS:
        path = compare.WORK / f"chain{n}.urdf"
        path.write_text(compare.chain_urdf(n))
        models.append((f"chain{n}", path))
    models += compare.DESCRIPTIONS
    if args.only:
        keep = set(args.only.split(","))
        missing = keep - {name for name, _ in models}
        if missing:
            parser.error(f"unknown model {sorted(missing)[0]!r}")
        models = [m for m in models if m[0] in keep]
    harness = build(args.revision)
    for name, urdf in models:
        nq = compare.nq_of(urdf)
        states = compare.write_states(compare.WORK / f"{name}.states", nq, 64, seed=nq)
        for kernel in kernels:
            out = subprocess.run([str(harness), str(urdf), str(states), kernel,
                                  str(args.pairs), str(args.calls)],
                                 capture_output=True, text=True)
            if out.returncode != 0:
                sys.exit(f"ab.py: {name} {kernel}: {out.stderr.strip()}")
            print(f"{name} (nq {nq}) {out.stdout.strip()}")


if __name__ == "__main__":
    main()
