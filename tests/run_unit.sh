#!/bin/sh
# Run the C unit-test binaries (cmocka); summarise as "N passed, N failed".
pass=0; fail=0
for t in "$@"; do
  out=$("$t" 2>&1); rc=$?
  n=$(printf "%s\n" "$out" | sed -n "s/^\[  PASSED  \] \([0-9]*\) test.*/\1/p")
  m=$(printf "%s\n" "$out" | sed -n "s/^\[  FAILED  \] \([0-9]*\) test.*/\1/p")
  pass=$((pass + ${n:-0})); fail=$((fail + ${m:-0}))
  if [ $rc -ne 0 ]; then printf "%s\n" "$out"; echo "FAILED: $t"; [ -n "$m" ] || fail=$((fail + 1)); fi
done
echo "unit: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
