#!/bin/sh
# tests/cli/test_sim.sh: scripts/paper/fig3.lua from the command line (quick
# runs): the four-panel SVG, the final-angle table against the spec's closed
# forms, --csv -o DIR time series, and usage errors.
. tests/cli/setup.sh
ROOT=$(pwd)

cd "$TMP" || exit 1
run "$FD" "$ROOT/scripts/paper/fig3.lua" --quick t=4 n=3
check_status "fig3 quick" 0
check_out "fig3 table" "closed_form_deg"
# spec section 7: linear final angles of case A (23.2067, 0, -4.1283 deg)
check_out "fig3 case A phi" "23.2067"
check_out "fig3 case A psi" "-4.1283"
if grep -q "<svg" "$TMP/fig3.svg" 2>/dev/null; then ok; else bad "fig3.svg missing or not SVG"; fi
if ls "$TMP" | grep -q "tmp-"; then bad "temporary file left behind"; else ok; fi

run "$FD" "$ROOT/scripts/paper/fig3.lua" --quick --csv -o "$TMP/res" plot=none -q
check_status "fig3 csv" 0
for c in A B C D; do
  if head -2 "$TMP/res/fig3_$c.csv" 2>/dev/null | grep -q "^t,p,q,r,phi,theta,psi,p_lin"; then ok
  else bad "fig3_$c.csv header"; fi
done
if [ -f "$TMP/res/fig3.svg" ]; then bad "plot=none still wrote a figure"; else ok; fi

run "$FD" "$ROOT/scripts/paper/fig3.lua" rate=-1
check_status "fig3 bad rate" 2
check_err "fig3 bad rate message" "rate"

# delay margin: the crossing root sits on the imaginary axis; delayed runs
# decay below the margin and grow above it
run "$FD" "$ROOT/scripts/delay_margin.lua" --quick --csv -q
check_status "delay_margin" 0
check_out "delay_margin table" "tau,root,re,im"
# standard output holds one result (one CSV table); -o DIR writes each
check_no_out "delay_margin --csv holds one table" "delay_factor,delay,peak_first,peak_last"
run "$FD" "$ROOT/scripts/delay_margin.lua" --quick --csv -q -o "$TMP/dm"
check_status "delay_margin -o" 0
if head -1 "$TMP/dm/delay_runs.csv" 2>/dev/null | grep -qx "delay_factor,delay,peak_first,peak_last"; then ok
else bad "delay_margin -o: delay_runs.csv"; fi

# wingbeat-resolved vs averaged (quick: 10 wingbeats, Floquet at s = 1)
run "$FD" "$ROOT/scripts/wingbeat_vs_averaged.lua" --quick -q
check_status "wingbeat_vs_averaged" 0
check_out "wingbeat difference" "Largest |resolved - averaged|"
check_out "wingbeat floquet" "Floquet exponents"

finish sim
