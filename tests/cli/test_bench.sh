#!/bin/sh
# tests/cli/test_bench.sh -- the benchmark harness (bench/run.sh) runs end to
# end with the peers disabled, writes its report, and flapdyn's checksums on
# the harness's inputs equal the peers' on the same inputs.  The reference
# checksums were computed by the numpy/scipy peers (bench/w*.py), i.e. by a
# second method: numpy.linalg.eigvals (OpenBLAS dgeev) for W1, scipy
# solve_ivp DOP853 (stacked) for W2, scipy solve_continuous_are for W3, and a
# numpy Gauss-Legendre rule split at the kink of |dC_L/dalpha| for W5, W5f.
# No time is asserted (speed is measured by make bench, never in tests).
. tests/cli/setup.sh
REPORT=$TMP/report.md
run env PYTHON=/nonexistent OCTAVE=/nonexistent BUILD="$TMP/build" FLAPDYN_BIN="$FD" \
  sh bench/run.sh --quick --reps 1 --only W1,W2,W3,W5 --md "$REPORT"
check_status "bench/run.sh --quick" 0
check_out "peers skipped with a note" "numpy/scipy not found (skipped)"
check_out "report written" "bench: report written to"
[ -s "$REPORT" ] && ok || bad "report $REPORT missing"

# checksum of flapdyn's first row in section "## ID "
checksum() {
  awk -v id="## $1 " 'index($0, id) == 1 { on = 1; next } /^## / { on = 0 }
    on && /^\| flapdyn/ { n = split($0, f, "|"); print f[8]; exit }' "$REPORT" | tr -d ' '
}
# same NAME GOT WANT RELTOL
same() {
  if awk -v a="$2" -v b="$3" -v t="$4" 'BEGIN { if (a == "") exit 1; d = a - b; if (d < 0) d = -d;
       m = b < 0 ? -b : b; exit !(d <= t * m) }'; then ok
  else bad "$1: flapdyn checksum '$2', peer's $3 (relative tolerance $4)"; fi
}
same "W1 sum of spectral abscissae, 15^3 grid" "$(checksum W1)" -3018.5940741364261 1e-9
same "W2 sum of |x(1 s)|, 100 runs" "$(checksum W2)" 123.87857592096302 1e-8
same "W3 sum of |K_ij|, 500 LQR gains" "$(checksum W3)" 17660.187210841978 1e-7
same "W5 sum of log|derivative|, 1000 morphologies, random kinematics" "$(checksum W5)" -158628.10098700388 1e-9
same "W5f sum of log|derivative|, 1000 morphologies" "$(checksum W5f)" -157753.58340974612 1e-9
finish test_bench
