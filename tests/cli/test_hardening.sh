#!/bin/sh
# tests/cli/test_hardening.sh: issue 13 (process, engine and CLI layer), each
# check is the issue's reproduction; the expected behaviour is the issue's
# "what to build" (no independent numbers here, except where noted).
. tests/cli/setup.sh

# ------------------------------------------------ 1. LAPACK's xerbla
# Reference LAPACK's XERBLA printed to stdout and STOPped (status 0, even in
# pcall).  Now: an error naming the routine and the argument, the script goes on.
BAD='{A={{-3,1,2.5},{1e-320,1.7976931348623157e308,1e154},{1,1e200,1e154}},B={{-3},{1e10},{1e10}}}'
for m in controllable stabilisable; do
  run "$FD" -e "local s=flapdyn.ss$BAD print(pcall(s.$m,s)) print('after')"
  check_status "xerbla: $m" 0
  check_out "xerbla: $m goes on" "after"
  check_out "xerbla: $m names the routine and argument" "DLASCL (called by zgesvd) rejected its argument 4"
  check_no_out "xerbla: $m: LAPACK printed nothing" "On entry to"
done
# the C module under stock lua5.4 gets the same handler
if command -v lua5.4 >/dev/null 2>&1 && [ -f build/lib/flapdyn/core.so ]; then
  LUA_PATH="$(pwd)/lua/?.lua;$(pwd)/lua/?/init.lua" LUA_CPATH="$(pwd)/build/lib/?.so" \
    run lua5.4 -e "local flapdyn = require 'flapdyn'; local s=flapdyn.ss$BAD print(pcall(s.controllable,s)) print('after')"
  check_status "xerbla: lua5.4 + core.so" 0
  check_out "xerbla: lua5.4 goes on" "after"
  check_out "xerbla: lua5.4 names the routine" "DLASCL"
fi

# ------------------------------------------------ 2. loops that never ended
# balance() divided c = inf by 4 for ever; the sweep and transitions return
# (the points fail, named), within 20 s (a hang otherwise).
HUGE='{A={{0,1,0},{1e308,0,0},{1e308,0,0}},B={{1},{0},{0}}}'
run timeout 20 "$FD" -q -e "local s=flapdyn.ss$HUGE local r=s:sweep{gains={K1_1={-1,1,3}}} print(#r.failed)"
check_status "sweep with 1e308 entries returns" 0
check_out "sweep with 1e308 entries: all 3 points failed" "3"
run timeout 20 "$FD" -e "local s=flapdyn.ss$HUGE print(pcall(s.transitions,s,{gain='K1_1',from=-1,to=1,n=3})) print('after')"
check_status "transitions with 1e308 entries returns" 0
check_out "transitions goes on" "after"
# eig of a large matrix runs LAPACK in its own thread: SIGINT stops it at once
cat > "$TMP/big.lua" <<'LUA'
local n = tonumber(arg[1]); local t = {}; math.randomseed(1)
for i = 1, n do local r = {}; for j = 1, n do r[j] = math.random() - 0.5 end; t[i] = r end
local M = flapdyn.matrix(t); io.stderr:write("computing\n"); print(#flapdyn.eig(M))
LUA
"$FD" "$TMP/big.lua" 2048 >"$OUT" 2>"$ERR" </dev/null &
pid=$!
i=0; while ! grep -q computing "$ERR" 2>/dev/null && [ $i -lt 300 ]; do sleep 0.1; i=$((i + 1)); done
sleep 0.5; kill -INT $pid
i=0; while kill -0 $pid 2>/dev/null && [ $i -lt 50 ]; do sleep 0.1; i=$((i + 1)); done
if kill -0 $pid 2>/dev/null; then kill -9 $pid; wait $pid 2>/dev/null; bad "eig 2048: SIGINT did not stop it within 5 s"
else wait $pid; ST=$?; check_status "eig 2048 interrupted" 130; check_err "eig 2048 says interrupted" "interrupted!"; fi
run "$FD" "$TMP/big.lua" 250
check_status "eig 250 (threaded) completes" 0
check_out "eig 250: 250 values" "250"

# ------------------------------------------------ 3. every write checked
if [ -w /dev/full ]; then
  "$FD" scripts/sweep_example.lua --csv >/dev/full 2>"$ERR" </dev/null; ST=$?
  check_status "--csv > /dev/full fails" 1
  check_err "--csv > /dev/full says why" "write error on standard output: No space left on device"
  "$FD" scripts/sweep_example.lua --csv --shard 1/2 >"$TMP/p1.csv" 2>"$ERR" </dev/null
  "$FD" scripts/sweep_example.lua --csv --shard 2/2 >"$TMP/p2.csv" 2>"$ERR" </dev/null
  "$FD" merge --no-manifest "$TMP/p1.csv" "$TMP/p2.csv" >/dev/full 2>"$ERR" </dev/null; ST=$?
  check_status "merge > /dev/full fails" 1
  check_err "merge > /dev/full says why" "merge: write error on standard output"
  for chunk in 'print(1)' 'io.write(("x"):rep(10))' 'io.write("x") os.exit(0)' 'io.stdout:setvbuf("full") print(("y"):rep(100000))'; do
    "$FD" -e "$chunk" >/dev/full 2>"$ERR" </dev/null; ST=$?
    check_status "$chunk > /dev/full fails" 1
    check_err "$chunk > /dev/full says why" "write error on standard output"
  done
  # a script that catches print's error sees it (and goes on)
  "$FD" -e 'local ok, e = pcall(print, "x") io.stderr:write(tostring(ok), " ", e, "\n")' >/dev/full 2>"$ERR" </dev/null
  check_err "print raises a catchable error" "false (command line):1: print: write error on standard output"
  # a closed stdout with nothing written is no error (gnulib close_stream);
  # with something written it is
  "$FD" -e 'x = 1' >&- 2>"$ERR" </dev/null; ST=$?; check_status "stdout closed, nothing written" 0
  "$FD" -e 'io.write("x")' >&- 2>"$ERR" </dev/null; ST=$?; check_status "stdout closed, written" 1
  # the control: the same commands to a file succeed
  run "$FD" -e 'print(1)'; check_status "print to a file works" 0; check_out "print to a file" "1"
else
  echo "hardening: /dev/full is not writable here; write checks skipped"
fi

# ------------------------------------------------ 8. user-facing errors
# A usage error raised by the library: `file:line: message` at the user's
# line, no traceback, no library file:line; a traceback with -v or
# FLAPDYN_TRACEBACK=1.
n=0
for call in 'flapdyn.insect{Phi = 116}' \
            'flapdyn.ss{A={{1}}}:sweep{bogus = 1}' \
            "flapdyn.ss$BAD:controllable()" \
            'flapdyn.eig({{1, 2, 3}})' \
            'flapdyn.plot{panels = 3}' \
            'flapdyn.json_decode("{")' \
            'flapdyn.insect("paper"):attitude_model():sweep{gains = {k2 = {-1, 0, "x"}}}' \
            'flapdyn.simulate{body = flapdyn.insect("paper"), t = -1}'; do
  n=$((n + 1))
  printf 'local x = 1\n\n%s\n' "$call" > "$TMP/u$n.lua"
  run "$FD" "$TMP/u$n.lua"
  check_status "usage error $n" 1
  check_err "usage error $n at the user's line" "flapdyn: $TMP/u$n.lua:3: "
  check_no_err "usage error $n: no traceback" "stack traceback"
  check_no_err "usage error $n: no library position" "lua/flapdyn/"
done
run "$FD" -v "$TMP/u1.lua"; check_err "-v: traceback" "stack traceback"
FLAPDYN_TRACEBACK=1 run "$FD" "$TMP/u1.lua"; check_err "FLAPDYN_TRACEBACK=1: traceback" "stack traceback"
# an error of the user's own code: its own position, no traceback
printf 'local t\nprint(t.x)\n' > "$TMP/own.lua"
run "$FD" "$TMP/own.lua"; check_err "own runtime error" "own.lua:2: attempt to index a nil value"
check_no_err "own runtime error: no traceback" "stack traceback"
# an internal error (a runtime error inside the library's Lua code) keeps
# its traceback: provoked by emptying a trajectory's internal data table
run "$FD" -e 'local tr = flapdyn.ode(function() return {1} end, {0}, 1); tr.data = {}; tr:csv()'
check_status "internal error" 1
check_err "internal error: library position" "lua/flapdyn/"
check_err "internal error: traceback" "stack traceback"
check_err "internal error: says so" "internal error of flapdyn"

# ------------------------------------------------ 9. environment
LUA_PATH="/nonexistent/?.lua" run "$FD" -E -e 'print(package.path)'
check_no_out "-E ignores LUA_PATH" "/nonexistent"
LUA_PATH_5_4="/nonexistent/?.lua" LUA_CPATH="/nonexistent/?.so" run "$FD" -E -e 'print(package.path, package.cpath)'
check_no_out "-E ignores LUA_PATH_5_4 and LUA_CPATH" "/nonexistent"
LUA_PATH="/elsewhere/?.lua" run "$FD" -e 'print(package.path)'
check_out "without -E LUA_PATH counts (control)" "/elsewhere/?.lua"
FLAPDYN_PATH="$TMP/a;/evil/?.lua:$TMP/c" run "$FD" -e 'print(package.path)'
check_no_out "FLAPDYN_PATH: no spliced pattern" "/evil/"
check_out "FLAPDYN_PATH: the clean entry is kept" "$TMP/c/?.lua;"
check_err "FLAPDYN_PATH: the bad entry is named" "FLAPDYN_PATH entry '$TMP/a;/evil/?.lua' contains ';' or '?', ignored"
if [ -s "$TMP/p1.csv" ]; then
  FLAPDYN_INIT='print("INIT RAN")' run "$FD" merge --no-manifest "$TMP/p1.csv" "$TMP/p2.csv"
  check_status "merge with FLAPDYN_INIT" 0
  check_no_out "merge does not run FLAPDYN_INIT" "INIT RAN"
  check_err "merge says it ignores FLAPDYN_INIT" "FLAPDYN_INIT is ignored"
fi

# ------------------------------------------------ 6./7. counts on the command line
printf '%s\n' 'local p = flapdyn.params({"t", n = {100, "count"}, x = {1.5, "x"}})' \
  'print(math.type(p.n), p.n, p.x)' > "$TMP/pp.lua"
run "$FD" "$TMP/pp.lua" n=1e3; check_status "n=1e3" 0; check_out "n=1e3 is the count 1000" "integer	1000"
for v in n=1e999 n=inf n=-1e999 x=1e999 x=inf; do
  run "$FD" "$TMP/pp.lua" $v; check_status "$v refused" 2
done
run "$FD" "$TMP/pp.lua" n=1e999; check_err "n=1e999: says finite" "expected a finite number"
run "$FD" "$TMP/pp.lua" --shard 1/99999999999999999999; check_status "--shard with a huge N" 2
finish hardening
