#!/bin/sh
# Run every shell test file tests/cli/test_*.sh; each prints "NAME: N passed, N failed".
st=0; tp=0; tf=0
for t in tests/cli/test_*.sh; do
  out=$(sh "$t" 2>&1); rc=$?
  printf '%s\n' "$out" | grep -v '^ *|' | grep -E 'FAIL|passed' 
  p=$(printf '%s\n' "$out" | sed -n 's/.*: \([0-9]*\) passed, \([0-9]*\) failed.*/\1/p' | tail -1)
  f=$(printf '%s\n' "$out" | sed -n 's/.*: \([0-9]*\) passed, \([0-9]*\) failed.*/\2/p' | tail -1)
  tp=$((tp + ${p:-0})); tf=$((tf + ${f:-0}))
  if [ $rc -ne 0 ]; then st=1; printf '%s\n' "$out" | grep '^ *|' | head -40; [ -n "$f" ] && [ "$f" -gt 0 ] || tf=$((tf + 1)); fi
done
echo "cli: $tp passed, $tf failed"
exit $st
