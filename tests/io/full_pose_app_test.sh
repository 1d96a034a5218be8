#!/usr/bin/env bash
# wirepose_estimate --full_pose_from_cables end to end: $1 = bin dir, $2 = source root.
#
# The simulator's advance on a 5 deg gradient falling along +x (paper error
# model, 5 Hz hold) with the ten-cable 3-D layout: every row trusted, the
# full-pose columns written with attitude "cables", and z, roll, pitch within
# 5 of their reported sigmas of the simulator's truth on every trusted row.
# The same readings without the flag: no full-pose columns (planar, as before).
# ic9254_six_in.json (every attachment at one height): every row invalid and
# the summary names the weak direction.
set -u
BIN="$1"
SRC="$2"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
FAILS=0
fail() { echo "FAIL: $*" >&2; FAILS=$((FAILS + 1)); }
for app in wirepose_simulate wirepose_estimate; do
  [ -x "$BIN/$app" ] || { echo "FAIL: $BIN/$app not built" >&2; exit 1; }
done
TEN="$SRC/data/layouts/ic9254_ten_3d.json"
SIX="$SRC/data/layouts/ic9254_six_in.json"
"$BIN/wirepose_simulate" --layout="$TEN" --maneuver=advance --rate_hz=5 --seed=4 --seam=gradient \
  --seam_slope_deg=5 --readings="$WORK/r.csv" --truth="$WORK/t.csv" 2>/dev/null ||
  fail "simulate ten_3d"
"$BIN/wirepose_estimate" --layout="$TEN" --readings="$WORK/r.csv" --poses="$WORK/p.csv" \
  --full_pose_from_cables 2>"$WORK/err.txt" || fail "estimate --full_pose_from_cables: $(cat "$WORK/err.txt")"
grep -q "rows with the full pose fitted to the cables alone" "$WORK/err.txt" || fail "summary: no full-pose line"
# Columns by name, the truth joined by row (one row out per row in).
awk -F, 'NR == FNR { if (FNR == 1) { for (i = 1; i <= NF; ++i) tc[$i] = i; next }
                     tz[FNR] = $tc["z"]; tr[FNR] = $tc["roll_deg"]; tp[FNR] = $tc["pitch_deg"]; next }
  FNR == 1 { for (i = 1; i <= NF; ++i) c[$i] = i;
             if (!("attitude" in c) || !("sigma_z" in c)) { print "no full-pose columns"; bad = 1; exit } next }
  { ++rows
    if ($c["attitude"] != "cables") { print "row " FNR ": attitude " $c["attitude"]; ++bad }
    if ($c["status"] != "ok" && $c["status"] != "excluded") { print "row " FNR ": status " $c["status"]; ++bad; next }
    dz = $c["z"] - tz[FNR]; dr = $c["roll_deg"] - tr[FNR]; dp = $c["pitch_deg"] - tp[FNR]
    if (dz * dz > 25 * $c["sigma_z"] ^ 2 || dr * dr > 25 * $c["sigma_roll_deg"] ^ 2 ||
        dp * dp > 25 * $c["sigma_pitch_deg"] ^ 2) { print "row " FNR ": beyond 5 sigma"; ++bad } }
  END { if (rows < 500) { print "only " rows " rows"; ++bad } exit bad > 0 }' \
  "$WORK/t.csv" "$WORK/p.csv" >"$WORK/check.txt" || fail "ten_3d full pose: $(head -3 "$WORK/check.txt")"
"$BIN/wirepose_estimate" --layout="$TEN" --readings="$WORK/r.csv" --poses="$WORK/planar.csv" \
  2>/dev/null || fail "estimate planar"
head -1 "$WORK/planar.csv" | grep -q "attitude" && fail "planar run wrote full-pose columns"
"$BIN/wirepose_simulate" --layout="$SIX" --maneuver=advance --rate_hz=5 --seed=4 --seam=gradient \
  --seam_slope_deg=5 --readings="$WORK/r6.csv" --truth="$WORK/t6.csv" 2>/dev/null || fail "simulate six_in"
"$BIN/wirepose_estimate" --layout="$SIX" --readings="$WORK/r6.csv" --poses="$WORK/p6.csv" \
  --full_pose_from_cables 2>"$WORK/err6.txt" || fail "estimate six_in"
grep -q " 0 ok, 0 excluded, 0 alarm, [0-9]* invalid" "$WORK/err6.txt" || fail "six_in: not all invalid: $(tail -1 "$WORK/err6.txt")"
grep -q "full pose not identifiable: .*weak direction" "$WORK/err6.txt" || fail "six_in: no reason: $(cat "$WORK/err6.txt")"
[ "$FAILS" -eq 0 ] || exit 1
echo "full_pose_app_test: ok"
