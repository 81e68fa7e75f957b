# tests/cli/test_batch.sh: script parameters, --csv/--json/-o output and
# manifests, sharding + `flapdyn merge`, -q and progress bars (issue 6).
. tests/cli/setup.sh
SW=$(pwd)/scripts/sweep_example.lua
T5=$(pwd)/scripts/paper/table5.lua
MC=$(pwd)/scripts/monte_carlo_sharded.lua

# ---- parameters
run "$FD" "$SW" --help
check_status "help" 0
check_out "help lists kmin with default and unit" "kmin=-1e-05"
check_out "help has unit" "[rad/rad]"
check_out "help has type" "(integer in [1, 100000])"
check_out "help lists options" "--shard i/N"
run "$FD" "$SW" bogus=1
check_status "unknown parameter" 2
check_err "unknown parameter named" "unknown parameter 'bogus'"
run "$FD" "$SW" n=zero
check_status "bad value" 2
check_err "bad value named" "bad value for parameter n: 'zero'"
run "$FD" "$SW" spread=2
check_status "out of range" 2
check_err "range named" "parameter spread: '2' (expected number in [0, 1])"
run "$FD" "$SW" --shard 5/4
check_status "bad shard" 2
check_err "bad shard named" "bad --shard '5/4'"
run "$FD" "$SW" --frobnicate
check_status "unknown option" 2
check_err "unknown option named" "unknown option '--frobnicate'"
run "$FD" "$SW" --quick n=3 trials=2
check_status "override runs" 0
check_out "text output" "Largest closed-loop real part, 3 gains x 2 models"

# every script under scripts/ declares its parameters (helper modules that
# `return function` are loaded by scripts, not run)
for f in scripts/*.lua scripts/*/*.lua; do
  [ -f "$f" ] || continue
  if grep -q '^return function' "$f"; then continue; fi
  run "$FD" "$f" --help
  check_status "$f --help" 0
  check_out "$f --help prints usage" "usage: flapdyn"
  run "$FD" "$f" no_such_parameter=1
  check_status "$f rejects an unknown parameter" 2
done

# ---- CSV and JSON carry the same numbers (an independent parser: python3)
run "$FD" "$T5" --csv; check_status "table5 --csv" 0; cp "$OUT" "$TMP/t5.csv"
run "$FD" "$T5" --json; check_status "table5 --json" 0; cp "$OUT" "$TMP/t5.json"
# the top-level keys, in order, as flapdyn(1) OUTPUT says: title and meta
# only when the result has them, shard only for a shard
keys() { sed -n 's/^  "\([a-z]*\)":.*/\1/p' "$1" | tr '\n' ' '; }
k=$(keys "$TMP/t5.json")
if [ "$k" = "name columns units rows " ]; then ok; else bad "table5 --json keys: $k"; fi
"$FD" "$SW" --quick --json --shard 1/2 > "$TMP/sw1.json"
k=$(keys "$TMP/sw1.json")
if [ "$k" = "name title columns units shard rows " ]; then ok; else bad "sweep --json --shard keys: $k"; fi
if command -v python3 >/dev/null 2>&1; then
  cat >"$TMP/cmp.py" <<'EOF'
import csv, json, math, sys
rows = [r for r in csv.reader(l for l in open(sys.argv[1]) if not l.startswith("#"))]
doc = json.load(open(sys.argv[2]))
assert rows[0] == doc["columns"], (rows[0], doc["columns"])
assert len(rows) - 1 == len(doc["rows"]) == 6, len(doc["rows"])
for r, j in zip(rows[1:], doc["rows"]):
    for a, b in zip(r, j):
        assert float(a) == float(b), (a, b)   # exactly the same doubles
# Table 5 of the paper: the first eigenvalue is -161.31 (real)
assert abs(doc["rows"][0][1] - (-161.31)) < 0.01, doc["rows"][0]
assert doc["units"][1] == "1/s"
print("same")
EOF
  run python3 "$TMP/cmp.py" "$TMP/t5.csv" "$TMP/t5.json"
  check_status "csv == json (python3)" 0
  check_out "csv == json (python3)" "same"
else
  # fall back to flapdyn's own JSON reader (weaker: same code base)
  cat >"$TMP/cmp.lua" <<'EOF'
local d = flapdyn.json_decode(io.open(arg[2]):read("a"))
local i = 0
for line in io.lines(arg[1]) do
  if not line:match("^#") then
    i = i + 1
    if i > 1 then
      local j = 0
      for cell in line:gmatch("[^,]+") do j = j + 1; assert(tonumber(cell) == d.rows[i - 1][j]) end
    end
  end
end
assert(i == 7); print("same")
EOF
  run "$FD" "$TMP/cmp.lua" "$TMP/t5.csv" "$TMP/t5.json"
  check_out "csv == json (flapdyn reader)" "same"
fi

# ---- sharding: 4 shards merged equal one run, byte for byte
cd "$TMP" || exit 1
for fmt in csv json; do
  "$FD" "$SW" n=9 trials=3 --$fmt > full.$fmt
  for i in 1 2 3 4; do "$FD" "$SW" n=9 trials=3 --$fmt --shard $i/4 > s$i.$fmt; done
  run "$FD" merge --no-manifest s4.$fmt s2.$fmt s1.$fmt s3.$fmt
  check_status "merge $fmt" 0
  if cmp -s "$OUT" full.$fmt; then ok; else bad "merged $fmt differs from the unsharded run"; diff "$OUT" full.$fmt | head >&2; fi
  # shards really are partial (so the test can fail)
  if cmp -s s1.$fmt full.$fmt; then bad "shard 1 equals the full run"; else ok; fi
done
# the same for a Monte Carlo run by the C batch simulator (flapdyn.simulate_batch)

for fmt in csv json; do
  "$FD" "$MC" runs=30 --$fmt > mcfull.$fmt
  for i in 1 2 3 4; do "$FD" "$MC" runs=30 --$fmt --shard $i/4 > mc$i.$fmt; done
  run "$FD" merge --no-manifest mc1.$fmt mc2.$fmt mc3.$fmt mc4.$fmt
  if cmp -s "$OUT" mcfull.$fmt; then ok; else bad "merged Monte Carlo $fmt differs from the unsharded run"; fi
done
# more shards than items: empty shards are fine
"$FD" "$SW" n=1 trials=3 --csv > full3.csv
for i in 1 2 3 4 5; do "$FD" "$SW" n=1 trials=3 --csv --shard $i/5 > e$i.csv; done
run "$FD" merge --no-manifest -o m3.csv e1.csv e2.csv e3.csv e4.csv e5.csv
check_status "merge with empty shards" 0
if cmp -s m3.csv full3.csv; then ok; else bad "merge with empty shards differs"; fi

# GNU parallel over --sshlogin hosts (flapdyn(1) EXAMPLES; ':' is this
# machine): one shard fails once (a wrapper standing for a lost host), merge
# names it, --resume-failed with the job log reruns only that one.
if command -v parallel >/dev/null 2>&1; then
  mkdir -p pbin
  cat > pbin/flapdyn <<EOF2
#!/bin/sh
case " \$* " in *" 3/8 "*) [ -e failed-once ] || { : > failed-once; exit 1; } ;; esac
echo "\$*" >> ran.log
exec "$FD" "\$@"
EOF2
  chmod +x pbin/flapdyn
  "$FD" "$SW" n=5 trials=2 --csv -o pwhole -q
  pl() { PATH="$TMP/pbin:$PATH" parallel --will-cite --sshlogin 2/: --workdir . --joblog shards.log "$@" \
    flapdyn "$SW" n=5 trials=2 --csv -o shards -q --shard {}/8 ::: 1 2 3 4 5 6 7 8; }
  run pl
  check_status "parallel with a failing shard" 1
  run "$FD" merge -o shards/sweep.csv shards/sweep.shard-*-of-8.csv
  check_status "merge with a shard lost by parallel" 1
  check_err "merge names the shard parallel lost" "missing shard(s) 3/8"
  run pl --resume-failed
  check_status "parallel --resume-failed" 0
  if [ "$(wc -l < ran.log)" -eq 8 ]; then ok; else bad "--resume-failed reran more than the failed shard: $(cat ran.log)"; fi
  run "$FD" merge -o shards/sweep.csv shards/sweep.shard-*-of-8.csv
  check_status "merge after --resume-failed" 0
  if cmp -s shards/sweep.csv pwhole/sweep.csv; then ok; else bad "merge after --resume-failed differs from one run"; fi
else
  bad "GNU parallel not installed (Makefile DEB_PKGS has it)"
fi

# -o DIR: per-shard files and manifests; a glob that also catches manifests
for i in 1 2 3 4; do "$FD" "$SW" n=9 trials=3 --json -o res --shard $i/4 -q; done
"$FD" "$SW" n=9 trials=3 --json -o whole -q
run "$FD" merge -o res/sweep.json res/sweep.shard-*-of-4.json
check_status "merge -o from a glob" 0
if cmp -s res/sweep.json whole/sweep.json; then ok; else bad "merge -o differs from -o of one run"; fi
run cat res/sweep.json.manifest.json
check_out "merged manifest has no shard option" '"command": "flapdyn'
check_no_out "merged manifest has no shard option" "--shard"
check_out "merged manifest lists shards" '"merged_from": ["sweep.shard-1-of-4.json"'
check_out "merged manifest row count" '"rows": 27'
sum=$(sha256sum res/sweep.json | cut -d' ' -f1)
check_out "merged manifest sha256" "\"sweep.json\": \"$sum\""

# merge errors
run "$FD" merge s1.csv s2.csv s3.csv s4.csv
check_status "stdout shards need --no-manifest" 1
check_err "merge says why" "s1.csv: no manifest (s1.manifest.json) to verify it against"
check_err "merge names the flag" "merge --no-manifest accepts shards written to stdout"
run "$FD" merge --no-manifest s1.csv s2.csv s3.csv
check_status "missing shard" 1
check_err "missing shard" "missing shard(s) 4/4"
run "$FD" merge --no-manifest s1.csv s1.csv s2.csv s3.csv
check_status "duplicate shard" 1
check_err "duplicate shard" "both shard 1/4"
"$FD" "$SW" n=9 trials=3 --csv --seed 5 --shard 2/4 > s2seed.csv
run "$FD" merge --no-manifest s1.csv s2seed.csv s3.csv s4.csv
check_status "shard of another seed" 1
check_err "shard of another seed" "come from different runs"
"$FD" "$SW" n=9 trials=4 --csv --shard 2/4 > s2par.csv
run "$FD" merge --no-manifest s1.csv s2par.csv s3.csv s4.csv
check_status "shard with another parameter" 1
run "$FD" merge --no-manifest full.csv
check_status "not a shard" 1
check_err "not a shard" "full.csv: has no '# shard i/N run ID' line after the header"
run "$FD" merge --no-manifest s1.csv s2.json
check_status "mixed formats" 1
run "$FD" merge
check_status "merge without files" 2
check_err "merge usage" "usage: flapdyn merge"
run "$FD" merge --bogus s1.csv
check_status "merge bad option" 2
run "$FD" merge --help
check_status "merge --help" 0
check_out "merge --help" "usage: flapdyn merge [-o FILE] [--no-manifest] SHARD..."
run "$FD" merge --no-manifest -o /proc/nonexistent/m.csv s1.csv s2.csv s3.csv s4.csv
check_status "merge to an unwritable file" 1
check_err "merge names the file" "cannot write '/proc/nonexistent/m.csv'"
run "$FD" merge -o
check_status "merge -o without a file" 2
run "$FD" merge nonexistent.csv
check_status "merge of a missing file" 1
check_err "merge names the missing file" "nonexistent.csv"

# ---- manifest: reproduces the run
run "$FD" "$SW" n=5 trials=2 kmax=-0.5 --seed 7 --csv -o rep
check_status "-o run" 0
check_err "-o says what it wrote" "wrote rep/sweep.csv"
run cat rep/sweep.manifest.json
check_out "manifest version" '"flapdyn": "0.1.0"'
check_out "manifest seed" '"seed": 7'
check_out "manifest parameter" '"kmax": -0.5'
check_out "manifest default parameter" '"spread": 0.2'
check_out "manifest outputs" '"outputs": ["sweep.csv"]'
# checksums in the manifest, against coreutils sha256sum
if command -v sha256sum >/dev/null 2>&1; then
  sum=$(sha256sum rep/sweep.csv | cut -d' ' -f1)
  check_out "manifest sha256 of the output" "\"sweep.csv\": \"$sum\""
  sum=$(sha256sum "$SW" | cut -d' ' -f1)
  check_out "manifest sha256 of the script" "\"script_sha256\": \"$sum\""
fi
cmd=$(sed -n 's/^  "command": "\(.*\)",$/\1/p' rep/sweep.manifest.json)
mv rep rep.first
(PATH=$(dirname "$FD"):$PATH; export PATH; sh -c "$cmd -q")
if cmp -s rep/sweep.csv rep.first/sweep.csv; then ok; else bad "manifest command '$cmd' did not reproduce the result"; fi
ls -A rep > ls.txt
if [ "$(cat ls.txt)" = "$(printf 'sweep.csv\nsweep.manifest.json')" ]; then ok; else bad "stray files in -o dir: $(cat ls.txt)"; fi
# the seed matters; the same seed gives the same numbers
"$FD" "$SW" n=2 trials=3 --seed 1 --csv > a1.csv
"$FD" "$SW" n=2 trials=3 --seed 1 --csv > a2.csv
"$FD" "$SW" n=2 trials=3 --seed 2 --csv > b.csv
if cmp -s a1.csv a2.csv && ! cmp -s a1.csv b.csv; then ok; else bad "seed: same seed must repeat, another must differ"; fi
# -o into an unwritable place is an error, not a half-written result
run "$FD" "$SW" --quick --csv -o /proc/nonexistent/x
check_status "unwritable -o" 1
check_err "unwritable -o named" "/proc/nonexistent/x"

# ---- progress: nothing when stderr is not a terminal, nothing with -q
run "$FD" "$SW" --quick --csv
if [ -s "$ERR" ]; then bad "stderr not empty without a terminal: $(cat "$ERR")"; else ok; fi
FLAPDYN_PROGRESS=always; export FLAPDYN_PROGRESS
# in a log: nothing for a short loop, lines for a long one (busy 0.9 s of CPU)
run "$FD" "$SW" --quick --csv
if [ -s "$ERR" ]; then bad "a short loop logged progress: $(cat "$ERR")"; else ok; fi
cat > long.lua <<'EOF'
local bar = flapdyn.progress("wait", 3)
for _ = 1, 3 do local t = os.clock(); while os.clock() - t < 0.3 do end; bar:step() end
bar:done()
EOF
run "$FD" long.lua
check_err "forced progress in a log: lines" "wait: 100% 3/3 "
check_err "progress has a time estimate" "left"
check_no_out "progress is not on stdout" "left"
# on a terminal (a pty from script(1)): a bar redrawn with CR, cleared at the end
if command -v script >/dev/null 2>&1; then
  script -qec "$FD $SW --quick --csv" /dev/null > tty.out 2>&1
  if grep -q 'sweep \[#' tty.out && grep -q "$(printf '\r')" tty.out; then ok; else bad "no bar on a terminal: $(head -c 300 tty.out | od -c | head -5)"; fi
  script -qec "$FD $SW --quick --csv -q" /dev/null > tty.out 2>&1
  if grep -q 'sweep \[' tty.out; then bad "-q drew a bar on a terminal"; else ok; fi
fi
run "$FD" "$SW" --quick --csv -q
if [ -s "$ERR" ]; then bad "script -q still drew: $(cat "$ERR")"; else ok; fi
run "$FD" -q "$SW" --quick --csv
if [ -s "$ERR" ]; then bad "flapdyn -q still drew: $(cat "$ERR")"; else ok; fi
run "$FD" -q -e 'print(flapdyn.quiet, flapdyn.progress_enabled())'
check_out "flapdyn -q sets flapdyn.quiet" "true	false"
run "$FD" -e 'local a = flapdyn.progress_enabled(); flapdyn.quiet = true; local b = flapdyn.progress_enabled(); flapdyn.quiet = nil; print(a, b, flapdyn.progress_enabled(), flapdyn.quiet, rawget(flapdyn, "quiet"))'
check_out "flapdyn.quiet = true / nil reaches the binding" "true	false	true	nil	nil"
unset FLAPDYN_PROGRESS
cd - >/dev/null || exit 1
finish test_batch
