#!/usr/bin/env bash
# One short visit (under 10 minutes) to a machine with a GPU and no network:
# the GPU benchmarks and the compare checks, with binaries built beforehand.
#
# Here (with network):   scripts/gpu-visit.sh build [BASE]  # release binaries into gpu-visit/
# There:                 bash gpu-visit/run.sh OUT_DIR       # writes OUT_DIR/*.txt, *.json
#
# BASE (a git revision, e.g. ae96047, the last commit before voxel positions) also
# builds that revision's binary as gpu-visit/dem-validate-base: the benches then run
# both binaries one after the other on the same device, so the cost of a change is a
# ratio measured in one visit (docs/BENCHMARKS.md, "The GPU backend").
#
# The GPU machine needs a Vulkan driver (NVIDIA's ships nvidia_icd.json and
# libGLX_nvidia.so.0); if only the Vulkan loader is missing, the build step
# copies Debian's libvulkan.so.1 next to the binaries (LD_LIBRARY_PATH).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${1:-}" = build ]; then
  cargo build --release -p dem-validate
  rm -rf gpu-visit && mkdir -p gpu-visit/lib
  cp target/release/dem-validate gpu-visit/
  # Without debug info: the device tool carries at most 64 MiB.
  strip gpu-visit/dem-validate || true
  cp -r data gpu-visit/
  lib=$(ldconfig -p | awk '/libvulkan.so.1 /{p=$NF} END{print p}')
  [ -n "$lib" ] && cp "$lib" gpu-visit/lib/ || echo "no libvulkan.so.1 here (apt-get install libvulkan1)" >&2
  if [ -n "${2:-}" ]; then
    base=$(mktemp -d)
    git worktree add --detach "$base/tree" "$2"
    (cd "$base/tree" && CARGO_TARGET_DIR="$base/target" cargo build --release -p dem-validate)
    cp "$base/target/release/dem-validate" gpu-visit/dem-validate-base
    strip gpu-visit/dem-validate-base || true
    git worktree remove --force "$base/tree"
    rm -rf "$base"
  fi
  cp scripts/gpu-visit.sh gpu-visit/run.sh
  echo "built gpu-visit/ ($(du -sh gpu-visit | cut -f1)); carry it and run: bash gpu-visit/run.sh OUT"
  exit 0
fi
here=$(cd "$(dirname "$0")" && pwd)
out=${1:-${OUT:-gpu-visit-out}}
mkdir -p "$out"
export LD_LIBRARY_PATH="$here/lib:${LD_LIBRARY_PATH:-}"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$(mktemp -d)}
bin="$here/dem-validate"
data="$here/data"
{ nvidia-smi || true; ls /usr/share/vulkan/icd.d /etc/vulkan/icd.d 2>&1 || true; } > "$out/machine.txt" 2>&1
step() { # name, seconds, command...
  local name=$1 limit=$2; shift 2
  echo "== $name" | tee -a "$out/log.txt"
  timeout "$limit" "$@" > "$out/$name.txt" 2>&1 || echo "   $name: exit $?" | tee -a "$out/log.txt"
  grep -E "particle_steps_per_s|all checks|failed|error" "$out/$name.txt" | head -3 | tee -a "$out/log.txt" || true
}
# Benchmarks: settled beds timed on the device (the time limits of all steps add up to under 5 minutes).
# With a baseline binary, each bench runs on it too, right after, on the same device.
binaries="$bin"
[ -x "$here/dem-validate-base" ] && binaries="$bin $here/dem-validate-base"
for n in 20000 200000 1000000; do
  for b in $binaries; do
    step "bench-spheres-$n$([ "$b" = "$bin" ] || echo -base)" 30 "$b" bench --backend gpu --n $n --steps 500 --settle 0.05
  done
done
for n in 20000 200000; do
  for b in $binaries; do
    step "bench-dodecahedra-$n$([ "$b" = "$bin" ] || echo -base)" 30 "$b" bench --backend gpu --shape dodecahedra --n $n --steps 200 --settle 0.02
  done
done
# Compare: the full bead hopper to 1.2 s (forces and discharge), and 200 dodecahedra
# through the gate (the f64 reference of 2000 would take the whole visit).
step compare-spheres 45 "$bin" compare "$data/scenes/hopper-60-spheres.ron" --quick --until 1.2 --out "$out/compare-spheres"
# The full main job, GPU against f64 at five packings each (issue 15's done criterion;
# the default of 13 packings takes longer than a visit has).
step compare-main-job 240 "$bin" compare "$data/scenes/hopper-60-spheres.ron" --seeds 5 --out "$out/compare-main-job"
step compare-dodecahedra 50 "$bin" compare "$data/scenes/hopper-60-dodecahedra.ron" --quick --particles 200 --until 1.1 --out "$out/compare-dodecahedra"
# Every scene starts and steps on the GPU (0.02 s each; at most 4 s each).
for scene in "$data"/scenes/*.ron; do
  name=$(basename "$scene" .ron)
  step "run-$name" 4 "$bin" run "$scene" --backend gpu --until 0.02 --quiet --out "$out/run-$name"
done
echo "done: $out"
