#!/usr/bin/env bash
# What each optional piece of the model costs on the main job, and what trimming it
# saves: the lab hopper at beta = 60 deg (data/scenes/hopper-60-spheres.ron), run to
# t = UNTIL s (the gate opens at 0.6 s) on one thread, once per variant per round,
# the variants interleaved so that a change in the machine's load touches them alike.
# Prints particle-steps per second, contacts at the end, and each variant's cost per
# particle-step relative to the scene as written, round by round. docs/BENCHMARKS.md,
# "The model trimmed to the scene".
# Usage: scripts/trim-savings.sh [UNTIL=1.0] [ROUNDS=2]
set -euo pipefail
cd "$(dirname "$0")/.."
UNTIL="${1:-1.0}"
ROUNDS="${2:-2}"
cargo build --release -q -p dem-validate
BIN=target/release/dem-validate
WORK="${TMPDIR:-/tmp}/trim-savings"
rm -rf "$WORK"; mkdir -p "$WORK"
SCENE=data/scenes/hopper-60-spheres.ron
CS='tangential: CundallStrack(stiffness_ratio: 1.0, damping_ratio: 1.0)'
variant() { # name, then sed expressions
  local name="$1"; shift
  sed "$@" "$SCENE" > "$WORK/$name.ron"
}
variant as-written -e 's/name: "hopper-60-spheres"/name: "as-written"/'
variant rolling-off -e 's/rolling_resistance: true/rolling_resistance: false/'
variant history -e "s/tangential: StickSlip/$CS/"
# The same frictionless spheres through the torque-free path and through the full law
# (a friction of 1e-30 changes no force, but makes rotation matter).
variant frictionless -e 's/rolling_resistance: true/rolling_resistance: false/' \
  -e 's/friction: 0.30,/friction: 0.0,/g'
variant frictionless-full-law -e 's/rolling_resistance: true/rolling_resistance: false/' \
  -e 's/friction: 0.30,/friction: 1e-30,/g'
NAMES="as-written rolling-off history frictionless frictionless-full-law"
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); until $UNTIL s, $ROUNDS rounds"
for round in $(seq "$ROUNDS"); do
  for v in $NAMES; do
    "$BIN" run "$WORK/$v.ron" --until "$UNTIL" --threads 1 --quiet --out "$WORK/$v-$round" 2>/dev/null
  done
  python3 - "$WORK" "$round" $NAMES <<'PY'
import json, sys
work, rnd, names = sys.argv[1], sys.argv[2], sys.argv[3:]
rate = {}
for n in names:
    s = json.load(open(f"{work}/{n}-{rnd}/summary.json"))
    rate[n] = s["particle_steps_per_s"]
    print(f"round {rnd}  {n:24s} {rate[n]:.3e} particle-steps/s  "
          f"cost x{rate['as-written'] / rate[n]:.3f}  "
          f"wall {s['wall_time_s']:.1f} s, {s['discharged_count']} discharged")
print(f"round {rnd}  torque-free path saves {100 * (1 - rate['frictionless-full-law'] / rate['frictionless']):.1f} % "
      f"of the full law's time on the same frictionless spheres")
PY
done
