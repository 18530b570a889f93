#!/usr/bin/env bash
# A write that fails on one rank fails on all of them alike (ctest, MPI builds):
#   write_error.sh MPIEXEC NP CHAINSIM SCENE OUTDIR
# The staging file PATH.partial is a directory, so rank 0 cannot create it: every rank must exit
# 1 (not MPI_Abort, not a hang) with one line naming the problem, and nothing is left at PATH.
set -euo pipefail
mpiexec=$1 np=$2 chainsim=$3 scene=$4 out=$5
rm -rf "$out" && mkdir -p "$out/ranks.h5.partial"
export OMP_NUM_THREADS=1 OMP_PROC_BIND=false
rc=0
timeout 120 "$mpiexec" --oversubscribe --allow-run-as-root -np "$np" "$chainsim" run "$scene" -o "$out/ranks.h5" -q \
  2> "$out/err.log" || rc=$?
fail() { cat "$out/err.log"; echo "write_error: $1" >&2; exit 1; }
[ "$rc" = 1 ] || fail "exit status $rc, expected 1"
[ "$(grep -c "^chainsim: error" "$out/err.log")" = 1 ] || fail "expected one error line (rank 0's)"
grep -q "MPI_ABORT\|MPI_Abort" "$out/err.log" && fail "the job was aborted, not ended alike on every rank"
grep -q "^chainsim: error: .*ranks.h5.partial: cannot create file: Is a directory$" "$out/err.log" || fail "unexpected message"
[ ! -e "$out/ranks.h5" ] || fail "a file was left at the output path"
[ -d "$out/ranks.h5.partial" ] || fail "the directory in the way was removed"
echo "write_error: -np $np: every rank failed alike: $(grep "^chainsim: error" "$out/err.log")"
