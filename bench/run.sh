#!/bin/sh
# bench/run.sh -- flapdyn against numpy/scipy and GNU Octave (see bench/README.md).
#
#   sh bench/run.sh [--quick] [--reps N] [--only W1,W4,...] [--md FILE] [--keep DIR]
#
# Environment: FLAPDYN_BIN (default ./flapdyn), BUILD (default build: the
# helper tools go to $BUILD/bench-tools), PYTHON (default /usr/bin/python3,
# Debian's, which has python3-numpy/scipy), OCTAVE (default octave-cli), CC.
set -e
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$here")
cd "$root"
FLAPDYN_BIN=${FLAPDYN_BIN:-./flapdyn}
BUILD=${BUILD:-build}
CC=${CC:-cc}
tools=$BUILD/bench-tools
mkdir -p "$tools"
if [ ! -x "$FLAPDYN_BIN" ]; then
  echo "bench: $FLAPDYN_BIN not found; run make first (or set FLAPDYN_BIN)" >&2
  exit 1
fi
# one core's peak: FMA loop at the widest vector width of this CPU
$CC -std=gnu11 -O2 -march=native -ffp-contract=fast -o "$tools/peak" bench/peak.c
# W2's right-hand-side cost in plain C, scalar and lock-step SIMD (optional)
$CC -std=gnu11 -O2 -march=native -o "$tools/floor_w2" bench/floor_w2.c -lmvec -lm 2>/dev/null ||
  rm -f "$tools/floor_w2"
# W4 reference: an empty C program linked with flapdyn's numerical libraries
printf 'int main(void) { return 0; }\n' > "$tools/empty.c"
$CC -o "$tools/empty_linked" "$tools/empty.c" -Wl,--no-as-needed \
  $(pkg-config --libs lapacke gsl) -llapack -lm 2>/dev/null || rm -f "$tools/empty_linked"
# wall clock for the Lua side (a C module loaded by require "bench_clock")
$CC -std=c11 -O2 -fPIC -shared $(pkg-config --cflags lua5.4) -o "$tools/bench_clock.so" bench/lclock.c
BENCH_TOOLS=$(cd "$tools" && pwd)
export BENCH_TOOLS FLAPDYN_BIN
exec "$FLAPDYN_BIN" -e "package.cpath = os.getenv('BENCH_TOOLS') .. '/?.so;' .. package.cpath" \
  bench/harness.lua "$@"
