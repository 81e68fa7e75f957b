# tests/cli/test_control.sh: scripts/paper/gain_study.lua (issue 4).
# Expected: the pitch pair of the paper's attitude model turns oscillatory at
# k4 = -(C3 Mq)^2 / (4 C3 M_barPhi) (closed form of the 2x2 pitch block,
# computed here by awk from Eq. 1 and Tables 3-4), before the roll/yaw pairs;
# at k = -1 all three modes are oscillatory (Table 6).
. tests/cli/setup.sh
GS=$(pwd)/scripts/paper/gain_study.lua

run "$FD" "$GS"
check_status "gain_study" 0
check_out "gain_study pitch first" "k4       oscillatory"
check_out "gain_study mode name" "pitch oscillation"
check_out "gain_study Table 6" "3 oscillatory stable modes"
run "$FD" "$GS" --csv
check_status "gain_study --csv" 0
check_out "gain_study csv header" "step,gain,kind,value,re,im,mode"
cp "$OUT" "$TMP/gs.csv"
if awk -F, 'BEGIN { C3 = 1 / 0.5060e-12; c = C3 * -3.77e-12; k = -(c * c) / (4 * C3 * 1.63e-8) }
    $1 == 1 && $3 == "oscillatory" { f = 1; d = ($4 - k) / k; if (d < 0) d = -d; if (d > 1e-9) bad = 1 }
    $1 == 2 && $3 == "oscillatory" { n2++; if ($4 > -4.3e-4) bad = 1 }   # roll/yaw after pitch
    END { exit !(f && n2 == 2 && !bad) }' "$TMP/gs.csv"; then ok; else bad "gain_study: k4 transition vs closed form"; cat "$TMP/gs.csv" >&2; fi
run "$FD" "$GS" plot="$TMP/locus.svg" -q
check_status "gain_study plot" 0
if grep -q "<svg" "$TMP/locus.svg" 2>/dev/null; then ok; else bad "gain_study: no SVG root locus"; fi
if ls "$TMP"/locus.svg.tmp* >/dev/null 2>&1; then bad "gain_study: temp file left"; else ok; fi
run "$FD" "$GS" n=3
check_status "gain_study n=3 rejected" 2
check_err "gain_study n error" "bad value for parameter n"
run "$FD" "$GS" preset=nosuch
check_status "gain_study bad preset" 2
finish test_control
