#!/usr/bin/env python3
"""The files .ci/tidy-check.sh checks, and a compile database that names them.

    tidy-units.py BUILD OUT [CHANGED...]

Writes OUT/compile_commands.json: BUILD's, with each unity unit (CHAINSIM_UNITY_HOST) replaced by
the files it includes, each with the unit's own command, and no precompiled header. clang-tidy
checks files, a unity unit's file is generated in BUILD, and clang reads no g++ PCH: without
this, the files of every unity unit and of every target with a PCH went unchecked.

Prints the project's files (src/, tests/) to check: every one if CHANGED is empty, else those
that are a changed file or include one. A file compiled alone is looked up in BUILD's dependency
log (ninja -t deps); a file of a unity unit, whose log lists the whole unit's includes, is run
through its command's preprocessor (-MM), only when a header changed.
"""
import json
import os
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor


def unity_members(path):
    with open(path) as f:
        return re.findall(r'^#include "(.*)"$', f.read(), re.M)


def without_pch(command):
    """The command without CMake's precompiled header: clang cannot read g++'s, and a file must
    compile without it (CHAINSIM_PRECOMPILE=OFF)."""
    return re.sub(r" -Winvalid-pch| -include \S*/cmake_pch\.hxx", "", command)


def expand(db):
    """(entries, the files that came from a unity unit)"""
    out, from_unity = [], set()
    for e in db:
        e = dict(e, command=without_pch(e["command"]))
        if "/Unity/unity_" not in e["file"]:
            out.append(e)
            continue
        for source in unity_members(e["file"]):
            out.append({"directory": e["directory"], "file": source,
                        "command": e["command"].replace(e["file"], source)})
            from_unity.add(source)
    return out, from_unity


def includes(entry):
    """The files entry's preprocessor reads (-MM: the project's, not the system's)."""
    args = shlex.split(entry["command"])
    if "-o" in args:
        i = args.index("-o")
        del args[i:i + 2]
    args = [a for a in args if a != "-c" and a != entry["file"]] + ["-MM", "-MF", "-", entry["file"]]
    run = subprocess.run(args, cwd=entry["directory"], capture_output=True, text=True)
    if run.returncode != 0:
        return None  # unknown: checked, to be safe
    text = run.stdout.replace("\\\n", " ")
    return {os.path.normpath(os.path.join(entry["directory"], f)) for f in text.split(":", 1)[-1].split()}


def logged_deps(build):
    """{object: its includes} for the build's objects, from ninja's dependency log."""
    deps, obj = {}, None
    log = subprocess.run(["ninja", "-C", build, "-t", "deps"], capture_output=True, text=True).stdout
    for line in log.splitlines():
        if line and not line.startswith(" "):
            obj = line.split(":", 1)[0]
            deps[obj] = set()
        elif line.startswith("    ") and obj is not None:
            deps[obj].add(line.strip())
    return deps


def object_of(entry):
    args = shlex.split(entry["command"])
    return args[args.index("-o") + 1] if "-o" in args else None


def main():
    build, out, changed = sys.argv[1], sys.argv[2], sys.argv[3:]
    root = os.getcwd()
    with open(os.path.join(build, "compile_commands.json")) as f:
        entries, from_unity = expand(json.load(f))
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "compile_commands.json"), "w") as f:
        json.dump(entries, f, indent=1)
    mine = re.compile("^" + re.escape(root) + "/(src|tests)/")
    units = sorted({e["file"] for e in entries if mine.match(e["file"])})
    if changed:
        want = {os.path.join(root, c) for c in changed}
        headers = any(not c.endswith(".cpp") for c in changed)
        deps = logged_deps(build) if headers else {}
        by_file = {e["file"]: e for e in entries}
        todo = [u for u in units if headers and u in from_unity and u not in want]
        with ThreadPoolExecutor(os.cpu_count() or 2) as pool:
            read = dict(zip(todo, pool.map(lambda u: includes(by_file[u]), todo)))
        def needed(u):
            if u in want:
                return True
            if not headers:
                return False
            seen = read.get(u) if u in from_unity else deps.get(object_of(by_file[u]))
            return seen is None or bool(seen & want)
        units = [u for u in units if needed(u)]
    print("\n".join(units))


if __name__ == "__main__":
    main()
