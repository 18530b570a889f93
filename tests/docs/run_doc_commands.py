#!/usr/bin/env python3
"""Run the shell commands of README.md and docs/*.md, so that the documentation cannot rot.

    /usr/bin/python3 tests/docs/run_doc_commands.py [--build build/openmp] [--timeout 180] [PAGE ...]

Every fenced block whose info string is `sh` is run; a block whose fence has, on the line just
before it, `<!-- doc-test: skip (REASON) -->` is not (the reason is required). Each page's blocks
run in order, in one fresh temporary directory holding a copy of the source tree's runs/, docs/
and python/, with the build directory linked as build/openmp and put first on PATH (so
`build/openmp/chainsim ...` and `chainsim ...` both work), each block under
`bash -e -o pipefail` with a time limit. A failure names the page, the block's line and the tail
of its stderr. Every relative link of the pages (and its #anchor, as GitHub makes them from the
headings) must exist too. Blocks of other kinds (toml, python, plain) are not run.
Convention and rules: docs/README.md.
"""
import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
RUN_INFO = "sh"
FENCE = re.compile(r"^(```+|~~~+)\s*([\w+-]*)")
SKIP = re.compile(r"^\s*<!--\s*doc-test:\s*skip\s*\((.+)\)\s*-->\s*$")
MARKER = re.compile(r"<!--\s*doc-test")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def pages(args):
    if args.pages:
        return [os.path.relpath(os.path.abspath(p), ROOT) for p in args.pages]
    docs = sorted(os.path.join("docs", f) for f in os.listdir(os.path.join(ROOT, "docs")) if f.endswith(".md"))
    return ["README.md"] + docs


def blocks(page):
    """(line of the fence, info string, text, skip reason or None) of each fenced block."""
    lines = open(os.path.join(ROOT, page), encoding="utf-8").read().split("\n")
    out, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            if MARKER.search(lines[i]) and not SKIP.match(lines[i]):
                raise SystemExit(f"{page}:{i + 1}: a doc-test marker must read <!-- doc-test: skip (REASON) -->")
            i += 1
            continue
        fence, info, start = m.group(1), m.group(2), i
        skip = SKIP.match(lines[i - 1]) if i > 0 else None
        body = []
        i += 1
        while i < len(lines) and not lines[i].startswith(fence):
            body.append(lines[i])
            i += 1
        out.append((start + 1, info, "\n".join(body) + "\n", skip.group(1).strip() if skip else None))
        i += 1
    return out


def anchors(path, cache={}):
    """GitHub's heading anchors of a markdown file."""
    if path not in cache:
        names, in_fence = set(), False
        for line in open(path, encoding="utf-8"):
            if FENCE.match(line):
                in_fence = not in_fence
            m = None if in_fence else re.match(r"^#{1,6}\s+(.*?)\s*#*\s*$", line)
            if m:
                a = m.group(1).strip().lower()
                a = re.sub(r"[^\w\- ]", "", a).replace(" ", "-")
                base, n = a, 1
                while a in names:
                    a, n = f"{base}-{n}", n + 1
                names.add(a)
        cache[path] = names
    return cache[path]


def check_links(page):
    """Every relative link of the page (outside code) names a file or folder that exists, and
    its anchor a heading there."""
    bad, in_fence = [], False
    for n, line in enumerate(open(os.path.join(ROOT, page), encoding="utf-8"), 1):
        if FENCE.match(line):
            in_fence = not in_fence
            continue
        if in_fence:
            continue
        for m in LINK.finditer(re.sub(r"`[^`]*`", "", line)):
            target = m.group(1)
            if re.match(r"^[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            full = os.path.normpath(os.path.join(ROOT, os.path.dirname(page), path)) if path else os.path.join(ROOT, page)
            if not os.path.exists(full):
                bad.append(f"{page}:{n}: link to {target}: no such file")
            elif anchor and full.endswith(".md") and anchor not in anchors(full):
                bad.append(f"{page}:{n}: link to {target}: no heading #{anchor} there")
    return bad


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build", "openmp"),
                    help="build directory with chainsim and chainsim-bench (default build/openmp)")
    ap.add_argument("--timeout", type=float, default=180.0, help="seconds per block (default 180)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary directories")
    ap.add_argument("pages", nargs="*", help="pages to run (default README.md and docs/*.md)")
    args = ap.parse_args()
    build = os.path.abspath(args.build)
    for exe in ("chainsim", "chainsim-bench"):
        if not os.access(os.path.join(build, exe), os.X_OK):
            print(f"run_doc_commands: no {exe} in {build} (--build DIR)", file=sys.stderr)
            return 2

    env = dict(os.environ)
    env["PATH"] = build + os.pathsep + env.get("PATH", "")
    env.setdefault("OMP_NUM_THREADS", "2")
    env.setdefault("OMP_WAIT_POLICY", "passive")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env["MPLBACKEND"] = "Agg"
    env.pop("CHAINSIM_BINARY", None)  # as a user's shell: the package finds build/openmp/chainsim

    failures, ran, skipped, t0 = [], 0, [], time.monotonic()
    for page in pages(args):
        failures += check_links(page)
        todo = []
        for line, info, text, skip in blocks(page):
            if info != RUN_INFO:
                continue
            if skip is not None:
                skipped.append(f"{page}:{line}: {skip}")
            else:
                todo.append((line, text))
        if not todo:
            continue
        work = tempfile.mkdtemp(prefix="chainsim-doc-")
        try:
            for folder in ("runs", "docs", "python"):
                shutil.copytree(os.path.join(ROOT, folder), os.path.join(work, folder),
                                ignore=shutil.ignore_patterns("__pycache__"))
            os.makedirs(os.path.join(work, "build"))
            os.symlink(build, os.path.join(work, "build", "openmp"))
            os.makedirs(os.path.join(work, "out"))
            for line, text in todo:
                start = time.monotonic()
                # A session of its own: on a timeout the whole group goes (bash and what it started).
                proc = subprocess.Popen(["bash", "-e", "-o", "pipefail", "-c", text], cwd=work, env=env,
                                        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True, start_new_session=True)
                try:
                    _, err = proc.communicate(timeout=args.timeout)
                    status = None if proc.returncode == 0 else f"exit {proc.returncode}"
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    _, err = proc.communicate()
                    status = f"took more than {args.timeout:g} s"
                ran += 1
                took = time.monotonic() - start
                print(f"{page}:{line}: {'ok' if status is None else 'FAILED (' + status + ')'} in {took:.1f} s",
                      flush=True)
                if status is not None:
                    tail = "\n".join("    " + s for s in err.rstrip().split("\n")[-15:])
                    failures.append(f"{page}:{line}: the block failed ({status}); its stderr ends:\n{tail}")
        finally:
            if args.keep:
                print(f"{page}: kept {work}")
            else:
                shutil.rmtree(work, ignore_errors=True)

    for s in skipped:
        print(f"skipped {s}")
    print(f"run_doc_commands: {ran} block(s) run, {len(skipped)} skipped, {len(failures)} failure(s), "
          f"{time.monotonic() - t0:.0f} s")
    for f in failures:
        print(f, file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
