#!/bin/sh
# Every script's --csv loads where users load it (issue 16: one CSV dialect):
# numpy.genfromtxt(names=True), numpy.loadtxt, Python's csv module and
# Octave's dlmread/csvread, each compared with the same run's --json read by
# Python's json (tests/cli/load_check.py); every JSON output, manifests
# included, parses with Python's json.
. tests/cli/setup.sh
PY=${PYTHON:-/usr/bin/python3}
OCT=${OCTAVE:-octave-cli}
if ! "$PY" -c 'import numpy' 2>/dev/null || ! command -v "$OCT" >/dev/null 2>&1; then
  bad "needs $PY with numpy and $OCT (make deps installs python3-numpy and octave)"
  finish loading; exit
fi
names=
for s in scripts/*.lua scripts/paper/*.lua; do
  # bodies shared by other scripts (they return a function) are not scripts
  if grep -q '^return function' "$s"; then continue; fi
  n=$(echo "$s" | sed 's|^scripts/||; s|/|_|g; s|\.lua$||')
  if [ "$s" = scripts/paper/all.lua ]; then
    run "$FD" "$s" --csv
    check_status "all.lua --csv refuses (it prints text only)" 2
    continue
  fi
  run "$FD" -q "$s" --quick --csv; check_status "$s --csv" 0; cp "$OUT" "$TMP/$n.csv"
  run "$FD" -q "$s" --quick --json; check_status "$s --json" 0; cp "$OUT" "$TMP/$n.json"
  if [ -s "$TMP/$n.csv" ]; then ok; else bad "$s --csv wrote nothing"; fi
  run "$FD" -q "$s" --quick -o "$TMP/o_$n" --json; check_status "$s -o DIR" 0
  names="$names $n"
done
# a string column, an empty string, strings that look like values, a boolean,
# nil, NaN and infinities, tiny and huge numbers: the cells of issue 13 item 8
cat > "$TMP/cells.lua" <<'LUA'
local p = flapdyn.params {}
flapdyn.emit(p, {name = "cells", columns = {"s", "b", "x", "y"}, units = {"", "", "m", ""},
  rows = {{"1", true, 0.1, 1e-300}, {"nan", false, 1/3, 1.7976931348623157e308},
          {"true", nil, -0.0, 0/0}, {"", true, 5e-324, math.huge},
          {"pitch-forward", false, 100, -math.huge}, {"0x10", true, 2^53, 3}}})
LUA
# strings holding a comma, a quote or '#' (csv module and loadtxt only)
cat > "$TMP/q_cells.lua" <<'LUA'
local p = flapdyn.params {}
flapdyn.emit(p, {name = "q_cells", columns = {"s", "x"},
  rows = {{'a "quoted", string', 1}, {"#x", 2.5}, {" edge ", 3}, {",", 4}}})
LUA
for n in cells q_cells; do
  run "$FD" "$TMP/$n.lua" --csv; check_status "$n --csv" 0; cp "$OUT" "$TMP/$n.csv"
  run "$FD" "$TMP/$n.lua" --json; check_status "$n --json" 0; cp "$OUT" "$TMP/$n.json"
  names="$names $n"
done
# a second result on standard output would make the stream unloadable
cat > "$TMP/two.lua" <<'LUA'
local p = flapdyn.params {}
flapdyn.emit(p, {name = "first", columns = {"x"}, rows = {{1}}})
flapdyn.emit(p, {name = "second", columns = {"y"}, rows = {{2}}})
LUA
for f in csv json; do
  run "$FD" "$TMP/two.lua" --$f; check_status "two results --$f" 1
  check_err "two results --$f refused" "result 'second' would be the second on standard output after 'first': --$f on standard output holds one result; write each result to its own file with -o DIR"
done
run "$FD" "$TMP/two.lua"; check_status "two results as text" 0
run "$FD" -q "$TMP/two.lua" --csv -o "$TMP/two"; check_status "two results -o" 0
if [ -s "$TMP/two/first.csv" ] && [ -s "$TMP/two/second.csv" ]; then ok; else bad "two results -o: two files"; fi
run "$PY" tests/cli/load_check.py "$OCT" "$TMP" $names
check_status "load_check (numpy, csv, Octave against json)" 0
grep FAIL "$OUT" >&2
p=$(sed -n 's/^load_check: \([0-9]*\) passed.*/\1/p' "$OUT"); PASS=$((PASS + ${p:-0}))
# the CSVs of objects (Modes:csv, Sweep:csv): numpy.genfromtxt(names=True)
# takes the header from the first line, the second is the units line, and
# the eigenvalues equal numpy.linalg.eigvals of the same 2x2 matrices
cat > "$TMP/objs.lua" <<'LUA'
local dir = ...
local sys = flapdyn.ss {A = {{0, 1}, {-4, -0.4}}, B = {{0}, {1}}, states = {"x", "v"},
  inputs = {"u"}, state_units = {"m", "m/s"}, input_units = {"N"}}
local f = assert(io.open(dir .. "/modes.csv", "w")); f:write(sys:modes():csv()); f:close()
sys:sweep {gains = {u_x = {values = {-1, 0, 1.5}}}}:csv(dir .. "/sweep.csv")
local d = flapdyn.ss {A = {{0.5, 0}, {0, 0.25}}, B = {{1}, {0}}, dt = 0.1}
d:sweep {gains = {K1_1 = {values = {0, 0.1}}}}:csv(dir .. "/dsweep.csv")
LUA
run "$FD" "$TMP/objs.lua" "$TMP"; check_status "Modes:csv, Sweep:csv written" 0
cat > "$TMP/objs.py" <<'PY'
import sys, numpy as np
d = sys.argv[1]
fails = []
def load(name, names, units):
    with open(d + "/" + name) as f:
        lines = f.read().split("\n")
    if lines[1] != units:
        fails.append("%s: units line %r, expected %r" % (name, lines[1], units))
    a = np.genfromtxt(d + "/" + name, delimiter=",", names=True)
    if list(a.dtype.names) != names:
        fails.append("%s: genfromtxt names %r" % (name, a.dtype.names))
    return np.atleast_1d(a)
def same(got, want, what):
    if not np.allclose(np.sort_complex(got), np.sort_complex(want), rtol=0, atol=1e-12):
        fails.append("%s: %r, numpy %r" % (what, got, want))
m = load("modes.csv", ["mode", "re", "im", "x_re", "x_im", "v_re", "v_im"],
         "# units: re=1/s im=rad/s")
same(m["re"] + 1j * m["im"], np.linalg.eigvals([[0, 1], [-4, -0.4]]), "modes")
s = load("sweep.csv", ["u_x", "abscissa", "re1", "im1", "re2", "im2"],
         "# units: u_x=N/m abscissa=1/s re1=1/s im1=rad/s re2=1/s im2=rad/s")
for r in s:
    k = r["u_x"]
    want = np.linalg.eigvals([[0, 1], [-4 + k, -0.4]])
    same(np.array([r["re1"] + 1j * r["im1"], r["re2"] + 1j * r["im2"]]), want, "sweep k=%g" % k)
z = load("dsweep.csv", ["K1_1", "abscissa", "re1", "im1", "re2", "im2"],
         "# units: abscissa=1 re1=1 im1=1 re2=1 im2=1")
for r in z:
    want = np.linalg.eigvals(np.diag([0.5, 0.25]) + np.array([[1], [0]]) @ np.array([[r["K1_1"], 0]]))
    same(np.array([r["re1"] + 1j * r["im1"], r["re2"] + 1j * r["im2"]]), want, "discrete sweep")
for f in fails:
    print("FAIL: " + f)
sys.exit(1 if fails else 0)
PY
run "$PY" "$TMP/objs.py" "$TMP"
check_status "Modes:csv, Sweep:csv load with genfromtxt(names=True), units line, numpy eigvals" 0
grep FAIL "$OUT" >&2
# every JSON file written (outputs and manifests) parses with Python's json
run "$PY" -c '
import json, sys
for p in sys.argv[1:]:
    with open(p) as f: json.load(f)
print(len(sys.argv) - 1)' $(find "$TMP" -name '*.json')
check_status "every JSON output and manifest parses with Python json" 0
finish loading
