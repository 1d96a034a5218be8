#!/usr/bin/env bash
# scripts/realdata on an 8 s excerpt of the shipped fast run
# (tests/realdata/data: UWB rows 1801-2600 of uwb_fast.csv, one row with empty fields,
# and the mocap rows around them), copied to a temporary directory.
# Usage: bash realdata_script_test.sh <bin_dir> <source_root>
set -uo pipefail
BIN="$1"
SRC="$2"
TMP="$(mktemp -d)"
trap 'chmod -R u+w "$TMP"; rm -rf "$TMP"' EXIT
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
for app in wirepose_uwb_convert wirepose_calibrate wirepose_estimate wirepose_compare; do
  [ -x "$BIN/$app" ] || fail "missing $BIN/$app"
done
DATA="$TMP/data"
mkdir -p "$DATA"
cp "$SRC/tests/realdata/data/uwb_short.csv" "$DATA/uwb_short.csv"
cp "$SRC/tests/realdata/data/mocap_short.csv" "$DATA/mocap_short.csv"

# 1. The run itself. 800 rows: the first 240 calibrate, 560 are evaluated.
# Only zero lengths are calibrated: 2.4 s of motion cannot pin scales down.
WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --solve=zero_length "$DATA" short \
  >"$TMP/out" 2>"$TMP/err" || { cat "$TMP/err" >&2; fail "scripts/realdata exited non-zero"; }
LAST="$(tail -n 1 "$TMP/out")"
echo "last line: $LAST"
[[ "$LAST" =~ ^translation_rmse_cm=([0-9]+\.[0-9]{2})\ heading_rmse_deg=([0-9]+\.[0-9]{2})\ epochs=([0-9]+)\ flagged_pct=([0-9]+\.[0-9]{2})$ ]] ||
  fail "last line has not the issue-7 format: '$LAST'"
RMSE_CM="${BASH_REMATCH[1]}"
EPOCHS="${BASH_REMATCH[3]}"
[ "$EPOCHS" = 560 ] || fail "epochs=$EPOCHS, want 560 (every evaluated row counted)"
# Sanity, not a target: bias-calibrated fits of this excerpt are a few cm off
# (docs/REAL_DATA.md); a broken frame or heading convention gives metres.
awk -v r="$RMSE_CM" 'BEGIN { exit !(r < 10.0) }' || fail "translation RMSE $RMSE_CM cm >= 10 cm"

# 2. The poses file: FORMATS.md columns plus stamp, one row per evaluated row.
POSES="$DATA/poses_short.csv"
[ -f "$POSES" ] || fail "no $POSES"
HEADER="$(head -n 1 "$POSES")"
for col in t x y heading_deg sigma_x sigma_y sigma_heading_deg status excluded stamp; do
  tr ',' '\n' <<<"$HEADER" | grep -qx "$col" || fail "poses header lacks '$col': $HEADER"
done
ROWS=$(($(wc -l <"$POSES") - 1))
[ "$ROWS" = 560 ] || fail "poses has $ROWS rows, want 560"
STAMP_COL=$(tr ',' '\n' <<<"$HEADER" | grep -nx stamp | cut -d: -f1)
STATUS_COL=$(tr ',' '\n' <<<"$HEADER" | grep -nx status | cut -d: -f1)
# The stamps are the dataset's, as printed: rows 241.. of the UWB excerpt
# (row 241 is line 2041 of uwb_fast.csv, 2022-08-15 9:42:45.174).
cut -d, -f1 "$DATA/uwb_short.csv" | tail -n 560 >"$TMP/want_stamps"
tail -n +2 "$POSES" | cut -d, -f"$STAMP_COL" >"$TMP/got_stamps"
cmp -s "$TMP/want_stamps" "$TMP/got_stamps" || fail "stamp column differs from the UWB stamps"
[ "$(head -n 1 "$TMP/got_stamps")" = "2022-08-15 9:42:45.174" ] ||
  fail "first evaluated stamp $(head -n 1 "$TMP/got_stamps"), want 2022-08-15 9:42:45.174"
BAD_STATUS=$(tail -n +2 "$POSES" | cut -d, -f"$STATUS_COL" | grep -cvxE 'ok|excluded|alarm|invalid')
[ "$BAD_STATUS" = 0 ] || fail "$BAD_STATUS rows with an unknown status"
SVG="$DATA/realdata_short.svg"
head -c 5 "$SVG" | grep -q '<svg' || fail "no SVG at $SVG"
grep -q '<polyline' "$SVG" || fail "SVG has no trajectory"
[ -f "$DATA/calibrated_short.json" ] || fail "no calibrated layout"
# The static survey (data/uwb_static_0814) is calibrated first by default and
# its scales are the window's priors.
# The height: the calibration rows' mean truth z (the tags ride about 0.97 m
# up: 0.9688 over the first 30 pct, docs/REAL_DATA.md).
grep -q "realdata: survey .*uwb_static_0814: 30 poses, 1200 rows (tags' height 0\.9[5-9][0-9]* m" "$TMP/err" ||
  fail "no survey line: $(grep survey "$TMP/err")"
grep -q "transducer priors from .*: 0 zero lengths and 24 scales with priors" "$TMP/err" ||
  fail "the survey's scales are not the priors: $(grep 'transducer priors' "$TMP/err")"
grep -q '"calibration_covariance"' "$DATA/survey_calibrated_short.json" || fail "no survey layout written"

# 3. A read-only data directory is refused (not written to, even as root),
# and --out sends the outputs elsewhere.
RO="$TMP/ro"
mkdir -p "$RO"
cp "$DATA/uwb_short.csv" "$DATA/mocap_short.csv" "$RO/"
chmod 555 "$RO"
if WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --solve=zero_length "$RO" short \
  >"$TMP/out2" 2>"$TMP/err2"; then
  fail "a read-only DIR was accepted"
fi
grep -q "read-only: pass --out=OUTDIR" "$TMP/err2" || fail "unclear message: $(cat "$TMP/err2")"
[ ! -e "$RO/poses_short.csv" ] || fail "wrote into the read-only directory"
WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --solve=zero_length --out="$TMP/o" "$RO" short \
  >"$TMP/out3" 2>"$TMP/err3" || fail "--out run failed: $(tail -n 3 "$TMP/err3")"
[ "$(tail -n 1 "$TMP/out3")" = "$LAST" ] || fail "--out run differs: $(tail -n 1 "$TMP/out3")"
[ -f "$TMP/o/poses_short.csv" ] || fail "--out wrote no poses"

# 4. A layout calibrated elsewhere: every row estimated and scored.
WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --calibrated="$DATA/calibrated_short.json" \
  --out="$TMP/c" "$DATA" short >"$TMP/out5" 2>"$TMP/err5" || fail "--calibrated run failed: $(tail -n 3 "$TMP/err5")"
[[ "$(tail -n 1 "$TMP/out5")" == *" epochs=800 "* ]] || fail "--calibrated did not score all 800 rows: $(tail -n 1 "$TMP/out5")"
grep -q "realdata: wirepose_estimate " "$TMP/err5" || fail "--calibrated run does not print its estimate command"
grep -q "wirepose_calibrate" "$TMP/err5" && fail "--calibrated still calibrated"
# Calibration rows by a truth condition, scored rows by another.
WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --solve=zero_length --calibrate_on=first30,ygt:-5 \
  --evaluate_on=xlt:100 --out="$TMP/d" "$DATA" short >"$TMP/out6" 2>"$TMP/err6" || fail "conditions run failed: $(tail -n 3 "$TMP/err6")"
grep -q "calibrating on 240 of the first 240 (first30,ygt:-5)" "$TMP/err6" || fail "condition rows: $(grep calibrating "$TMP/err6")"
[ "$(tail -n 1 "$TMP/out6")" = "$LAST" ] || fail "conditions every row meets changed the result: $(tail -n 1 "$TMP/out6")"
if WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --calibrate_on=zgt:1 --out="$TMP/e" "$DATA" short \
  >/dev/null 2>"$TMP/err7"; then fail "an unknown condition was accepted"; fi
grep -q "realdata: --calibrate_on: unknown condition 'zgt:1'" "$TMP/err7" || fail "unclear message: $(cat "$TMP/err7")"
# The window's rows that miss the condition join as unsurveyed rows (their
# ranges, each pose solved), only when asked.
WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --survey=none --solve=zero_length --calibrate_on=first30,xgt:-1.88 \
  --unsurveyed=window --out="$TMP/u" "$DATA" short >"$TMP/out8" 2>"$TMP/err8" || fail "unsurveyed run failed: $(tail -n 3 "$TMP/err8")"
[[ "$(grep -o 'calibrating on [0-9]* of the first 240' "$TMP/err8")" =~ on\ ([0-9]+)\ of ]] || fail "no calibration rows line"
N_CAL="${BASH_REMATCH[1]}"
N_UNS=$((240 - N_CAL))
[ "$N_CAL" -gt 50 ] && [ "$N_UNS" -gt 50 ] || fail "the condition should split the window: $N_CAL calibrate"
grep -q "the other $N_UNS rows of the window join as unsurveyed rows" "$TMP/err8" || fail "no unsurveyed line: $(grep -c unsurveyed "$TMP/err8")"
grep -q "rows used 240 of 240 ($N_UNS unsurveyed, their poses solved)" "$TMP/err8" ||
  fail "the calibration did not use them: $(grep 'rows used' "$TMP/err8")"
# By default they are left out; the surveyed rows alone (about a second of
# driving) are then too few distinct poses, and the calibration is refused.
if WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --survey=none --solve=zero_length --calibrate_on=first30,xgt:-1.88 \
  --out="$TMP/v" "$DATA" short >"$TMP/out9" 2>"$TMP/err9"; then fail "the short survey was accepted alone"; fi
grep -q "wirepose_calibrate --solve=zero_length" "$TMP/err9" || fail "default run did not calibrate: $(tail -n 2 "$TMP/err9")"
grep -q "unsurveyed" "$TMP/err9" && fail "unsurveyed rows used without --unsurveyed=window"
grep -q "realdata: calibration failed for every unknown list" "$TMP/err9" || fail "unclear refusal: $(tail -n 1 "$TMP/err9")"
if WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --unsurveyed=all --out="$TMP/w" "$DATA" short \
  >/dev/null 2>"$TMP/err10"; then fail "--unsurveyed=all was accepted"; fi
grep -q "realdata: --unsurveyed: 'all' (want window or none)" "$TMP/err10" || fail "unclear message: $(cat "$TMP/err10")"

# Without the survey: no survey step, no priors, another result.
WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --survey=none --solve=zero_length --out="$TMP/n" \
  "$DATA" short >"$TMP/out11" 2>"$TMP/err11" || fail "--survey=none run failed: $(tail -n 3 "$TMP/err11")"
grep -qE "realdata: survey|transducer priors" "$TMP/err11" && fail "--survey=none still used the survey"
[ ! -e "$TMP/n/survey_calibrated_short.json" ] || fail "--survey=none wrote a survey layout"
# Over an earlier run's outputs: its survey layout does not stay behind.
cp "$DATA/survey_calibrated_short.json" "$TMP/n/"
WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --survey=none --solve=zero_length --out="$TMP/n" \
  "$DATA" short >/dev/null 2>&1 || fail "second --survey=none run failed"
[ ! -e "$TMP/n/survey_calibrated_short.json" ] || fail "an old survey layout stayed in OUT"
[ "$(tail -n 1 "$TMP/out11")" != "$LAST" ] || fail "the survey's priors changed nothing"
for bad in "--survey=:--survey: empty" "--survey=$TMP/nosuch:--survey: no $TMP/nosuch/poses.csv" "--survey_terms=anchors:--survey_terms: 'anchors'" \
  "--survey=$SRC/data/uwb_static_0814 --calibrated=$DATA/calibrated_short.json:--survey calibrates: give no --calibrated"; do
  read -r -a flags <<<"${bad%%:*}"
  want="${bad#*:}"
  if WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" "${flags[@]}" --out="$TMP/x" "$DATA" short \
    >/dev/null 2>"$TMP/err12"; then fail "accepted: ${flags[*]}"; fi
  grep -qF -- "realdata: $want" "$TMP/err12" || fail "unclear message for ${flags[*]}: $(cat "$TMP/err12")"
done

# 5. Bad input: one clear line, non-zero.
if WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" "$DATA" nosuch >/dev/null 2>"$TMP/err4"; then
  fail "a missing run was accepted"
fi
grep -q "realdata: no UWB file" "$TMP/err4" || fail "unclear message: $(cat "$TMP/err4")"
echo "PASS"
