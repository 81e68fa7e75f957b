# tests/cli/test_insect.sh: scripts/paper/table3.lua and table4.lua (issue 3)
# and insect errors at the command line.  Expected numbers: the paper's
# Tables 3 and 4 (drosophila within 0.5 %, paper exact).
. tests/cli/setup.sh
T3=$(pwd)/scripts/paper/table3.lua
T4=$(pwd)/scripts/paper/table4.lua

# within REL of the paper, read by awk (not by flapdyn); string cells are
# quoted in flapdyn's CSV (flapdyn(1) OUTPUT)
check_csv() { # NAME FILE KEY PAPER REL
  if awk -F, -v k="\"$3\"" -v p="$4" -v r="$5" '
      $1 == k { f = 1; d = ($2 - p) / (p < 0 ? -p : p); if (d < 0) d = -d; if (d > r) bad = 1 }
      END { exit !(f && !bad) }' "$2"; then ok; else bad "$1: $3 not within $5 of $4"; sed 's/^/  | /' "$2" >&2; fi
}

run "$FD" "$T3"
check_status "table3" 0
check_out "table3 title" "Table 3. Stability derivatives"
check_out "table3 header" "L_p       M_q       N_r"
check_out "table3 unit" "Values (10^-12 N m s)"
run "$FD" "$T3" --csv
check_status "table3 --csv" 0
check_out "table3 csv header" "name,value"
cp "$OUT" "$TMP/t3.csv"
check_csv "table3 drosophila" "$TMP/t3.csv" Lp -7.55e-12 0.005
check_csv "table3 drosophila" "$TMP/t3.csv" Mq -3.77e-12 0.005
check_csv "table3 drosophila" "$TMP/t3.csv" Nr -26.55e-12 0.005
run "$FD" "$T3" preset=paper --csv
check_status "table3 paper" 0
check_out "table3 paper exact Lp" '"Lp",-7.55e-12'
check_out "table3 paper exact Nr" '"Nr",-2.655e-11'

run "$FD" "$T4" --csv
check_status "table4 --csv" 0
cp "$OUT" "$TMP/t4.csv"
check_csv "table4 drosophila" "$TMP/t4.csv" L_dPhi 1.22e-8 0.005
check_csv "table4 drosophila" "$TMP/t4.csv" M_barPhi 1.63e-8 0.005
check_csv "table4 drosophila" "$TMP/t4.csv" N_dTheta 1.63e-8 0.005
run "$FD" "$T4" preset=paper
check_status "table4 paper" 0
check_out "table4 paper values" "1.22      1.63      1.63"
run "$FD" "$T4" -o "$TMP/o"
check_status "table4 -o" 0
if [ -s "$TMP/o/table4.csv" ] || [ -s "$TMP/o/table4.json" ]; then ok; else bad "table4 -o wrote nothing"; ls -la "$TMP/o" >&2; fi
run "$FD" "$T4" --json
check_status "table4 --json" 0
check_out "table4 json" '"M_barPhi"'

# bad input: a clear message and a non-zero status, never a crash
run "$FD" "$T3" preset=bee
check_status "unknown preset" 2
check_err "unknown preset listed" "expected one of drosophila, paper"
run "$FD" -e 'flapdyn.insect("bee")'
check_status "unknown preset (-e)" 1
check_err "presets listed" "unknown preset 'bee', expected one of: drosophila, paper"
run "$FD" -e 'flapdyn.insect("drosophila"):with{R = -0.0025}'
check_status "negative R" 1
check_err "negative R named" "insect: field 'R' is -0.0025, expected a positive length in m"
run "$FD" -e 'flapdyn.insect("drosophila"):with{n = 0/0}'
check_status "NaN n" 1
check_err "NaN named" "field 'n' is nan"
run "$FD" -e 'print(flapdyn.insect("drosophila"))'
check_status "tostring" 0
check_out "summary with units" "Phi 130 deg, n 212 Hz"
# unit sanity (issue 13): a warning on stderr (never stdout), status 0; -q silences it
run "$FD" -e 'print(flapdyn.insect("drosophila"):with{R = 13.2}.R)'
check_status "unit warning" 0
check_out "unit warning: the value on stdout" "13.2"
check_no_out "unit warning: not on stdout" "implausible"
check_err "unit warning names R_mm" "R = 13.2 m is implausible for an insect's wing length (expected 0.0001 .. 0.2 m); did you mean R_mm = 13.2?"
run "$FD" -q -e 'print(flapdyn.insect("drosophila"):with{R = 13.2}.R)'
check_status "unit warning -q" 0
check_no_err "unit warning -q" "implausible"
run "$FD" -e 'flapdyn.insect("drosophila"):with{Phi = 116}'
check_status "Phi in degrees" 1
check_err "Phi in degrees" "did you mean Phi_deg = 116?"

finish insect
