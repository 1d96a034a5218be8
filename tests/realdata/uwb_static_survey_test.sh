#!/usr/bin/env bash
# scripts/uwb_static_survey: the shipped static survey (data/uwb_static_0814)
# converted to readings and truth, and malformed inputs refused.
#
# What it asserts, and where each number comes from:
#  - 30 poses x 40 rows (data/uwb_static_0814/README.md), the FORMATS.md
#    readings header in the layout's transducer order, every range as the raw
#    file prints it (compared field by field with the raw rows);
#  - each row's truth is its pose's line of poses.csv, with z = --z;
#  - each pose starts 10 s after the previous pose's last row (the
#    converter's stated gap) and keeps its counters' spacing;
#  - a bad table, a short row, a non-number, a negative range, a counter going
#    back, a blank line, a pose listed twice or not a whole number, a missing
#    file, an unwritable output: exit 2, one line naming the file, no output
#    left (not even the other file).
# Usage: bash uwb_static_survey_test.sh <bin_dir> <source_root>
set -uo pipefail
SRC="$2"
SURVEY="$SRC/data/uwb_static_0814"
CONVERT=(python3 "$SRC/scripts/uwb_static_survey")
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
fail() {
  echo "FAIL: $*" >&2
  exit 1
}

"${CONVERT[@]}" --z=0.97 "$SURVEY" "$TMP/r.csv" "$TMP/t.csv" 2>"$TMP/err" ||
  fail "conversion failed: $(cat "$TMP/err")"
grep -q "30 poses, 1200 rows" "$TMP/err" || fail "summary: $(cat "$TMP/err")"
WANT_HEADER="t$(for a in 0 1 2 3 4 5 6 7; do for t in 0 1 2; do printf ',a%dt%d' $a $t; done; done)"
[ "$(head -n 1 "$TMP/r.csv")" = "$WANT_HEADER" ] || fail "readings header: $(head -n 1 "$TMP/r.csv")"
# The layout's ids in the same order (data/layouts/uwb_planar_rbl.json).
LAYOUT_IDS="$(grep -o '"id": "a[0-7]t[0-2]"' "$SRC/data/layouts/uwb_planar_rbl.json" | cut -d'"' -f4 | paste -sd,)"
[ "t,$LAYOUT_IDS" = "$WANT_HEADER" ] || fail "layout order: $LAYOUT_IDS"
[ "$(head -n 1 "$TMP/t.csv")" = "t,x,y,heading_deg,z" ] || fail "truth header: $(head -n 1 "$TMP/t.csv")"
[ "$(($(wc -l <"$TMP/r.csv") - 1))" = 1200 ] || fail "readings rows"
[ "$(($(wc -l <"$TMP/t.csv") - 1))" = 1200 ] || fail "truth rows"

# Every range field, in order, against the raw files (trailing empty fields
# dropped), and every truth row against poses.csv.
tail -n +2 "$SURVEY/poses.csv" | while IFS=, read -r pose deg yaw x y; do
  for k in $(seq 1 40); do echo "$x,$y,$yaw,0.970000"; done
  cut -d, -f3-26 "$SURVEY/raw/pos${pose}_deg_${deg}.csv" >>"$TMP/want_ranges"
done >"$TMP/want_truth"
tail -n +2 "$TMP/r.csv" | cut -d, -f2- >"$TMP/got_ranges"
cmp -s "$TMP/want_ranges" "$TMP/got_ranges" || fail "ranges differ from the raw files"
tail -n +2 "$TMP/t.csv" | cut -d, -f2- >"$TMP/got_truth"
cmp -s "$TMP/want_truth" "$TMP/got_truth" || fail "truth differs from poses.csv"
# Times: pose 0 starts at 0, every other pose 10 s after the previous one's
# last row; within a pose the counter's spacing (ms).
paste -d, <(tail -n +2 "$TMP/r.csv" | cut -d, -f1) \
  <(tail -n +2 "$SURVEY/poses.csv" | while IFS=, read -r pose deg rest; do
      cut -d, -f1 "$SURVEY/raw/pos${pose}_deg_${deg}.csv"; done) |
  awk -F, '{ t = $1 + 0; c = $2 + 0; k = NR - 1; p = int(k / 40) }
    k % 40 == 0 { want = (k == 0) ? 0 : last + 10; c0 = c }
    k % 40 != 0 { want = s0 + (c - c0) / 1000 }
    k % 40 == 0 { s0 = want }
    { if (sprintf("%.3f", want) != $1) { print "row " k ": t " $1 ", want " sprintf("%.3f", want); exit 1 }; last = want }' ||
  fail "times"
[ "$(sed -n 3p "$TMP/r.csv" | cut -d, -f1)" = "0.010" ] || fail "second row not 10 ms after the first"
cmp -s <(cut -d, -f1 "$TMP/r.csv") <(cut -d, -f1 "$TMP/t.csv") || fail "readings and truth times differ"
# Without --z: no z column.
"${CONVERT[@]}" "$SURVEY" "$TMP/r2.csv" "$TMP/t2.csv" 2>/dev/null || fail "conversion without --z"
[ "$(head -n 1 "$TMP/t2.csv")" = "t,x,y,heading_deg" ] || fail "truth header without --z"

# Malformed inputs: exit 2, a message naming the file, no output written.
refused() {  # refused DIR WANT_IN_MESSAGE
  rm -f "$TMP/bad_r.csv" "$TMP/bad_t.csv"
  "${CONVERT[@]}" "$1" "$TMP/bad_r.csv" "$TMP/bad_t.csv" 2>"$TMP/bad_err"
  local rc=$?
  [ "$rc" = 2 ] || fail "$2: exit $rc, want 2"
  grep -q -- "$2" "$TMP/bad_err" || fail "message lacks '$2': $(cat "$TMP/bad_err")"
  [ "$(wc -l <"$TMP/bad_err")" = 1 ] || fail "not one line: $(cat "$TMP/bad_err")"
  [ ! -e "$TMP/bad_r.csv" ] && [ ! -e "$TMP/bad_t.csv" ] || fail "$2: output left behind"
  ls "$TMP" | grep -q 'tmp[0-9]' && fail "$2: temporary file left behind"
  return 0
}
fresh() {  # a writable copy of the survey
  rm -rf "$TMP/s"
  cp -r "$SURVEY" "$TMP/s"
}
fresh
sed -i '1s/.*/pose,deg,x,y/' "$TMP/s/poses.csv"
refused "$TMP/s" "poses.csv:1: header"
fresh
sed -i '3s/,[^,]*$/,nan/' "$TMP/s/poses.csv"
refused "$TMP/s" "poses.csv:3: y 'nan' is not finite"
fresh
sed -i '5s/,[^,]*$//' "$TMP/s/raw/pos1_deg_0.csv"
refused "$TMP/s" "pos1_deg_0.csv:5: 25 fields, want 26"
fresh
sed -i '7s/^\([^,]*,[^,]*,\)[^,]*/\1x4.85/' "$TMP/s/raw/pos1_deg_60.csv"
refused "$TMP/s" "pos1_deg_60.csv:7: a0t0 'x4.85' is not a number"
fresh
sed -i '2s/^\([^,]*,[^,]*,[^,]*,\)[^,]*/\1-1.5/' "$TMP/s/raw/pos2_deg_0.csv"
refused "$TMP/s" "pos2_deg_0.csv:2: a0t1 -1.5 is negative"
fresh
sed -i '9s/^[0-9]*/1/' "$TMP/s/raw/pos3_deg_120.csv"
refused "$TMP/s" "pos3_deg_120.csv:9: counter 1 does not increase"
fresh
rm "$TMP/s/raw/pos5_deg_300.csv"
refused "$TMP/s" "pos5_deg_300.csv: No such file"
fresh
fresh
sed -i '4s/^1,/1x,/' "$TMP/s/poses.csv"
refused "$TMP/s" "poses.csv:4: pose '1x' is not a whole number"
fresh
sed -n 2p "$TMP/s/poses.csv" >>"$TMP/s/poses.csv"
refused "$TMP/s" "poses.csv:32: pose 1 deg 0 listed twice"
fresh
sed -i '12s/.*//' "$TMP/s/raw/pos4_deg_60.csv"
refused "$TMP/s" "pos4_deg_60.csv:12: blank line"
# An unwritable truth file (its directory does not exist): the readings are
# not written either, and no temporary file is left.
fresh
rm -f "$TMP/bad_r.csv"
"${CONVERT[@]}" "$TMP/s" "$TMP/bad_r.csv" "$TMP/no_dir/t.csv" 2>"$TMP/bad_err"
[ $? = 2 ] || fail "unwritable output accepted"
grep -q "no_dir/t.csv" "$TMP/bad_err" || fail "unwritable output: $(cat "$TMP/bad_err")"
[ ! -e "$TMP/bad_r.csv" ] || fail "the readings were written though the truth failed"
ls "$TMP" | grep -q 'tmp[0-9]' && fail "temporary file left behind"
"${CONVERT[@]}" --bogus "$TMP/s" "$TMP/a.csv" "$TMP/b.csv" 2>"$TMP/bad_err"
[ $? = 2 ] && grep -q "unknown option --bogus" "$TMP/bad_err" || fail "unknown option not refused"
"${CONVERT[@]}" "$TMP/s" "$TMP/a.csv" 2>"$TMP/bad_err"
[ $? = 2 ] && grep -q "usage" "$TMP/bad_err" || fail "missing argument not refused"
[ ! -e "$TMP/a.csv" ] && [ ! -e "$TMP/b.csv" ] || fail "output written on a usage error"
echo PASS
