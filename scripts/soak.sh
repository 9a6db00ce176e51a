#!/usr/bin/env bash
# Soak: the main job (the embedded default hopper) RUNS times in a row, each a fresh
# process: every run must give the same bits (discharge curve, events, summary physics)
# and the same peak memory; then a bed of about a million spheres (the settled
# 20,000-sphere bench bed tiled 7 x 7) stepped STEPS steps with its resident memory
# sampled every few seconds: once the bed is built it may grow only with its
# neighbour lists (the tiled copies compact where they meet, so the contacts and the
# lists grow; the bench prints the state's bytes before and after the steps).
# SKIN=0.02 makes the bed rebuild its lists often (the allocator then shows whether it plateaus).
# Usage: scripts/soak.sh [RUNS] [STEPS] [main|bed|both]   (docs/RELIABILITY.md has the figures)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
runs=${1:-10}
steps=${2:-1000}
part=${3:-both}   # main, bed or both
work=${WORK:-/tmp/dem-soak}
beds=${BEDS:-/tmp/dem-beds}
mkdir -p "$work" "$beds"
(cd "$root" && cargo build --release -q -p dem-validate)
# A copy: a build during the soak must not change the binary under it.
cp "$root/target/release/dem-validate" "$work/dem-validate"
ours="$work/dem-validate"

if [ "$part" != bed ]; then
echo "== the main job, $runs runs"
first=""
for i in $(seq 1 "$runs"); do
  out="$work/main-$i"
  rm -rf "$out"
  /usr/bin/time -f "%M %e" -o "$work/time-$i" "$ours" run --quiet --out "$out" >/dev/null 2>"$work/run-$i.log"
  physics=$(python3 - "$out/summary.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
for k in ["wall_time_s", "particle_steps_per_s", "stage_seconds", "stage_shares"]:
    s.pop(k, None)
print(json.dumps(s, sort_keys=True))
PY
)
  hash=$( (cat "$out/discharge.csv" "$out/discharge_events.csv"; echo "$physics") | sha256sum | cut -c1-16)
  read -r rss_kb wall < "$work/time-$i"
  printf "run %2d  bits %s  peak RSS %6.1f MiB  wall %6.1f s\n" "$i" "$hash" "$(echo "$rss_kb/1024" | bc -l)" "$wall"
  if [ -z "$first" ]; then first=$hash; elif [ "$hash" != "$first" ]; then echo "FAIL: run $i differs"; exit 1; fi
done
echo "all $runs runs gave the same bits"
fi
[ "$part" = main ] && exit 0

echo "== about a million spheres, $steps steps, resident memory every 5 s"
"$ours" bench --n 20000 --tile 7 --warmup 10 --steps "$steps" --skin "${SKIN:-0.1}" --bed-cache "$beds" > "$work/bed.txt" 2>&1 &
pid=$!
t0=$(date +%s)
while kill -0 "$pid" 2>/dev/null; do
  rss=$(awk '/VmRSS/{print $2}' "/proc/$pid/status" 2>/dev/null || true)
  [ -n "$rss" ] && printf "t %4d s  RSS %7.1f MiB\n" "$(( $(date +%s) - t0 ))" "$(echo "$rss/1024" | bc -l)"
  sleep 5
done
wait "$pid"
grep -E "^(n|steps|particle_steps_per_s|contacts|list_builds|state_bytes|peak_rss|wall_s)" "$work/bed.txt" || cat "$work/bed.txt"
