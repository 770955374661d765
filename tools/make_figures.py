#!/usr/bin/env python3
"""The README's figures, from the shipped scenarios (docs/figures/*.png).

    python tools/make_figures.py [--out docs/figures]

curl.png: the paper's six chambers on the geometrically exact strip (paper-6-chambers-curl),
its shape in the plane at several instants of the pulse, and the tip's rotation over time.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def curl_figure(out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import phs_blocks as pb
    from phs_blocks.scenario import shipped_scenario
    from phs_blocks.run_figures import _chamber_spans

    sc = pb.load_scenario(shipped_scenario("paper-6-chambers-curl"))
    result = sc.simulate()
    nodes = np.asarray(sc.beam.mesh(sc.chambers))
    rotation = np.degrees(result["tip_rotation"])
    picks = [np.searchsorted(result.time, t) for t in (0.5, 0.52, 0.55, 0.67, 2.0, 6.0, 7.0)]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [1.1, 1]})
    cmap = plt.get_cmap("viridis")
    for k, i in enumerate(picks):
        color = cmap(k / (len(picks) - 1))
        shape = result.centreline[i] * 1e3
        ax.plot(shape[:, 0], shape[:, 1], color=color, lw=1.5, label=f"t = {result.time[i]:.2f} s")
        for c in sc.chambers:
            span = _chamber_spans(nodes, result.centreline[i], c.start, c.end) * 1e3
            ax.plot(span[[0, -1], 0], span[[0, -1], 1], "|", color=color, ms=5)
    ax.plot([0], [0], "ks", ms=6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title("shape (chamber ends marked)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    bx.plot(result.time, rotation, "k-", lw=1.2)
    bx.axhline(180, color="0.6", lw=0.8, ls="--")
    bx.set_xlabel("time [s]")
    bx.set_ylabel("tip rotation [deg]")
    bx.set_title(f"{sc.signals['u_H'].amplitude / 1e3:g} kV pulse, 0.5 to 6 s", fontsize=10)
    bx.grid(alpha=0.3)
    fig.suptitle("paper-6-chambers-curl: the paper's chambers, geometrically exact strip, relative coupling",
                 fontsize=10)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "curl.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "docs" / "figures"))
    args = parser.parse_args(argv)
    print("wrote", curl_figure(Path(args.out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
