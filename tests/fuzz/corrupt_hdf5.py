#!/usr/bin/env python3
"""Corruption fuzz of the results-file readers: flips random bytes of a chainsim output and runs
`chainsim info` and `chainsim analyze` on each copy. Every copy must give exit 0 (the flips hit
bytes nobody reads) or exit 1 with one line on stderr; a signal, a hang or any other outcome is
counted and listed.

  tests/fuzz/corrupt_hdf5.py CHAINSIM FILE.h5 [--cases 500] [--flips 3] [--span 40960] [--seed 1]
"""
import argparse
import collections
import os
import random
import shutil
import signal
import subprocess
import tempfile
import time


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("chainsim")
    ap.add_argument("file")
    ap.add_argument("--cases", type=int, default=500)
    ap.add_argument("--flips", type=int, default=3)
    ap.add_argument("--span", type=int, default=40960, help="flip bytes among the first SPAN")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--keep", help="directory to keep the files that crashed or hung")
    args = ap.parse_args()

    original = open(args.file, "rb").read()
    span = min(args.span, len(original))
    rng = random.Random(args.seed)
    outcomes = collections.Counter()
    bad = []
    slowest = 0.0
    work = tempfile.mkdtemp(prefix="chainsim-corrupt-")
    try:
        for case in range(args.cases):
            data = bytearray(original)
            for _ in range(args.flips):
                data[rng.randrange(span)] ^= rng.randrange(1, 256)
            for command in ("info", "analyze"):
                path = os.path.join(work, "case.h5")
                with open(path, "wb") as f:
                    f.write(data)
                start = time.monotonic()
                try:
                    p = subprocess.run([args.chainsim, command, path], capture_output=True, text=True,
                                       errors="replace", timeout=args.timeout,
                                       env=dict(os.environ, OMP_NUM_THREADS="1", OMP_PROC_BIND="false"))
                    rc = p.returncode
                    lines = [l for l in p.stderr.splitlines() if l.strip()]
                except subprocess.TimeoutExpired:
                    rc, lines = "hang", []
                slowest = max(slowest, time.monotonic() - start)
                if rc == 0:
                    kind = "ok"
                elif rc == 1 and len(lines) == 1:
                    kind = "exit 1, one line"
                elif rc == "hang":
                    kind = "hang"
                elif isinstance(rc, int) and rc < 0:
                    kind = "signal " + signal.Signals(-rc).name
                else:
                    kind = f"exit {rc}, {len(lines)} lines"
                outcomes[(command, kind)] += 1
                if kind not in ("ok", "exit 1, one line"):
                    bad.append((case, command, kind, lines[-1:] if lines else ""))
                    if args.keep:
                        os.makedirs(args.keep, exist_ok=True)
                        shutil.copy(path, os.path.join(args.keep, f"case{case}-{command}.h5"))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    for (command, kind), n in sorted(outcomes.items()):
        print(f"{command:8s} {kind:24s} {n}")
    for b in bad[:20]:
        print("  bad:", *b)
    print(f"{len(bad)} bad outcomes of {2 * args.cases} runs; slowest run {slowest:.2f} s")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
