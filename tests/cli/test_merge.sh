# tests/cli/test_merge.sh: flapdyn merge verifies every shard, -o sets and
# merge -o outputs are committed as sets, string cells keep their type
# (issue 13 items 4, 5, 6 and 8; the issue's reproductions, one by one).
. tests/cli/setup.sh
SW=$(pwd)/scripts/sweep_example.lua
cd "$TMP" || exit 1
# 300 rows (n=60 gains x 5 trials) in 3 shards: with -o (manifests) and to stdout
for i in 1 2 3; do
  "$FD" "$SW" n=60 -q -o sh --csv --shard $i/3 || bad "shard $i/3 -o"
  "$FD" "$SW" n=60 --csv --shard $i/3 > p$i.csv || bad "shard $i/3 > p$i.csv"
done
"$FD" "$SW" n=60 --csv > full.csv
run "$FD" merge sh/sweep.shard-*-of-3.csv
check_status "intact shards merge" 0
if cmp -s "$OUT" full.csv; then ok; else bad "merge of intact shards differs from one run"; fi
[ "$(grep -c '^[0-9]' full.csv)" -eq 300 ] && ok || bad "full.csv has 300 rows"

# ---- 4. a shard cut mid-row (the issue: 250 of 300 rows, rc 0)
cp -r sh cut; f=cut/sweep.shard-2-of-3.csv
head -c $(( $(wc -c < $f) - 7 )) $f > x && mv x $f
for flag in "" --no-manifest; do
  run "$FD" merge $flag cut/sweep.shard-*-of-3.csv
  check_status "shard cut mid-row refused $flag" 1
  check_err "cut mid-row says so $flag" "cut/sweep.shard-2-of-3.csv: does not end in a newline: cut short"
  [ -s "$OUT" ] && bad "cut mid-row: something written to stdout" || ok
done
# cut at a row boundary: only the manifest (row count, SHA-256) can tell
cp -r sh cutrow; f=cutrow/sweep.shard-2-of-3.csv
head -n -3 $f > x && mv x $f
run "$FD" merge cutrow/sweep.shard-*-of-3.csv
check_status "shard missing its last rows refused" 1
check_err "missing rows: SHA-256 named" "cutrow/sweep.shard-2-of-3.csv: SHA-256 "
check_err "missing rows: against its manifest" "(damaged, cut short or from another run)"

# ---- 4. a row with one field too few or too many (6 columns here)
sed '10s/,[^,]*$//' p2.csv > few.csv
run "$FD" merge --no-manifest p1.csv few.csv p3.csv
check_status "row with 5 of 6 fields refused" 1
check_err "row with 5 of 6 fields named" "few.csv: row 7 (record 10) has 5 fields, expected 6 (damaged or cut short)"
sed '10s/$/,1/' p2.csv > many.csv
run "$FD" merge --no-manifest p1.csv many.csv p3.csv
check_status "row with 7 of 6 fields refused" 1
check_err "row with 7 of 6 fields named" "many.csv: row 7 (record 10) has 7 fields, expected 6"
sed '10s/^[0-9]*,/abc,/' p2.csv > junk.csv
run "$FD" merge --no-manifest p1.csv junk.csv p3.csv
check_status "unquoted text cell refused" 1
check_err "unquoted text cell named" "junk.csv: row 7 (record 10), column 1 (item): 'abc' is not a number, quoted string, true/false or empty"

# the same in JSON shards: a row of 5 of 6 fields, a file cut short
for i in 1 2 3; do "$FD" "$SW" n=60 --json --shard $i/3 > j$i.json; done
sed '12s/, true\]/]/' j2.json > jfew.json
run "$FD" merge --no-manifest j1.json jfew.json j3.json
check_status "JSON row with 5 of 6 fields refused" 1
check_err "JSON row named" "jfew.json: row 5 has 5 fields, expected 6"
head -c 3000 j2.json > jcut.json
run "$FD" merge --no-manifest j1.json jcut.json j3.json
check_status "JSON shard cut short refused" 1; check_err "JSON cut short named" "jcut.json: flapdyn.json_decode: expected"
run "$FD" merge --no-manifest j1.json j2.json j3.json
check_status "intact JSON shards merge" 0

# ---- 4. each shard against its manifest: SHA-256, rows, shard index
cp -r sh digit; f=digit/sweep.shard-3-of-3.csv
sed '20s/1/2/' $f > x && mv x $f
run "$FD" merge --no-manifest digit/sweep.shard-*-of-3.csv
check_status "changed digit: a manifest present is checked even with --no-manifest" 1
check_err "changed digit: SHA-256" "digit/sweep.shard-3-of-3.csv: SHA-256"
cp -r sh rows; m=rows/sweep.shard-1-of-3.manifest.json
sed 's/"rows": 100,/"rows": 99,/' $m > x && mv x $m
run "$FD" merge rows/sweep.shard-*-of-3.csv
check_status "row count against the manifest" 1
check_err "row count named" "rows/sweep.shard-1-of-3.csv: 100 rows, but its manifest says 99"
run "$FD" merge p1.csv p2.csv p3.csv
check_status "shards without manifests need --no-manifest" 1
check_err "no manifest named" "p1.csv: no manifest (p1.manifest.json) to verify it against"
run "$FD" merge --no-manifest p1.csv p2.csv p3.csv
check_status "--no-manifest accepts stdout shards" 0
if cmp -s "$OUT" full.csv; then ok; else bad "--no-manifest merge differs from one run"; fi

# ---- 4. forged shard headers: 1/50000000 (grew to 4.9 GB) and 1/99999999999999999999
sed 's|^# shard 1/3 run|# shard 1/50000000 run|' p1.csv > forged.csv
# 1 GB of address space and 20 s of CPU (no -v limit under ASan, which maps terabytes)
case $FD in *asan*) vm=unlimited ;; *) vm=1000000 ;; esac
( ulimit -v $vm; ulimit -t 20; "$FD" merge --no-manifest forged.csv > "$OUT" 2> "$ERR" ); ST=$?
check_status "forged 1/50000000 refused" 1
check_err "forged 1/50000000: the first missing named" "missing shard(s) 2/50000000, 3/50000000,"
check_err "forged 1/50000000: the rest counted" "and 49999989 more"
[ "$(wc -c < "$ERR")" -lt 1000 ] && ok || bad "forged 1/50000000: message of $(wc -c < "$ERR") bytes"
sed 's|^# shard 1/3 run|# shard 1/99999999999999999999 run|' p1.csv > huge.csv
run "$FD" merge --no-manifest huge.csv
check_status "forged 1/99999999999999999999 refused" 1
check_err "huge index named" "huge.csv: shard 1/99999999999999999999 is out of range (expected i/N with 1 <= i <= N <= 1000000000)"
check_no_err "huge index: no Lua error" "attempt to compare"
sed 's|^# shard 1/3 run|# shard 0/3 run|' p1.csv > zero.csv
run "$FD" merge --no-manifest zero.csv p2.csv p3.csv
check_status "shard 0/3 refused" 1
check_err "shard 0/3 named" "zero.csv: shard 0/3 is out of range"
"$FD" "$SW" n=60 --json --shard 1/3 | sed 's/"n": 3/"n": 99999999999999999999/' > huge.json
run "$FD" merge --no-manifest huge.json
check_status "forged JSON shard count refused" 1
check_err "forged JSON shard count named" "is out of range (expected i/N"

# ---- 4. run ids: stripped, from stdin, duplicated
sed 's|^\(# shard [0-9]*/[0-9]*\) run [0-9a-f]*$|\1|' p2.csv > norun.csv
run "$FD" merge --no-manifest p1.csv norun.csv p3.csv
check_status "shard without a run id refused" 1
check_err "no run id named" "norun.csv: shard 2/3 has no run id (# shard i/N run ID)"
cat > a.lua <<'EOF'
local p = flapdyn.params {}
local rows = {}
local lo, hi = flapdyn.shard_range(p, 4)
for i = lo, hi do rows[#rows + 1] = {i, i * i} end
flapdyn.emit(p, {name = "sq", columns = {"i", "sq"}, rows = rows})
EOF
{ cat a.lua; echo "-- another script"; } > b.lua
"$FD" - --csv --shard 1/2 < a.lua > sa1.csv
"$FD" - --csv --shard 2/2 < b.lua > sb2.csv
run "$FD" merge --no-manifest sa1.csv sb2.csv
check_status "two scripts from stdin are two runs" 1
check_err "two scripts from stdin named" "sa1.csv and sb2.csv come from different runs"
"$FD" - --csv --shard 2/2 < a.lua > sa2.csv
"$FD" - --csv < a.lua > sa.csv
run "$FD" merge --no-manifest sa1.csv sa2.csv
check_status "one script from stdin is one run" 0
if cmp -s "$OUT" sa.csv; then ok; else bad "stdin shards merged differ from the stdin run"; fi
"$FD" a.lua --csv --shard 2/2 > fa2.csv
run "$FD" merge --no-manifest sa1.csv fa2.csv
check_status "the same text from a file and from stdin is one run" 0
cp p1.csv p1again.csv
run "$FD" merge --no-manifest p1.csv p1again.csv p2.csv p3.csv
check_status "a shard given twice (two names) refused" 1
check_err "duplicate named" "p1.csv and p1again.csv are both shard 1/3"

# ---- 4. --shard for a script that never calls shard_range
printf '%s\n' 'local p = flapdyn.params {}' \
  'flapdyn.emit(p, {name = "all", columns = {"i"}, rows = {{1}, {2}}})' > nosplit.lua
run "$FD" nosplit.lua --csv --shard 1/2
check_status "--shard without shard_range refused" 1
check_err "--shard without shard_range says why" "flapdyn.emit: --shard 1/2 given, but nosplit.lua never called flapdyn.shard_range(p, n): it cannot be split into shards (run it without --shard)"
[ -s "$OUT" ] && bad "--shard without shard_range wrote rows" || ok
run "$FD" nosplit.lua --csv
check_status "the same script without --shard" 0

# ---- 5. merge -o: one manifest per output file, its failure not ignored
for i in 1 2 3; do "$FD" "$SW" n=60 -q -o shj --json --shard $i/3 || bad "json shard $i"; done
mkdir mo
run "$FD" merge -o mo/sweep.csv sh/sweep.shard-*-of-3.csv; check_status "merge -o sweep.csv" 0
run "$FD" merge -o mo/sweep.json shj/sweep.shard-*-of-3.json; check_status "merge -o sweep.json" 0
[ -f mo/sweep.csv.manifest.json ] && [ -f mo/sweep.json.manifest.json ] && [ ! -e mo/sweep.manifest.json ] &&
  ok || bad "merge -o: one manifest per output ($(ls mo | tr '\n' ' '))"
for f in sweep.csv sweep.json; do
  sum=$(sha256sum mo/$f | cut -d' ' -f1)
  if grep -q "\"$f\": \"$sum\"" mo/$f.manifest.json; then ok; else bad "mo/$f.manifest.json lacks $f's SHA-256"; fi
  grep -q "\"outputs\": \[\"$f\"\]" mo/$f.manifest.json && ok || bad "mo/$f.manifest.json: outputs"
  grep -q '"verified": "every shard against its manifest"' mo/$f.manifest.json && ok || bad "$f: verified"
  run "$FD" -e "print(#flapdyn.read_result('mo/$f').rows)"
  check_status "read_result mo/$f against its manifest" 0; check_out "read_result mo/$f rows" "300"
done
cp mo/sweep.csv keep.csv; sed '5s/1/2/' mo/sweep.csv > x && mv x mo/sweep.csv
run "$FD" -e "flapdyn.read_result('mo/sweep.csv')"
check_status "read_result refuses a changed merged file" 1
check_err "changed merged file named" "mo/sweep.csv: SHA-256"
# an -o run of the same name replaces the set: the old CSV is no longer in it
cp -r sh again; "$FD" "$SW" n=60 -q -o again --json --shard 1/3
run "$FD" merge again/sweep.shard-*-of-3.csv
check_status "a CSV its manifest no longer lists is refused" 1
check_err "unlisted CSV named" "again/sweep.shard-1-of-3.csv: its manifest 'again/sweep.shard-1-of-3.manifest.json' does not list 'sweep.shard-1-of-3.csv'"
# the manifest cannot be written (a directory in its place): rc 1, FILE untouched
mkdir -p bad/m.csv.manifest.json; echo old > bad/m.csv
run "$FD" merge -o bad/m.csv sh/sweep.shard-*-of-3.csv
check_status "merge -o with an unwritable manifest fails" 1
check_err "unwritable manifest named" "flapdyn merge: cannot write 'bad/m.csv.manifest.json'"
[ "$(cat bad/m.csv)" = old ] && ok || bad "merge -o replaced FILE although its manifest failed"
[ -z "$(ls bad | grep tmp)" ] && ok || bad "merge -o left temporaries: $(ls bad)"

# ---- 6. a kill between the files of one -o run: the old set or the new set
sums() { (cd "$1" && sha256sum sweep.csv sweep.json | cut -c1-64 | tr '\n' ' '); }
"$FD" "$SW" n=3 -q -o new --csv --json; NEW=$(sums new)
"$FD" "$SW" n=2 -q -o old --csv --json; OLD=$(sums old)
[ "$NEW" != "$OLD" ] && ok || bad "old and new sets differ"
for sig in KILL TERM; do
  for k in 1 2 3 4; do
    rm -rf d; cp -r old d
    FLAPDYN_TEST_KILL_SIG=$sig FLAPDYN_TEST_KILL_AT=$k "$FD" "$SW" n=3 -q -o d --csv --json 2>/dev/null; st=$?
    [ $st -eq $([ $sig = KILL ] && echo 137 || echo 143) ] && ok || bad "kill $sig at step $k: status $st"
    if [ $sig = TERM ]; then
      # a signal flapdyn handles: the set is finished (or left) before it exits
      s=$(sums d)
      [ "$s" = "$OLD" ] || [ "$s" = "$NEW" ] && ok || bad "SIGTERM at step $k: a mix of old and new files"
      [ $k -eq 1 ] && [ "$s" != "$OLD" ] && bad "SIGTERM at step 1: not the old set"
      [ $k -ge 2 ] && [ "$s" != "$NEW" ] && bad "SIGTERM at step $k: not the new set"
      ls d | grep -q tmp && bad "SIGTERM at step $k left temporaries: $(ls d)" || ok
      grep -q committing d/sweep.manifest.json && bad "SIGTERM at step $k: manifest marked committing" || ok
    fi
    # every reader sees one set: read_result finishes a set stopped mid-way
    run "$FD" -e 'local a, b = flapdyn.read_result("d/sweep.csv"), flapdyn.read_result("d/sweep.json")
      print(#a.rows, #b.rows)'
    check_status "read_result after $sig at step $k" 0
    s=$(sums d)
    [ "$s" = "$OLD" ] || [ "$s" = "$NEW" ] && ok || bad "$sig at step $k: a mix of old and new after reading"
    if [ $k -ge 2 ]; then want="15	15"; [ "$s" = "$NEW" ] || bad "$sig at step $k: not the new set"
    else want="10	10"; [ "$s" = "$OLD" ] || bad "$sig at step $k: not the old set"; fi
    check_out "$sig at step $k: rows of one set" "$want"
    grep -q committing d/sweep.manifest.json && bad "$sig at step $k: still committing after reading" || ok
  done
done
# merge -o killed between its file and its manifest: merge and read_result finish it
rm -f mo/m.csv*
FLAPDYN_TEST_KILL_AT=3 "$FD" merge -o mo/m.csv sh/sweep.shard-*-of-3.csv 2>/dev/null
grep -q committing mo/m.csv.manifest.json && ok || bad "merge -o killed at step 3: manifest not marked"
run "$FD" -e "print(#flapdyn.read_result('mo/m.csv').rows)"
check_status "read_result finishes the merge -o set" 0
if cmp -s mo/m.csv full.csv; then ok; else bad "merge -o set finished: differs from one run"; fi
# a committing manifest whose temporaries are gone: refused, not read as a result
rm -rf d; cp -r old d
FLAPDYN_TEST_KILL_AT=3 "$FD" "$SW" n=3 -q -o d --csv --json 2>/dev/null
rm -f d/sweep.json.tmp-*
run "$FD" -e 'flapdyn.read_result("d/sweep.json")'
check_status "a set that cannot be finished is refused" 1
check_err "cannot finish named" "cannot finish the interrupted set of 'd/sweep.manifest.json'"

# a rename that fails after the mark (a directory in the JSON's place): rc 1,
# and the set, left marked committing, is refused rather than read as a mix
rm -rf d; cp -r old d; rm d/sweep.json; mkdir d/sweep.json
run "$FD" "$SW" n=3 -q -o d --csv --json
check_status "a rename that fails after the mark" 1
check_err "failed rename named" "flapdyn.emit: cannot write 'd/sweep.json': Is a directory (the set is left marked committing)"
run "$FD" -e 'flapdyn.read_result("d/sweep.csv")'
check_status "a set left committing is refused" 1
check_err "set left committing named" "d/sweep.csv: cannot finish the interrupted set of 'd/sweep.manifest.json': 'd/sweep.json': Is a directory"

# ---- 8. string cells "1", "nan", "true", "" stay strings; extra cells are not dropped
cat > cells.lua <<'EOF'
local p = flapdyn.params {}
flapdyn.emit(p, {name = "cells", columns = {"s", "x"}, rows = {{"1", 1}, {"nan", 0/0}, {"true", true}, {"", nil}}})
EOF
run "$FD" cells.lua --csv; check_status "string cells --csv" 0
check_out "string cells quoted" '"1",1'
check_out "\"nan\" quoted" '"nan",nan'
check_out "\"true\" quoted" '"true",true'
check_out "\"\" quoted" '"",'
"$FD" cells.lua -q -o c --csv
run "$FD" -e 'local r = flapdyn.read_result("c/cells.csv")
  for _, row in ipairs(r.rows) do io.write(math.type(row[1]) or type(row[1]), ":", tostring(row[1]), " ", type(row[2]), "\n") end'
check_status "read_result of string cells" 0
check_out "\"1\" reads back as a string" "string:1 number"
check_out "\"nan\" reads back as a string" "string:nan number"
check_out "\"true\" reads back as a string" "string:true boolean"
check_out "\"\" reads back as a string" "string: nil"
printf '%s\n' 'local p = flapdyn.params {}' \
  'flapdyn.emit(p, {name = "x", columns = {"a", "b"}, rows = {{1, 2, 3}}})' > extra.lua
run "$FD" extra.lua --csv
check_status "an extra cell is refused, not dropped" 1
check_err "extra cell named" "flapdyn.emit: rows[1][3] is an extra cell (3): the result has 2 columns"
printf 'a,b\n1,2,3\n' > extra.csv
run "$FD" -e 'flapdyn.read_result("extra.csv")'
check_status "read_result refuses an extra cell" 1
check_err "read_result names the extra cell" "extra.csv: row 1 (record 2) has 3 fields, expected 2: an extra cell in column 3 ('3')"
finish merge
