#!/usr/bin/python3
"""Plot `chainsim bench --json` output: grain-steps/s against ensemble size M.

usage: plot_bench.py BENCH.json OUT.png

One panel per (grains, precision): a line per (backend, threads, integrator, exponent, observer)
with the min..max spread as a band, and the plain C++ three-loop baselines of the same grains
and precision as dashed horizontal lines. Runs with /usr/bin/python3 (matplotlib).
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv):
    if len(argv) != 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    with open(argv[1]) as f:
        bench = json.load(f)
    rows = bench["rows"]
    kernel = [r for r in rows if r["kind"] == "kernel"]
    plain = [r for r in rows if r["kind"] == "plain" and r["variant"] == "three"]
    panels = sorted({(r["grains"], r["precision"]) for r in kernel}, key=lambda k: (k[0], k[1] != "double"))
    if not panels:
        print("plot_bench.py: no kernel rows in " + argv[1], file=sys.stderr)
        return 1
    fig, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 4.8), squeeze=False, sharey=True)
    for ax, (grains, precision) in zip(axes[0], panels):
        lines = {}
        for r in kernel:
            if r["grains"] != grains or r["precision"] != precision:
                continue
            key = (r["backend"], r["threads"], r["variant"], r["p"], r["watch"])
            lines.setdefault(key, []).append(r)
        for key in sorted(lines):
            backend, threads, method, p, watch = key
            pts = sorted(lines[key], key=lambda r: r["members"])
            m = [r["members"] for r in pts]
            label = f"{backend} {threads}t {method} p={p:g}" + ("" if watch == "peaks" else f" ({watch})")
            (line,) = ax.plot(m, [r["median"] for r in pts], marker="o", ms=4, label=label)
            ax.fill_between(m, [r["min"] for r in pts], [r["max"] for r in pts], color=line.get_color(), alpha=0.15)
        for r in plain:
            if r["grains"] != grains or r["precision"] != precision:
                continue
            ax.axhline(r["median"], ls="--", lw=1, color="k" if r["law"] == "hertz" else "grey",
                       label=f"plain loop {r['law']} p={r['p']:g}, {r['threads']}t ({r['group']})")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("members M")
        ax.set_title(f"N = {grains}, {precision}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6.5, loc="lower right")
    axes[0][0].set_ylabel("grain-steps / s (median; band: min..max)")
    machine = bench.get("machine", {})
    fig.suptitle(f"chainsim bench ({bench.get('mode', '')}), {bench.get('date', '')}: {machine.get('cpu', '')}, "
                 f"{machine.get('logical_cpus', '')} CPUs, {machine.get('compiler', '')}, "
                 f"active window off, git {bench.get('git_revision', '')}", fontsize=9)
    fig.tight_layout()
    fig.savefig(argv[2], dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
