#!/usr/bin/python3
"""Registers, stack, spills and SASS bytes of each advance kernel, per family (cmake/cuda-compile-check.sh).

    cmake/kernel-resources.py LOG CUBIN_DIR [--families kernels/families.hpp]

LOG is the build log of units compiled with nvcc --resource-usage (ptxas' lines per entry function);
CUBIN_DIR holds the cubins nvcc kept (--keep), whose .text.<kernel> sections give the SASS size. Prints
a Markdown table, one row per (family, precision, method, observer), in the table's order.
"""
import glob
import re
import subprocess
import sys

# One kernel per (family, precision, method), the pulse its flag: chainsim::Advance<Kokkos::Cuda,
# double, chainsim::method::Gear4, 0>. Before 2026-12-21 one per observer setting too, with
# (chainsim::Watch)1 (peaks) or 2 (pulse) before the family's index.
WATCH = {"0": "nothing", "1": "peaks", "2": "pulse", None: "peaks, pulse flag"}
ADVANCE = re.compile(r"chainsim::Advance<Kokkos::Cuda, (double|float), chainsim::method::(\w+), "
                     r"(?:\(chainsim::Watch\)(\d), )?(\d+)>")


def demangle(names):
    out = subprocess.run(["c++filt"], input="\n".join(names), capture_output=True, text=True, check=True).stdout
    return dict(zip(names, out.splitlines()))


def family_names(path):
    with open(path) as f:
        return re.findall(r'^ *\{"([a-z0-9_]+)",', f.read(), re.M)


def ptxas_usage(log):
    """Mangled entry name -> {registers, stack, spill_stores, spill_loads}."""
    usage, current = {}, None
    for line in open(log, errors="replace"):
        m = re.search(r"(?:Compiling entry function|Function properties for) '?(_Z\w+)'?", line)
        if m:
            current = m.group(1)
            usage.setdefault(current, {})
            continue
        if current is None:
            continue
        m = re.search(r"(\d+) bytes stack frame, (\d+) bytes spill stores, (\d+) bytes spill loads", line)
        if m:
            usage[current].update(stack=int(m.group(1)), spill_stores=int(m.group(2)), spill_loads=int(m.group(3)))
        m = re.search(r"Used (\d+) registers", line)
        if m:
            usage[current]["registers"] = int(m.group(1))
    return usage


def sass_bytes(cubin_dir):
    sizes = {}
    for cubin in glob.glob(f"{cubin_dir}/**/*.cubin", recursive=True):
        out = subprocess.run(["readelf", "-S", "-W", cubin], capture_output=True, text=True).stdout
        for m in re.finditer(r"\.text\.(_Z\w+)\s+PROGBITS\s+[0-9a-f]+\s+[0-9a-f]+\s+([0-9a-f]+)", out):
            sizes[m.group(1)] = sizes.get(m.group(1), 0) + int(m.group(2), 16)
    return sizes


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    families = family_names(argv[argv.index("--families") + 1] if "--families" in argv else "kernels/families.hpp")
    usage, sizes = ptxas_usage(argv[1]), sass_bytes(argv[2])
    names = demangle(sorted(set(usage) | set(sizes)))
    rows = {}
    for mangled, plain in names.items():
        m = ADVANCE.search(plain)
        if not m:
            continue
        real, method, watch, index = m.groups()
        u = usage.get(mangled, {})
        key = (int(index), real != "double", method, watch or "")
        rows[key] = (families[int(index)], real, method.lower(), WATCH[watch], u.get("registers", "?"),
                     u.get("stack", "?"), f"{u.get('spill_stores', '?')}+{u.get('spill_loads', '?')}",
                     sizes.get(mangled, "?"))
    if not rows:
        sys.exit("kernel-resources: no advance kernel in the log (compiled without --resource-usage?)")
    print("| family | precision | method | observers | registers | stack | spills (st+ld) | SASS bytes |")
    print("|---|---|---|---|---|---|---|---|")
    for key in sorted(rows):
        print("| " + " | ".join(str(x) for x in rows[key]) + " |")


if __name__ == "__main__":
    main(sys.argv)
