#!/usr/bin/env bash
# Side by side, in one run on one machine: LIGGGHTS 3.8 (Debian package) and
# dem-validate bench on settled beds of 2,000, 20,000 and about 100,000 spheres, one core each.
# LIGGGHTS runs its own anchor scripts from docs/reference/anchors/liggghts (its bed:
# d = 10 mm, laterally periodic, hooke with tangential history); ours runs the lab
# bead bed of dem_core::bed (d = 8 mm, walls, stick-slip). Both are about 18
# diameters deep with about 5 contacts per particle. The large beds are tiles of
# a settled bed relaxed 3,000 steps: LIGGGHTS' 10 x 5 copies of its 2,000 bed
# (100,000), ours 7 x 7 copies of our 2,000 bed (98,000, `bench --tile 7 --warmup 3000`).
# Our settled beds are kept in $work/beds (`bench --bed-cache`). Prints particle-steps per
# second and the ratios, for the gather (--gather) and for pair-once (--pairs-once, the default up to a million spheres). Usage: scripts/bench-vs-liggghts.sh [STEPS_2000] [STEPS_20000] [STEPS_100000]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
anchor="$root/docs/reference/anchors/liggghts"
work=${LIGGGHTS_WORK:-/tmp/liggghts}
steps_small=${1:-5000}
steps_large=${2:-1000}
steps_huge=${3:-200}
command -v liggghts >/dev/null || { echo "needs LIGGGHTS: apt-get install -y liggghts" >&2; exit 1; }
if [ ! -f "$work/bed20000_relaxed.restart" ]; then
  echo "preparing the LIGGGHTS beds in $work (about a minute)..." >&2
  rm -rf "$work"; cp -r "$anchor" "$work"; chmod -R u+w "$work"; mkdir -p "$work/logs"
  (cd "$work" && liggghts -in bed_prep.in -var nsettle 70000 >/dev/null && liggghts -in bed_export.in -log none >/dev/null \
    && python3 tile_bed.py 1 1 bed2000.data && python3 tile_bed.py 5 2 bed20000.data \
    && liggghts -in bed_relax.in -var N 2000 >/dev/null && liggghts -in bed_relax.in -var N 20000 >/dev/null)
fi
if [ ! -f "$work/bed100000_relaxed.restart" ]; then
  echo "preparing LIGGGHTS' 100,000 bed (a few minutes)..." >&2
  (cd "$work" && python3 tile_bed.py 10 5 bed100000.data && liggghts -in bed_relax.in -var N 100000 >/dev/null)
fi
mkdir -p "$work/beds"
(cd "$root" && cargo build --release -q -p dem-validate)
ours="$root/target/release/dem-validate"
loop_rate() { # N STEPS -> particle-steps per second from LIGGGHTS' Loop time
  (cd "$work" && liggghts -in bench.in -var N "$1" -var steps "$2" -log none) \
    | awk -v n="$1" -v s="$2" '/^Loop time/ {printf "%.4e", n*s/$4}'
}
ours_rate() { # N STEPS FLAGS... -> particle-steps per second of dem-validate bench, one thread
  local n=$1 steps=$2; shift 2
  local bed=(--n "$n")
  [ "$n" = 100000 ] && bed=(--n 2000 --tile 7 --warmup 3000)
  "$ours" bench "${bed[@]}" --steps "$steps" --threads 1 --bed-cache "$work/beds" "$@" 2>/dev/null \
    | awk '/^particle_steps_per_s/ {print $2}'
}
printf "%-8s %-8s %-12s %-14s %-6s %-16s %s\n" N steps LIGGGHTS "dem-cpu gather" ratio "dem-cpu pairs-once" ratio
for pair in "2000 $steps_small" "20000 $steps_large" "100000 $steps_huge"; do
  set -- $pair
  l=$(loop_rate "$1" "$2")
  g=$(ours_rate "$1" "$2" --gather)
  p=$(ours_rate "$1" "$2" --pairs-once)
  printf "%-8s %-8s %-12s %-14s %-6.2f %-16s %.2f\n" "$1" "$2" "$l" "$g" "$(python3 -c "print($g/$l)")" "$p" "$(python3 -c "print($p/$l)")"
done
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
