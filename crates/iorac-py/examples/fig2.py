#!/usr/bin/env python3
"""Paper Fig. 2 from Python: the Arm4D exoskeleton with its forearm (body 2) unknown,
IO-RAC with c1 = 4 and J_w = J_u, 300 s (scenarios/fig2.toml), run by the library's
simulator; prints the RMS tracking error and the final mass estimate and, when matplotlib
is installed, plots the tracking errors and the parameter estimates into a PNG.

    python crates/iorac-py/examples/fig2.py [--scenario scenarios/fig2.toml] [--out fig2.png]
"""

import argparse
import pathlib
import sys

import numpy as np

import iorac

ROOT = pathlib.Path(__file__).resolve().parents[3]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(ROOT / "scenarios" / "fig2.toml"))
    parser.add_argument("--out", default="fig2.png", help="PNG file of the plot")
    args = parser.parse_args()

    scenario = iorac.Scenario(args.scenario)
    result = iorac.run(scenario)
    run = result.run("iorac")
    t = result.t
    late = t >= 60.0
    print(f"{scenario.name}: {len(t)} samples, {t[-1]:.0f} s")
    for name in scenario.controlled_names:
        eps = run[f"q.{name}"] - result[f"r.{name}"]
        print(f"  RMS eps {name} over [60, 300] s: {np.sqrt(np.mean(eps[late] ** 2)):.3e} rad")
    m_hat = run["p_hat.body2.m"]
    m_true = scenario.p_true[scenario.parameter_names.index("body2.m")]
    print(f"  mass of body 2: estimate {m_hat[-1]:.4f} kg, true {m_true:.4f} kg")

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed (pip install matplotlib): no plot", file=sys.stderr)
        return
    fig, (ax_eps, ax_p) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for name in scenario.controlled_names:
        ax_eps.plot(t, run[f"q.{name}"] - result[f"r.{name}"], lw=0.6, label=f"eps {name}")
    ax_eps.set_ylabel("tracking error (rad)")
    ax_eps.legend(ncol=4, fontsize=8)
    for k, name in enumerate(scenario.parameter_names):
        line, = ax_p.plot(t, run[f"p_hat.{name}"], lw=0.8, label=name)
        ax_p.axhline(scenario.p_true[k], color=line.get_color(), lw=0.5, ls="--")
    ax_p.set_xlabel("t (s)")
    ax_p.set_ylabel("estimate (dashed: true)")
    ax_p.legend(ncol=4, fontsize=8)
    fig.suptitle("Arm4D, paper Fig. 2: IO-RAC with body 2 unknown")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"  plot: {args.out}")


if __name__ == "__main__":
    main()
