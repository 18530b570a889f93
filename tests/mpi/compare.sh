#!/usr/bin/env bash
# An MPI run of a scene against the single-process run of the same scene (ctest, MPI builds):
#   compare.sh MPIEXEC NP CHAINSIM H5DIFF SCENE OUTDIR
# Every dataset (members, peaks, pulse, energy, front, snapshots, status) must be bitwise the
# same (h5diff without tolerance; of the whole file only the root attribute wall_seconds may
# differ), the file complete, and the load-balance report printed.
set -euo pipefail
mpiexec=$1 np=$2 chainsim=$3 h5diff=$4 scene=$5 out=$6
rm -rf "$out" && mkdir -p "$out"
export OMP_NUM_THREADS=1 OMP_PROC_BIND=false
mpi=("$mpiexec" --oversubscribe --allow-run-as-root)
"${mpi[@]}" -np 1 "$chainsim" run "$scene" -o "$out/one.h5" -q
"${mpi[@]}" -np "$np" "$chainsim" run "$scene" -o "$out/ranks.h5" 2> "$out/ranks.log" ||
  { cat "$out/ranks.log"; echo "compare: mpirun -np $np failed" >&2; exit 1; }
grep -q "^load balance, $np ranks" "$out/ranks.log" || { cat "$out/ranks.log"; echo "compare: no load-balance report" >&2; exit 1; }
for group in members peaks pulse energy front snapshots status; do
  in_one=$("$h5diff" -q "$out/one.h5" "$out/one.h5" "/$group" "/$group" >/dev/null 2>&1 && echo y || echo n)
  [ "$in_one" = y ] || continue  # an observer the scene does not ask for
  if ! "$h5diff" "$out/one.h5" "$out/ranks.h5" "/$group" "/$group" > "$out/diff-$group.txt" 2>&1; then
    head -40 "$out/diff-$group.txt"
    echo "compare: /$group differs between -np 1 and -np $np" >&2
    exit 1
  fi
done
# The whole file: only the root attribute wall_seconds may differ.
"$h5diff" "$out/one.h5" "$out/ranks.h5" > "$out/diff-all.txt" 2>&1 || true
if [ "$(grep -c "differences found" "$out/diff-all.txt")" != 1 ] || ! grep -q "wall_seconds of </>" "$out/diff-all.txt"; then
  head -40 "$out/diff-all.txt"
  echo "compare: the files differ beyond wall_seconds" >&2
  exit 1
fi
"$chainsim" info "$out/ranks.h5" > "$out/info.txt"
grep -qi "incomplete" "$out/info.txt" && { cat "$out/info.txt"; echo "compare: file incomplete" >&2; exit 1; }
echo "compare: -np $np bitwise the same as -np 1 ($(grep -c . "$out/ranks.log") lines of log)"
tail -n "$((np + 3))" "$out/ranks.log"
