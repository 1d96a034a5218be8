#!/usr/bin/env bash
# Shell test of wirepose_layout: $1 = bin dir, $2 = source root.
# A short search on the reference problem writes a layout file and an SVG
# report, and its last stdout line has exactly the FORMATS/issue 6 shape
# `worst_position_ft=X worst_heading_deg=Y`; bad input gives one error line on
# stderr, a non-zero exit and no output file.
set -u
bin="$1"
src="$2"
app="$bin/wirepose_layout"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$app" --help > "$tmp/help.txt" 2>&1 || fail "--help exited non-zero"
grep -q -- "--problem" "$tmp/help.txt" || fail "--help does not list --problem"

# 800 evaluations reach a worst score just above 1 on the reference problem
# (targets 0.10 ft / 0.5 deg): the target is missed, exit status 2, one line on
# stderr says so, and the best layout and its report are still written.
"$app" --problem="$src/data/layout_problems/ic9254_reference.json" --out="$tmp/L.json" \
  --report="$tmp/R.svg" --seed=3 --max_evals=800 --search_poses=10 --dense_poses=100 \
  --mc_draws=5 --estimator_draws=0 > "$tmp/out.txt" 2> "$tmp/err.txt"
rc=$?
[ "$rc" = 2 ] || fail "target missed: exit $rc, expected 2: $(tail -n 2 "$tmp/err.txt")"
[ "$(grep -c 'target missed' "$tmp/err.txt")" = 1 ] || fail "no one-line 'target missed': $(cat "$tmp/err.txt")"
grep -q 'target missed: worst score 1\.[0-9]* > 1 (position bound [0-9.]* ft against the target 0.1 ft, heading bound [0-9.]* deg against 0.5 deg)' \
  "$tmp/err.txt" || fail "target-missed line: $(grep 'target missed' "$tmp/err.txt")"
grep -q 'position_ft=' "$tmp/out.txt" || fail "lengths without their unit: $(cat "$tmp/out.txt")"
# The same search against targets it meets (0.2 ft, 1 deg): exit 0.
sed 's/"target_position": 0.10, "target_heading_deg": 0.5/"target_position": 0.2, "target_heading_deg": 1.0/' \
  "$src/data/layout_problems/ic9254_reference.json" > "$tmp/loose.json"
grep -q '"target_position": 0.2' "$tmp/loose.json" || fail "test problem not edited"
"$app" --problem="$tmp/loose.json" --out="$tmp/L2.json" --seed=3 --max_evals=800 \
  --search_poses=10 --dense_poses=100 --verify=false > /dev/null 2> "$tmp/err2.txt" \
  || fail "targets met: exit non-zero: $(tail -n 2 "$tmp/err2.txt")"
grep -q 'target missed' "$tmp/err2.txt" && fail "targets met but 'target missed' said"
last="$(tail -n 1 "$tmp/out.txt")"
echo "$last" | grep -Eq '^worst_position_ft=[0-9]+\.[0-9]+ worst_heading_deg=[0-9]+\.[0-9]+$' \
  || fail "last line: '$last'"
grep -q "evaluations=" "$tmp/err.txt" || fail "no progress on stderr"
[ -s "$tmp/L.json" ] || fail "no layout written"
grep -q '"anchors"' "$tmp/L.json" || fail "layout file has no anchors"
grep -q '"transducers"' "$tmp/L.json" || fail "layout file has no transducers"
grep -q '<svg' "$tmp/R.svg" || fail "no SVG report"
grep -q 'optimised' "$tmp/R.svg" || fail "report has no optimised table column"
# The optimised worst position beats the nominal 0.26 ft (issue 6).
pos="$(echo "$last" | sed -E 's/^worst_position_ft=([0-9.]+) .*/\1/')"
awk -v p="$pos" 'BEGIN { exit !(p < 0.26) }' || fail "worst position $pos not below nominal"

# Bad inputs: one line on stderr, non-zero exit, nothing written.
"$app" --out="$tmp/x.json" > /dev/null 2> "$tmp/e1.txt" && fail "missing --problem accepted"
[ "$(wc -l < "$tmp/e1.txt")" -eq 1 ] || fail "error is not one line: $(cat "$tmp/e1.txt")"
echo '{"name": "x"}' > "$tmp/bad.json"
"$app" --problem="$tmp/bad.json" --out="$tmp/x.json" > /dev/null 2> "$tmp/e2.txt" \
  && fail "bad problem accepted"
grep -q "bad.json: mine: missing" "$tmp/e2.txt" || fail "error does not name the key: $(cat "$tmp/e2.txt")"
[ ! -e "$tmp/x.json" ] || fail "output written on error"
"$app" --problem="$tmp/nonexistent.json" --out="$tmp/x.json" > /dev/null 2>&1 \
  && fail "missing problem file accepted"
echo "PASS"
