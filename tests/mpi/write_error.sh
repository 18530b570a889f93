#!/usr/bin/env bash
# Write failures under MPI end every rank, never hang (ctest, MPI builds):
#   write_error.sh MPIEXEC NP CHAINSIM H5DIFF OUTDIR SCENE_DIR
# 1. PATH.partial is a directory: refused before any work, alike on every rank: exit 2, one line
#    (rank 0's), no MPI_Abort, the directory untouched.
# 2. A symbolic link at PATH.tmp: refused alike, nothing written through it. A bad scene: one line
#    (rank 0's), exit 2.
# 3. A full disk at the final write (a tmpfs with room for two checkpoints, not for a checkpoint
#    and the file; root only, else skipped): the job ends within the timeout (420e20c hung every
#    rank in mismatched collectives inside H5Fclose), PATH is absent, PATH.tmp removed, and the
#    last checkpoint is kept: --resume elsewhere completes it, bitwise the uninterrupted run.
set -euo pipefail
mpiexec=$1 np=$2 chainsim=$3 h5diff=$4 out=$5 scenes=$6
rm -rf "$out" && mkdir -p "$out/ranks.h5.partial"
# KOKKOS_DISABLE_WARNINGS: Kokkos 4 warns of oversubscription (3 ranks on 2 cores) on every rank, and
# those lines land in the middle of rank 0's one error line.
export OMP_NUM_THREADS=1 OMP_PROC_BIND=false KOKKOS_DISABLE_WARNINGS=1
mpi=("$mpiexec" --oversubscribe --allow-run-as-root)
fail() { cat "$out/err.log" 2>/dev/null; echo "write_error: $1" >&2; exit 1; }

rc=0
timeout 120 "${mpi[@]}" -np "$np" "$chainsim" run "$scenes/two.toml" -o "$out/ranks.h5" -q 2> "$out/err.log" || rc=$?
[ "$rc" = 2 ] || fail "exit status $rc, expected 2"
[ "$(grep -c "^chainsim: error" "$out/err.log")" = 1 ] || fail "expected one error line (rank 0's)"
grep -q "MPI_ABORT\|MPI_Abort" "$out/err.log" && fail "the job was aborted, not ended alike on every rank"
grep -q "^chainsim: error: .*ranks.h5.partial is a directory$" "$out/err.log" || fail "unexpected message"
[ ! -e "$out/ranks.h5" ] || fail "a file was left at the output path"
[ -d "$out/ranks.h5.partial" ] || fail "the directory in the way was removed"
echo "write_error: -np $np: refused alike on every rank: $(grep "^chainsim: error" "$out/err.log")"

# A symbolic link at the staging name: refused alike on every rank, the victim untouched.
echo "precious" > "$out/victim" && ln -s "$out/victim" "$out/linked.h5.tmp"
rc=0
timeout 120 "${mpi[@]}" -np "$np" "$chainsim" run "$scenes/two.toml" -o "$out/linked.h5" -q 2> "$out/err.log" || rc=$?
[ "$rc" = 2 ] || fail "link at PATH.tmp: exit status $rc, expected 2"
grep -q "^chainsim: error: .*linked.h5.tmp is a symbolic link" "$out/err.log" || fail "link at PATH.tmp: unexpected message"
[ "$(cat "$out/victim")" = precious ] && [ -L "$out/linked.h5.tmp" ] || fail "link at PATH.tmp: written through"

# Bad input is found alike on every rank: said once, by rank 0 (420e20c said it once per rank).
rc=0
timeout 120 "${mpi[@]}" -np "$np" "$chainsim" run "$scenes/two.toml" --set chain.p=-1 -o "$out/bad.h5" 2> "$out/err.log" || rc=$?
[ "$rc" = 2 ] || fail "bad scene: exit status $rc, expected 2"
[ "$(grep -c "^chainsim: error" "$out/err.log")" = 1 ] || fail "bad scene: expected one error line"

"${mpi[@]}" -np "$np" "$chainsim" run "$scenes/full_disk.toml" -o "$out/ref.h5" -q 2> /dev/null
size=$(stat -c %s "$out/ref.h5")
mkdir -p "$out/disk"
if ! mount -t tmpfs -o "size=$size" tmpfs "$out/disk" 2> /dev/null; then
  echo "write_error: cannot mount a tmpfs here (not root?): full-disk case skipped"
  exit 0
fi
trap 'umount -l "$out/disk"' EXIT
rc=0
timeout 120 "${mpi[@]}" -np "$np" "$chainsim" run "$scenes/full_disk.toml" -o "$out/disk/full.h5" -q 2> "$out/err.log" || rc=$?
[ "$rc" != 124 ] || fail "the job hung at the full disk (killed by timeout)"
[ "$rc" != 0 ] || fail "exit status 0 on a full disk"
grep -q "^chainsim: error.*full.h5.tmp" "$out/err.log" || fail "no error line naming the file"
[ ! -e "$out/disk/full.h5" ] || fail "a file was left at the output path"
[ ! -e "$out/disk/full.h5.tmp" ] || fail "the staging file was left"
[ -f "$out/disk/full.h5.partial" ] || fail "the last checkpoint was lost"
cp "$out/disk/full.h5.partial" "$out/moved.h5.partial"
"${mpi[@]}" -np "$np" "$chainsim" run "$scenes/full_disk.toml" -o "$out/moved.h5" -q --resume 2> /dev/null ||
  fail "--resume from the kept checkpoint failed"
"$h5diff" "$out/ref.h5" "$out/moved.h5" > "$out/diff.txt" 2>&1 || true
if [ "$(grep -c "differences found" "$out/diff.txt")" != 1 ] || ! grep -q "wall_seconds of </>" "$out/diff.txt"; then
  head -20 "$out/diff.txt"
  fail "the resumed run differs from the uninterrupted one"
fi
echo "write_error: -np $np: full disk at the final write: exit $rc, checkpoint kept, resumed bitwise"
