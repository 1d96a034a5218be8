#!/bin/bash
# wirepose_calibrate --inclinometer end to end (issue 12 item 6): a simulated
# survey on a rolling seam with known mounting offsets (1.5 and -0.8 deg, the
# simulator's inclinometer model), the offsets recovered within 4 of their
# stated standard errors, written into the layout, which the estimator then
# uses; refusals of missing columns and flags.
# Usage: bash inclinometer_app_test.sh <bin_dir> <source_root>
set -u
BIN="$1"
SRC="$2"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
L="$SRC/data/layouts/ic9254_nominal.json"
"$BIN/wirepose_simulate" --layout="$L" --maneuver=advance --seam=rolls --seam_wavelength=50 \
  --inclinometer --inclinometer_roll_offset_deg=1.5 --inclinometer_pitch_offset_deg=-0.8 \
  --readings="$TMP/r.csv" --truth="$TMP/t.csv" 2>/dev/null || fail "simulate failed"
"$BIN/wirepose_calibrate" --inclinometer --layout="$L" --readings="$TMP/r.csv" --truth="$TMP/t.csv" \
  --out="$TMP/cal.json" > "$TMP/out.txt" 2> "$TMP/err.txt" || fail "calibrate failed: $(cat "$TMP/err.txt")"
line="$(grep '^inclinometer from' "$TMP/out.txt")" || fail "no result line: $(cat "$TMP/out.txt")"
read -r roll roll_se pitch pitch_se < <(echo "$line" | sed -E \
  's/.*roll offset ([-0-9.]+) \+\/- ([0-9.]+) deg.*pitch offset ([-0-9.]+) \+\/- ([0-9.]+) deg.*/\1 \2 \3 \4/')
awk -v r="$roll" -v rs="$roll_se" -v p="$pitch" -v ps="$pitch_se" 'BEGIN {
  if (rs <= 0 || ps <= 0 || rs > 0.05 || ps > 0.05) exit 1;
  if ((r - 1.5) > 4 * rs || (1.5 - r) > 4 * rs) exit 1;
  if ((p + 0.8) > 4 * ps || (-0.8 - p) > 4 * ps) exit 1 }' ||
  fail "offsets $roll +/- $roll_se, $pitch +/- $pitch_se not within 4 standard errors of 1.5, -0.8"
grep -q '"inclinometer": {"sigma_deg"' "$TMP/cal.json" || fail "no inclinometer in the layout written"
# The calibrated layout reads the survey's readings (the columns are declared now).
"$BIN/wirepose_estimate" --layout="$TMP/cal.json" --readings="$TMP/r.csv" --poses="$TMP/p.csv" \
  2> "$TMP/est.txt" || fail "estimate with the calibrated layout failed: $(cat "$TMP/est.txt")"
head -1 "$TMP/p.csv" | grep -q 'roll_deg,pitch_deg' || fail "no full-pose columns"
# Refusals: truth without attitude, readings without the columns, missing flags.
cut -d, -f1-4 "$TMP/t.csv" > "$TMP/t_planar.csv"
"$BIN/wirepose_calibrate" --inclinometer --layout="$L" --readings="$TMP/r.csv" \
  --truth="$TMP/t_planar.csv" --out="$TMP/x.json" > /dev/null 2> "$TMP/err.txt" && fail "planar truth accepted"
grep -q 'roll_deg' "$TMP/err.txt" || fail "unclear message: $(cat "$TMP/err.txt")"
[ ! -e "$TMP/x.json" ] || fail "an output written on failure"
"$BIN/wirepose_calibrate" --inclinometer --layout="$L" --readings="$TMP/r.csv" --out="$TMP/x.json" \
  > /dev/null 2> "$TMP/err.txt" && fail "missing --truth accepted"
grep -q -- '--truth' "$TMP/err.txt" || fail "unclear message: $(cat "$TMP/err.txt")"
echo "ok: offsets $roll +/- $roll_se, $pitch +/- $pitch_se"
