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
# every JSON file written (outputs and manifests) parses with Python's json
run "$PY" -c '
import json, sys
for p in sys.argv[1:]:
    with open(p) as f: json.load(f)
print(len(sys.argv) - 1)' $(find "$TMP" -name '*.json')
check_status "every JSON output and manifest parses with Python json" 0
finish loading
