#!/usr/bin/env bash
# Cost per particle-step against N: copies of the settled 20,000-sphere bench bed
# side by side (`bench --tile K`: 8e4, 9.8e5 and 9.7e6 spheres), both force passes,
# on all cores. The copies' inner walls are gone, so each bed starts compacting
# where its copies meet (the walls' friction carried part of the weight): every
# size is timed over the same few steps after the same warm-up, so their contact
# density is alike. Settled beds are kept in ${BEDS:-/tmp/dem-beds}.
# Usage: scripts/bench-scaling.sh [STEPS] [K...]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
beds=${BEDS:-/tmp/dem-beds}
steps=${1:-20}
shift || true
tiles=${*:-2 7 22}
mkdir -p "$beds"
(cd "$root" && cargo build --release -q -p dem-validate)
ours="$root/target/release/dem-validate"
printf "%-10s %-11s %-14s %-9s %-12s %-10s %s\n" N pass p-steps/s contacts state_B/p peak_MiB wall_s
for k in $tiles; do
  for pass in --pairs-once --gather; do
    "$ours" bench --n 20000 --tile "$k" --warmup 10 --steps "$steps" --bed-cache "$beds" $pass 2>/dev/null \
      | awk -v pass="${pass#--}" '
          /^n /{n=$2} /^particle_steps_per_s/{r=$2} /^contacts_per_particle/{c=$2}
          /^state_bytes_per_particle/{b=$2} /^wall_s/{w=$2}
          /^peak_rss_bytes_per_particle/{gsub(/\(peak /,""); m=$3}
          END {printf "%-10s %-11s %-14s %-9s %-12s %-10s %s\n", n, pass, r, c, b, m, w}'
  done
done
echo "load average: $(cut -d' ' -f1-3 /proc/loadavg)"
