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
    $1 == 1 && $3 == "\"oscillatory\"" { f = 1; d = ($4 - k) / k; if (d < 0) d = -d; if (d > 1e-9) bad = 1 }
    $1 == 2 && $3 == "\"oscillatory\"" { n2++; if ($4 > -4.3e-4) bad = 1 }   # roll/yaw after pitch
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
# export: Octave reads the model and its eig() gives spec s6's Table 6 pairs
# (-14.046 +- 167.172i, -77.557 +- 343.694i, -3.725 +- 179.442i)
if command -v octave-cli >/dev/null 2>&1; then
  run "$FD" -e 'flapdyn.insect("paper"):attitude_model():feedback{k2 = -1, k4 = -1, k6 = -1}:export{format = "octave", file = "'"$TMP"'/att.m"}'
  check_status "export octave" 0
  timeout 120 octave-cli --norc --quiet --eval "run('$TMP/att.m'); e = eig(A); printf('%.3f %.3f\n', [real(e) abs(imag(e))]');" >"$OUT" 2>"$ERR" </dev/null
  for pair in "-14.046 167.172" "-77.557 343.694" "-3.725 179.442"; do check_out "octave eig $pair" "$pair"; done
  if grep -q "states = {'p', 'q', 'r', 'phi', 'theta', 'psi'};" "$TMP/att.m"; then ok; else bad "export octave: state names"; fi
fi
# Ctrl-C stops a threaded engine batch (sys:lqr_batch of 1e5 Riccati
# equations, several seconds of work) with "interrupted!" and status 130
"$FD" -e 'local sys = flapdyn.insect("paper"):attitude_model()
  local Q, R = flapdyn.matrix(100000, 6, 1), flapdyn.matrix(100000, 3, 1)
  io.stderr:write("computing\n"); sys:lqr_batch{Q = Q, R = R}; print("finished")' >"$OUT" 2>"$ERR" </dev/null &
pid=$!
i=0; while [ $i -lt 200 ] && ! grep -q computing "$ERR" 2>/dev/null; do sleep 0.1; i=$((i + 1)); done
sleep 0.3
kill -INT $pid
i=0; while kill -0 $pid 2>/dev/null && [ $i -lt 200 ]; do sleep 0.1; i=$((i + 1)); done
if kill -0 $pid 2>/dev/null; then kill -9 $pid; bad "lqr_batch: SIGINT did not stop it within 20 s"
else
  wait $pid; ST=$?
  check_status "lqr_batch interrupted" 130
  check_err "lqr_batch says interrupted" "interrupted!"
  check_no_out "lqr_batch stopped before finishing" "finished"
fi
# ---- scripts/lqg_attitude.lua: LQG from rate (and noisy angle) sensors
ROOT=$(pwd)
run "$FD" "$ROOT/scripts/lqg_attitude.lua" --json -q
check_status "lqg_attitude" 0
check_out "lqg: closed loop stable" '"stable": true'
check_out "lqg: angles not detectable from the rates alone" '"rates_only_detectable": false'
# the filter fuses integrated rates with the angles: the estimation error of
# each angle is below the angle sensor's own noise (sigma_a = 0.05 rad)
run "$FD" "$ROOT/scripts/lqg_attitude.lua" --csv -q
check_status "lqg_attitude csv" 0
if awk -F, 'NR > 2 { if ($5 + 0 >= 0.05 || $5 + 0 <= 0) bad = 1; n++ } END { exit !(n == 3 && !bad) }' "$OUT"; then ok
else bad "lqg: estimation RMS not below sigma_a"; sed 's/^/  | /' "$OUT" >&2; fi
# separation principle: eig(loop) = eig(A + BK) u eig(A - LC)
run "$FD" "$ROOT/scripts/lqg_attitude.lua" --quick -q
check_status "lqg_attitude quick" 0
if grep -Eq "separation error [0-9.]+e-1[0-9]" "$OUT"; then ok; else bad "lqg: separation error"; sed 's/^/  | /' "$OUT" >&2; fi

finish test_control
