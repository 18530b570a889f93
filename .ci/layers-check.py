#!/usr/bin/python3
"""The include graph of src/ and kernels/ against the layers of cmake/layers.txt (CI, seconds).

Every `#include "FOLDER/..."` of a file in a layer's folder must name that layer or one below it
(what the layers it builds on build on, and so on). Prints the layers, what each includes, and
each include against the flow; exits 1 when there is one. The build refuses such an include too
(each layer's target sees only its own folder and those below): this check names them all at
once, without a build, and covers what no build here compiles (src/parallel without MPI).
    .ci/layers-check.py [ROOT]      (default: the checkout holding this script)
"""
import os
import re
import sys

root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), ".."))
below = {}  # layer -> the layers it builds on directly, in the table's order
with open(os.path.join(root, "cmake", "layers.txt")) as table:
    for line in table:
        words = line.split("#")[0].split()
        if not words:
            continue
        layer, on = words[0], words[1:]
        unknown = [w for w in on if w not in below]
        if layer in below or unknown:
            sys.exit(f"layers-check: cmake/layers.txt: {line.strip()!r}: "
                     + ("given twice" if layer in below else f"builds on {', '.join(unknown)}, not above it"))
        below[layer] = on


def reach(layer):  # the layer and every layer below it
    seen, todo = {layer}, list(below[layer])
    while todo:
        b = todo.pop()
        if b not in seen:
            seen.add(b)
            todo.extend(below[b])
    return seen


def folder_of(layer):
    return os.path.join(root, "kernels") if layer == "kernels" else os.path.join(root, "src", layer)


include = re.compile(r'^\s*#\s*include\s*"(([a-z_]+)/[^"]*)"')
violations, edges, unlayered = [], {}, []
for name in os.listdir(os.path.join(root, "src")):
    if os.path.isdir(os.path.join(root, "src", name)) and name not in below:
        unlayered.append(f"src/{name}")
for layer in below:
    allowed = reach(layer)
    for directory, _, files in os.walk(folder_of(layer)):
        for f in sorted(files):
            if not f.endswith((".hpp", ".cpp", ".h", ".cc")):
                continue
            path = os.path.join(directory, f)
            with open(path, errors="replace") as text:
                for number, line in enumerate(text, 1):
                    m = include.match(line)
                    if not m or m.group(2) not in below:  # a file's own subfolder ("laws/..."), or not a layer
                        continue
                    edges.setdefault(layer, set()).add(m.group(2))
                    if m.group(2) not in allowed:
                        violations.append(f"{os.path.relpath(path, root)}:{number}: {layer} includes "
                                          f'"{m.group(1)}" ({m.group(2)} is not below {layer})')

print("layers-check: the layers, lowest first, and what each includes:")
for layer in below:
    others = sorted(edges.get(layer, set()) - {layer}, key=list(below).index)
    print(f"  {layer:9} builds on {' '.join(below[layer]) or '-':22} includes {' '.join(others) or '-'}")
for folder in unlayered:
    violations.append(f"{folder}: a folder of src/ in no layer of cmake/layers.txt")
print(f"layers-check: {len(violations)} include(s) against the flow")
for v in violations:
    print("  " + v)
sys.exit(1 if violations else 0)
