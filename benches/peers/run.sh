#!/usr/bin/env bash
# Builds the C peers of the criterion benches with gcc in three configurations, runs them and
# prints a table of median ns per step. Needs only bash and gcc. Works from any directory:
#
#   bash benches/peers/run.sh
#
# Environment: CC (default gcc); PEERS_OUT, the build directory (default target/peers of the
# repository); PEER_SAMPLES, PEER_SAMPLE_MS, PEER_WARMUP_MS (see peers.h).
set -euo pipefail
cd "$(dirname "$0")"
here=$(pwd)
CC=${CC:-gcc}
OUT=${PEERS_OUT:-$here/../../target/peers}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)

# the three builds: the default x86-64 target (SSE2, what a default `cargo build --release`
# targets), this CPU without FMA contraction (the FP semantics of Rust, which never contracts
# a*b + c), and this CPU with GCC's default contraction in GNU C mode (FMA where it can).
# -std=gnu11 matters for the last one: in an ISO mode (-std=c11) GCC does not contract.
names=(x86_64 native_nofma native)
declare -A FLAGS=(
  [x86_64]="-O3"
  [native_nofma]="-O3 -march=native -ffp-contract=off"
  [native]="-O3 -march=native"
)
programs=(kernels closed_loop composed)

echo "== machine"
echo "date:  $(date -u +%FT%TZ)"
echo "nproc: $(nproc 2>/dev/null || echo '?')"
grep -m1 'model name' /proc/cpuinfo 2>/dev/null | sed 's/^model name[[:space:]]*: /cpu:   /' || true
echo "load:  $(cut -d" " -f1-3 /proc/loadavg 2>/dev/null || echo "?") (1, 5, 15 min)"
echo "cc:    $($CC --version | head -1)"
echo "out:   $OUT"

echo "== build"
for v in "${names[@]}"; do
  for p in "${programs[@]}"; do
    echo "$CC -std=gnu11 ${FLAGS[$v]} -Wall -Wextra -o $OUT/${p}_$v $p.c -lm"
    # shellcheck disable=SC2086
    if ! "$CC" -std=gnu11 ${FLAGS[$v]} -Wall -Wextra "-DPEER_FLAGS=\"${FLAGS[$v]}\"" \
        -o "$OUT/${p}_$v" "$p.c" -lm; then
      echo "build failed: $p ($v)" >&2
      exit 1
    fi
  done
done

echo "== results: the same arithmetic in every build?"
for p in "${programs[@]}"; do
  for v in "${names[@]}"; do
    "$OUT/${p}_$v" check | tail -n +2 > "$OUT/${p}_$v.check"
  done
  if cmp -s "$OUT/${p}_x86_64.check" "$OUT/${p}_native_nofma.check"; then
    echo "$p: -O3 and -O3 -march=native -ffp-contract=off give bit-identical results"
  else
    echo "$p: -O3 and -O3 -march=native -ffp-contract=off DIFFER (unexpected)"
  fi
  if cmp -s "$OUT/${p}_x86_64.check" "$OUT/${p}_native.check"; then
    echo "$p: -O3 -march=native gives the same results too (no contraction happened)"
  else
    echo "$p: -O3 -march=native (FMA) differs in the last bits, as expected"
  fi
done
echo "deterministic results (-O3):"
sed 's/^/  /' "$OUT/kernels_x86_64.check" "$OUT/closed_loop_x86_64.check" "$OUT/composed_x86_64.check"

echo "== timing (tab-separated: name, flags, median ns per step, details, checksum)"
declare -A MED
kernels=()
for v in "${names[@]}"; do
  for p in "${programs[@]}"; do
    if ! "$OUT/${p}_$v" > "$OUT/${p}_$v.txt"; then
      echo "run failed: $p ($v)" >&2
      exit 1
    fi
    while IFS=$'\t' read -r name flags median rest; do
      printf '%s\t%s\t%s\t%s\n' "$name" "$flags" "$median" "$rest"
      # "*" when the median is more than 10 % above the fastest sample: the machine was busy
      # (both are printed with three decimals, so compare them as integers of thousandths)
      min=${rest#min=}
      min=${min%% *}
      mark=""
      if (( 10#${median/./} * 100 > 10#${min/./} * 110 )); then mark="*"; fi
      MED["$name|$v"]=$median$mark
      if [ "$v" = "${names[0]}" ]; then kernels+=("$name"); fi
    done < "$OUT/${p}_$v.txt"
  done
done

echo "== median ns per step (per observer-step for the bank)"
printf '%-24s %12s %38s %20s\n' "kernel" "-O3" "-O3 -march=native -ffp-contract=off" "-O3 -march=native"
for k in "${kernels[@]}"; do
  printf '%-24s %12s %38s %20s\n' "$k" "${MED[$k|x86_64]:--}" "${MED[$k|native_nofma]:--}" "${MED[$k|native]:--}"
done
echo "(* median more than 10 % above the fastest sample: the machine was busy, run again)"
