#!/usr/bin/env bash
# The instruction-count regression gate (docs/BENCHMARKS.md, "Instruction-count gate"):
# each fixed workload of the hot paths (a sphere step, a polyhedron step, a neighbour
# rebuild: dem_cpu::workloads) runs under valgrind's callgrind, only its step loop
# counted, and its count is compared with data/perf/instructions.csv. Exits 1 when a
# count grows by more than 3 %; a shrink by as much prints a notice to lower the
# baseline. Instruction counts, unlike seconds, do not move with the load of a
# shared machine.
#
# Usage:
#   scripts/instruction-gate.sh                    compare with the baseline
#   scripts/instruction-gate.sh --update "why"     rewrite the baseline (commit it, saying why)
#   scripts/instruction-gate.sh --repeat 2         run each case twice, check the counts agree
#   scripts/instruction-gate.sh --self-test        check that the gate fails on a growth (no valgrind)
# Other arguments go to `dem-validate gate` (--case NAME, --out DIR, --baseline CSV).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p dem-validate
BIN=target/release/dem-validate

if [ "${1:-}" = "--self-test" ]; then
  # A measurement 4 % above a baseline must fail (exit 1), 2 % above must pass.
  WORK="$(mktemp -d)"
  trap 'rm -rf "$WORK"' EXIT
  fixture() { # instructions of every case
    echo "case,instructions,checksum,commit,date,reason"
    for c in sphere-step polyhedron-step neighbour-rebuild; do
      echo "$c,$1,0,self-test,2026-01-01,fixture"
    done
  }
  fixture 1000000 > "$WORK/baseline.csv"
  fixture 1040000 > "$WORK/grew.csv"
  fixture 1020000 > "$WORK/within.csv"
  set +e
  "$BIN" gate --baseline "$WORK/baseline.csv" --measured "$WORK/grew.csv" > "$WORK/grew.txt" 2>&1
  grew=$?
  "$BIN" gate --baseline "$WORK/baseline.csv" --measured "$WORK/within.csv" > "$WORK/within.txt" 2>&1
  within=$?
  set -e
  if [ "$grew" = 1 ] && [ "$within" = 0 ]; then
    echo "instruction-gate self-test: ok (4 % growth fails with exit 1, 2 % passes)"
  else
    echo "instruction-gate self-test FAILED: 4 % growth gave exit $grew (want 1), 2 % gave $within (want 0)" >&2
    cat "$WORK/grew.txt" "$WORK/within.txt" >&2
    exit 1
  fi
  exit 0
fi

if ! command -v valgrind >/dev/null 2>&1; then
  echo "valgrind is not installed: apt-get install -y valgrind" >&2
  exit 2
fi
exec "$BIN" gate "$@"
