#!/bin/sh
# tests/cli/valgrind.sh: memcheck over a REPL session driven from a file and
# over the paper scripts in --quick mode (make check-valgrind).  Any memcheck
# error or any definite/indirect leak fails (exit status 99 from valgrind);
# "still reachable" blocks (readline's keymaps, LAPACK's one-time tables) are
# not leaks.  Also checks that each run printed what it should, so a run that
# died early cannot pass.
. tests/cli/setup.sh
if ! command -v valgrind >/dev/null 2>&1; then
  echo "valgrind: valgrind is not installed (make deps)" >&2
  exit 1
fi
VG="valgrind -q --error-exitcode=99 --leak-check=full --show-leak-kinds=definite,indirect \
--errors-for-leak-kinds=definite,indirect --num-callers=30 --track-origins=no"
ROOT=$(pwd)

# vg NAME EXPECTED_STATUS CMD...: run CMD under memcheck, log in $TMP/NAME.vg
vg() {
  name=$1; want=$2; shift 2
  $VG --log-file="$TMP/$name.vg" "$@" >"$OUT" 2>"$ERR"; ST=$?
  if [ "$ST" -eq 99 ] || [ -s "$TMP/$name.vg" ]; then
    bad "$name: valgrind reported errors or leaks (status $ST)"
    sed 's/^/  | /' "$TMP/$name.vg" | head -80 >&2
  elif [ "$ST" -ne "$want" ]; then
    bad "$name: status $ST, expected $want"
    sed 's/^/  | /' "$ERR" | head -40 >&2
  else
    ok
  fi
}

# 1. A REPL session from a file: results, errors, multi-line chunks, help,
#    completion, every object kind that exists (guarded), a failing callback.
cat > "$TMP/session.lua" <<'EOF'
1 + 1
M = flapdyn.matrix{{1, 2}, {3, 4}}
M
M * M - M
M[2][1] = 7
M:t()
vals, vecs = flapdyn.eig{{0, 1}, {-4, -0.4}}
vals[1], vals[2]
error("an error at the prompt")
flapdyn.matrix{{1, 2}, {3}}
flapdyn.eig{{1, 0/0}, {0, 1}}
function sq(x)
  return x * x
end
sq(12)
sys = flapdyn.ss{A = {{-1, 0}, {1, -2}}, B = {{1}, {0}}, states = {"q", "theta"}, inputs = {"dTheta"}}
sys
sys:modes()
sys:feedback({{-0.5, -0.1}}):eig()
sys:modes():csv()
help(flapdyn.eig)
help()
flapdyn.repl.complete("flapdyn.ei")
ins = flapdyn.insect and flapdyn.insect("paper")
ins
att = ins and ins:attitude_model()
att and att:modes()
att and att.feedback and att:feedback{k2 = -1e-4, k4 = -1e-4, k6 = -1e-4}:modes()
att and att.sweep and att:sweep{gains = {k4 = {-1, 0, 50}}}
att and att.lqr and att:lqr{}
hov = ins and ins.hover_model and ins:hover_model()
hov and hov:eig()
flapdyn.simulate and flapdyn.simulate{body = ins, omega0 = {1, 0, 0}, t = 0.05, n = 11}:final()
flapdyn.simulate and pcall(flapdyn.simulate, {body = ins, omega0 = {1, 0, 0}, t = 0.05, law = function() error("law fails") end})
flapdyn.ode and flapdyn.ode(function(t, x) return {-x[1]} end, {1}, 1, {n = 5}):final()
flapdyn.ode and pcall(flapdyn.ode, function(t, x) return {x[1] ^ 2} end, {1}, 2)
flapdyn.monte_carlo and flapdyn.monte_carlo{body = ins, runs = 8, t = 0.02}
flapdyn.json_encode and flapdyn.json_decode(flapdyn.json_encode{a = {1, 2}, b = "x"})
t = {} for i = 1, 2000 do t[i] = flapdyn.complex(i, -i) end
collectgarbage()
print("session done")
EOF
vg repl_session 0 "$FD" -i -q < "$TMP/session.lua"
check_out "repl session reached its end" "session done"

# 2. A script that fails half-way must also free everything.
printf 'local M = flapdyn.eye(6)\nlocal x = M * M\nerror("failing script")\n' > "$TMP/fail.lua"
vg failing_script 1 "$FD" "$TMP/fail.lua"
check_err "failing script reports its error" "failing script"

# 3. The paper scripts in --quick mode (all of them, through all.lua).
if [ -f scripts/paper/all.lua ]; then
  vg paper_scripts 0 "$FD" "$ROOT/scripts/paper/all.lua" --quick
  check_out "paper scripts ran" "===="
fi
finish valgrind
