#!/usr/bin/env bash
# Compares two alfd binaries by the instructions they execute (valgrind's
# callgrind) on the same small workloads, one thread each. Instruction counts
# do not depend on what else the machine is doing, so the ratio is
# meaningful on a busy machine where seconds are not:
#
#   scripts/instr_compare.sh OLD_BIN NEW_BIN
#
# Prints one line per workload: old and new instruction counts, new/old.
set -euo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
cd "$(dirname "$0")/.."
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
tiny_nav=(--set world.size=64 --set evaluation.validation_pairs=6 --set evaluation.validation_starts=2
  --set repetitions=1 --set learner.iterations=4 --set threads=1)
workloads=(
  "quickstart|configs/quickstart.toml|${tiny_nav[*]}"
  "qbb-fig5|configs/qbb_fig5.toml|--set threads=1"
  "fig6-small|configs/paper/fig6_training_sets.toml|--scale small --set threads=1"
  "skill-write|configs/skill_write_412.toml|--set threads=1"
)
count() { # bin name config args...
  local bin=$1 name=$2 cfg=$3; shift 3
  valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" run "$cfg" --out "$tmp/$name-$RANDOM" -q "$@" 2>&1 \
    | sed -n 's/.*Collected : \([0-9]*\).*/\1/p' | tail -n 1
}
printf '%-12s %16s %16s %8s\n' workload old new new/old
for w in "${workloads[@]}"; do
  IFS='|' read -r name cfg args <<<"$w"
  # shellcheck disable=SC2086 # args are words on purpose
  a=$(count "$old" "$name" "$cfg" $args)
  # shellcheck disable=SC2086
  b=$(count "$new" "$name" "$cfg" $args)
  printf '%-12s %16s %16s %8s\n' "$name" "$a" "$b" "$(python3 -c "print(f'{$b/$a:.4f}')")"
done
