#!/usr/bin/env bash
# The side-by-side figure in one command: the criterion benches of the kernels the C peers
# mirror (motor, observers, composed), then the C peers (run.sh), then one table of medians
# per step with the library's and the hand-written loop's ratio to C at -O3. Works from any
# directory:
#
#   bash benches/peers/compare.sh
#
# Needs cargo, bash and gcc. Extra arguments go to `cargo bench` (e.g. --features fma, with
# RUSTFLAGS="-C target-cpu=native" in the environment; compare then with the native C column).
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)
target=${CARGO_TARGET_DIR:-$root/target}
crit="$target/criterion"

echo "== cargo bench (motor, observers, composed)"
cargo bench --bench motor --bench observers --bench composed "$@" >"$target/compare_cargo.txt" 2>&1 || {
  tail -20 "$target/compare_cargo.txt" >&2
  exit 1
}
echo "== C peers"
PEERS_OUT="$target/peers" bash benches/peers/run.sh >"$target/compare_peers.txt"

# criterion's median of a bench, per element (its throughput), in ns
median() {
  local dir="$crit/$1/new"
  [ -f "$dir/estimates.json" ] || { echo "-"; return; }
  local ns elems
  ns=$(tr -d '\n ' <"$dir/estimates.json" | sed -n 's/.*"median":{"confidence_interval":{[^}]*},"point_estimate":\([0-9.e+-]*\).*/\1/p')
  elems=$(tr -d '\n ' <"$dir/benchmark.json" | sed -n 's/.*"throughput":{"[A-Za-z]*":\([0-9]*\)}.*/\1/p')
  [ -n "$elems" ] || elems=1
  awk -v t="$ns" -v n="$elems" 'BEGIN { printf "%.3f", t / n }'
}
# the C median at -O3 of a kernel, in ns (a third argument picks another build: native)
cmedian() {
  local build=${3:-x86_64}
  awk -F'\t' -v k="$1" '$1 == k { print $3; exit }' "$target/peers/${2}_${build}.txt"
}
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (a == "-" || b == "" || b == 0) print "-"; else printf "%.2fx", a / b }'; }

echo "== median ns per step: the library and the same arithmetic by hand, against C -O3"
printf '%-28s %10s %10s %10s %10s %10s\n' kernel library by_hand "C -O3" "lib/C" "hand/C"
row() {
  local name=$1 lib hand c
  lib=$(median "$2")
  hand=$(median "$3")
  c=$(cmedian "$4" "$5")
  printf '%-28s %10s %10s %10s %10s %10s\n' "$name" "$lib" "$hand" "${c:--}" "$(ratio "$lib" "$c")" "$(ratio "$hand" "$c")"
}
row "Motor::step f64" motor_step_f64/library motor_step_f64/raw_scalar motor_step_f64 kernels
row "DisturbanceObserver f64" dob_seq_f64/library dob_seq_f64/raw_scalar dob_seq_f64 kernels
row "RollingTorqueObserver f64" rtob_seq_f64/library rtob_seq_f64/raw_scalar rtob_seq_f64 kernels
row "bank of 1024, per lane f64" dob_bank_1024_f64/library dob_bank_1024_f64/raw_scalar dob_bank_1024_f64 kernels
row "composed loop f64" composed_loop_10k/crate_types composed_loop_10k/raw_scalar composed_loop_f64 composed
row "composed loop, one check" composed_loop_10k/crate_types_one_check composed_loop_10k/raw_scalar composed_loop_f64 composed
# with --features fma (and RUSTFLAGS="-C target-cpu=native"): the observer step beside a bare
# chain of one fused multiply-add per step, the latency floor, and C's fused form (-march=native)
if [ -f "$crit/dob_seq_f64/fma_floor/new/estimates.json" ]; then
  echo "== fma: one observer step against one fused multiply-add's latency (the floor)"
  printf '%-28s %10s %10s %10s %10s %10s %10s\n' kernel library floor "C fused" "C floor" "lib/floor" "C/C floor"
  lib=$(median dob_seq_f64/library)
  floor=$(median dob_seq_f64/fma_floor)
  c=$(cmedian dob_seq_ay_f64 kernels native)
  cfloor=$(cmedian fma_floor_f64 kernels native)
  printf '%-28s %10s %10s %10s %10s %10s %10s\n' "DisturbanceObserver f64" "$lib" "$floor" "${c:--}" "${cfloor:--}" \
    "$(ratio "$lib" "$floor")" "$(ratio "$c" "$cfloor")"
fi
echo "(the C table with every build: $target/compare_peers.txt; cargo's output: $target/compare_cargo.txt)"
