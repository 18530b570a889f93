#!/usr/bin/env bash
# Checkpoint and --resume under MPI (ctest, MPI builds):
#   resume.sh MPIEXEC NP CHAINSIM H5DIFF SCENE OUTDIR
# Runs the scene on NP ranks, sends SIGTERM to mpirun once the first periodic checkpoint exists
# (so every rank has its handlers; no checkpoint within a minute fails), resumes on NP ranks, and compares with the uninterrupted
# single-process run: only the root attribute wall_seconds may differ. A resume on NP + 1 ranks
# is refused (exit 2, one line).
set -euo pipefail
mpiexec=$1 np=$2 chainsim=$3 h5diff=$4 scene=$5 out=$6
rm -rf "$out" && mkdir -p "$out"
export OMP_NUM_THREADS=1 OMP_PROC_BIND=false
mpi=("$mpiexec" --oversubscribe --allow-run-as-root)
"${mpi[@]}" -np 1 "$chainsim" run "$scene" -o "$out/one.h5" -q
"${mpi[@]}" -np "$np" "$chainsim" run "$scene" -o "$out/ranks.h5" -q 2> "$out/first.log" &
pid=$!
for _ in $(seq 600); do [ -f "$out/ranks.h5.partial" ] && break; sleep 0.1; done
[ -f "$out/ranks.h5.partial" ] || { kill -TERM "$pid"; cat "$out/first.log"; echo "resume: no periodic checkpoint" >&2; exit 1; }
kill -TERM "$pid"
wait "$pid" || true
"$chainsim" info "$out/ranks.h5" > "$out/interrupted.txt" || { cat "$out/first.log"; echo "resume: no file after SIGTERM" >&2; exit 1; }
grep -q INCOMPLETE "$out/interrupted.txt" || { cat "$out/interrupted.txt"; echo "resume: the run was not interrupted" >&2; exit 1; }
rc=0
"${mpi[@]}" -np "$((np + 1))" "$chainsim" run "$scene" -o "$out/ranks.h5" --resume -q 2> "$out/wrong.log" || rc=$?
grep -q "written by $np MPI ranks" "$out/wrong.log" && [ "$rc" != 0 ] ||
  { cat "$out/wrong.log"; echo "resume: -np $((np + 1)) was not refused" >&2; exit 1; }
"${mpi[@]}" -np "$np" "$chainsim" run "$scene" -o "$out/ranks.h5" --resume -q
"$h5diff" "$out/one.h5" "$out/ranks.h5" > "$out/diff-all.txt" 2>&1 || true
if [ "$(grep -c "differences found" "$out/diff-all.txt")" != 1 ] || ! grep -q "wall_seconds of </>" "$out/diff-all.txt"; then
  head -40 "$out/diff-all.txt"
  echo "resume: interrupted + resumed on $np ranks differs from the single-process run" >&2
  exit 1
fi
echo "resume: -np $np interrupted at $(grep -o 'wall time [0-9.]* s' "$out/interrupted.txt"), resumed, bitwise the single-process run"
