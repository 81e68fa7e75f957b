#!/bin/sh
# scripts/paper/table5.lua and table6.lua against the paper's Tables 5-6
# (eigenvalues to the printed digits; spec section 6: -6.99, not -7.00),
# for the typed numbers, the "paper" preset (Tables 3-4 as published) and,
# through the morphology, the "drosophila" preset (derivatives within 0.5 %
# of Tables 3-4, so eigenvalues are compared within 0.5 %).
. tests/cli/setup.sh
# check_eigs NAME ABS REL "re im;re im;...": every listed eigenvalue (im >= 0)
# is matched by a CSV row within ABS + REL*|value|, and the counts agree
check_eigs() {
  if awk -F, -v want="$4" -v abs="$2" -v rel="$3" '
    NR > 2 { im = $3 < 0 ? -$3 : $3; key = sprintf("%.6f %.6f", $2, im); if (!(key in seen)) { seen[key]; n++; re_[n] = $2; im_[n] = im } }
    END {
      m = split(want, w, ";"); if (m != n) { print "count " n " vs " m; exit 1 }
      for (i = 1; i <= m; i++) { split(w[i], e, " "); found = 0
        for (j = 1; j <= n; j++) {
          dr = re_[j] - e[1]; di = im_[j] - e[2]; if (dr < 0) dr = -dr; if (di < 0) di = -di
          if (dr <= abs + rel * (e[1] < 0 ? -e[1] : e[1]) && di <= abs + rel * e[2]) found = 1 }
        if (!found) { print "missing " w[i]; exit 1 } } }' "$OUT" >"$TMP/why"; then ok
  else bad "$1: $(cat "$TMP/why")"; fi
}
T5="-161.31 0;-21.67 0;-6.99 0;-0.46 0;-0.16 0;-0.06 0"
T6="-14.05 167.17;-77.56 343.69;-3.73 179.44"
for model in typed paper; do
  run "$FD" scripts/paper/table5.lua model=$model --csv; check_status "table5 $model" 0
  check_eigs "table5 $model" 0.005 0 "$T5"
  run "$FD" scripts/paper/table6.lua model=$model --csv; check_status "table6 $model" 0
  check_eigs "table6 $model" 0.005 0 "$T6"
done
run "$FD" scripts/paper/table5.lua model=drosophila --csv; check_status "table5 drosophila" 0
check_eigs "table5 drosophila" 0.005 0.005 "$T5"
run "$FD" scripts/paper/table6.lua model=drosophila --csv; check_status "table6 drosophila" 0
check_eigs "table6 drosophila" 0.005 0.005 "$T6"
run "$FD" scripts/paper/table5.lua; check_out "table5 text" "-161.31"; check_out "table5 text" "dominant"
run "$FD" scripts/paper/table6.lua; check_out "table6 text" "-14.05 ± 167.17i"
run "$FD" scripts/paper/table5.lua model=nosuch; check_status "table5 bad model" 2
check_err "table5 bad model" "unknown preset 'nosuch'"
run "$FD" scripts/paper/table5.lua k=abc; check_status "table5 bad k" 2
finish paper
