#!/usr/bin/env python3
"""Pareto plot of `chainsim tradeoff --json`: error against cost, log-log.

usage: plot_tradeoff.py TRADEOFF.json OUT.png
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from figure_files import save_figure  # noqa: E402


def main(path, out):
    data = json.load(open(path))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    markers = {"gear4": "o", "gear6": "s", "verlet": "^"}
    colors = {"double": "tab:blue", "float": "tab:orange"}
    for ax, key, label in [(axes[0], "peak", "worst leading-peak error (depths 100, 500, 1000)"),
                           (axes[1], "exponent_error", "error of the fitted exponent")]:
        for method in markers:
            for precision in colors:
                rows = [r for r in data["rows"] if r["method"] == method and r["precision"] == precision]
                pts = []
                for r in rows:
                    err = max(e for e in r["peak_error"] if e is not None) if key == "peak" and any(
                        e is not None for e in r["peak_error"]) else r.get(key)
                    if err is not None and err > 0 and r["wall_seconds"]:
                        pts.append((r["wall_seconds"], err))
                if pts:
                    pts.sort()
                    ax.plot(*zip(*pts), marker=markers[method], color=colors[precision],
                            label=f"{method} {precision}", alpha=0.85)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("cost: wall time of the run (s, 2 cores)")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    rec = data.get("recommendation")
    fig.suptitle("speed against accuracy, kicks v_i = " + ", ".join(f"{k:g}" for k in data["kicks"]) +
                 (f"; recommended: {rec['method']} {rec['precision']} dt = {rec['dt']:.3g}" if rec else ""))
    fig.tight_layout()
    save_figure(fig, out, dpi=120)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
