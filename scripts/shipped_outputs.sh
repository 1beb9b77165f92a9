#!/usr/bin/env bash
# Runs every shipped config with the given alfd binary into OUT/<config path>/,
# at `--scale small` where the config has one and at a tiny size otherwise,
# so that two builds can be compared file by file:
#
#   scripts/shipped_outputs.sh old/alfd /tmp/before
#   scripts/shipped_outputs.sh target/release/alfd /tmp/after
#   diff -r /tmp/before /tmp/after && echo byte-identical
#
# A refactor that means to change nothing must leave `diff -r` silent.
set -euo pipefail
bin=$(realpath "$1")
out=$(realpath -m "$2")
cd "$(dirname "$0")/.."
mkdir -p "$out"
status=0
for cfg in $(find configs -name '*.toml' | sort); do
  dest="$out/${cfg%.toml}"
  if grep -q "\"runs/" "$cfg"; then
    echo "skip $cfg (starts from another run's training sets)"
    continue
  fi
  if grep -qE 'kind = "(file-exchange|web-teacher)"' "$cfg"; then
    echo "skip $cfg (waits for a teacher: answer files or the teaching page)"
    continue
  fi
  rm -rf "$dest"
  args=(run "$cfg" --out "$dest" -q)
  if grep -q '^\[scales\.small\]' "$cfg"; then
    args+=(--scale small)
  elif grep -q 'synthetic-terrain' "$cfg"; then
    args+=(--set world.size=64 --set evaluation.validation_pairs=6 --set repetitions=1 --set learner.iterations=4)
    if grep -q 'validation_starts' "$cfg"; then args+=(--set evaluation.validation_starts=2); fi
  fi
  start=$(date +%s)
  if "$bin" "${args[@]}" >"$out/${cfg//\//_}.log" 2>&1; then
    echo "ok   $cfg ($(( $(date +%s) - start )) s)"
  else
    echo "FAIL $cfg: $(tail -n 3 "$out/${cfg//\//_}.log")"
    status=1
  fi
done
exit $status
