#!/usr/bin/env bash
# scripts/realdata on the partial-coverage split of the shipped fast run
# (issue 11): calibrate on the rows of the first 30 pct whose truth x > 0.3 m
# (2118 rows), score the rows of the last 70 pct whose truth x < -0.3 m
# (3549 rows: issue 11's 3589 less the 40 inside the mocap's held samples,
# which have no truth), every row after the window estimated. Skipped (PASS with a
# note) when ../shared/datasets/uwb_planar_rbl is not beside the source tree.
#
# What it asserts, and where each number comes from:
#  - the split itself: 2118 calibration rows of the first 4026, 3549 scored
#    epochs (issue 11's, less the rows without truth);
#  - translation <= 3.0 cm, heading <= 5.5 deg and flagged <= 2 pct (issue
#    11's targets), with the static survey's scales as the window's priors
#    (the script's default) and the model choice's bearing bias;
#  - as the estimator reports them (the calibrated layout's covariance in its
#    sigmas and protection levels): <= 0.5 pct of the trusted epochs beyond 5
#    sigma and none beyond the protection levels (issue 11's targets);
#  - every candidate unknown list has a held-out figure (13: the 9 and the 4
#    with bearing_bias, calibration/geometric_calibration.h), one is chosen,
#    and it has the bearing bias (docs/REAL_DATA.md: it predicts the held-out
#    blocks best on every split).
# Usage: bash partial_coverage_test.sh <bin_dir> <source_root>
set -uo pipefail
BIN="$1"
SRC="$2"
DATA="$SRC/../shared/datasets/uwb_planar_rbl"
if [ ! -f "$DATA/uwb_fast.csv" ]; then
  echo "PASS (skipped: no $DATA/uwb_fast.csv)"
  exit 0
fi
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
WIREPOSE_BIN_DIR="$BIN" bash "$SRC/scripts/realdata" --calibrate_on=xgt:0.3 --evaluate_on=xlt:-0.3 \
  --out="$TMP/out" "$DATA" fast >"$TMP/stdout" 2>"$TMP/stderr" ||
  { tail -n 5 "$TMP/stderr" >&2; fail "scripts/realdata exited non-zero"; }
LAST="$(tail -n 1 "$TMP/stdout")"
echo "last line: $LAST"
[[ "$LAST" =~ ^translation_rmse_cm=([0-9.]+)\ heading_rmse_deg=([0-9.]+)\ epochs=([0-9]+)\ flagged_pct=([0-9.]+)$ ]] ||
  fail "last line: '$LAST'"
CM="${BASH_REMATCH[1]}"
DEG="${BASH_REMATCH[2]}"
EPOCHS="${BASH_REMATCH[3]}"
FLAGGED="${BASH_REMATCH[4]}"
grep -q "calibrating on 2118 of the first 4026 (xgt:0.3)" "$TMP/stderr" || fail "not the issue's 2118 calibration rows"
[ "$EPOCHS" = 3549 ] || fail "epochs=$EPOCHS, want 3549"
awk -v f="$FLAGGED" 'BEGIN { exit !(f <= 2.0) }' || fail "flagged $FLAGGED pct > 2"
awk -v c="$CM" 'BEGIN { exit !(c <= 3.0) }' || fail "translation $CM cm > 3.0 (issue 11's target)"
awk -v d="$DEG" 'BEGIN { exit !(d <= 5.5) }' || fail "heading $DEG deg > 5.5 (issue 11's target)"
grep -q "transducer priors from .*: 0 zero lengths and 24 scales with priors" "$TMP/stderr" ||
  fail "the survey's scales are not the window's priors"
# The model choice: 13 candidates with figures, one chosen, with the bias.
[ "$(grep -cE 'realdata:     [a-z_,]+ +[0-9]+\.[0-9]+ +5 folds' "$TMP/stderr")" = 13 ] ||
  fail "not 13 cross-validated candidates: $(grep folds "$TMP/stderr")"
[ "$(grep -v 'survey:' "$TMP/stderr" | grep -c '<- chosen')" = 1 ] || fail "not one list chosen"
grep -qE 'realdata: calibrated \(auto: [a-z_,]*bearing_bias\)' "$TMP/stderr" ||
  fail "the chosen list has no bearing bias: $(grep 'calibrated (' "$TMP/stderr")"
grep -q '"bearing_bias"' "$TMP/out/calibrated_fast.json" || fail "no bearing_bias in the layout"
grep -q 'realdata: wirepose_estimate ' "$TMP/stderr" || fail "the estimate command is not printed"
# Consistency of the reported sigmas and levels.
LINE="$(grep 'consistency (reported)' "$TMP/stderr")" || fail "no consistency line"
echo "$LINE"
[[ "$LINE" =~ beyond\ 5\ sigma\ [0-9]+\ \(([0-9.]+)\ pct\)\;\ beyond\ the\ protection\ level\ ([0-9]+)\ position,\ ([0-9]+)\ heading ]] ||
  fail "consistency line format: $LINE"
awk -v p="${BASH_REMATCH[1]}" 'BEGIN { exit !(p <= 0.5) }' || fail "${BASH_REMATCH[1]} pct beyond 5 sigma"
[ "${BASH_REMATCH[2]}" = 0 ] && [ "${BASH_REMATCH[3]}" = 0 ] || fail "epochs beyond the protection levels: $LINE"
# The calibrated layout says where it was calibrated: x > 0.3, so every scored
# epoch (x < -0.3) is outside.
REGION="$(grep 'trusted epochs outside the calibration region' "$TMP/stderr")" || fail "no region count"
[[ "$REGION" =~ consistency:\ ([0-9]+)\ of\ ([0-9]+)\ trusted ]] || fail "region line: $REGION"
[ "${BASH_REMATCH[1]}" = "${BASH_REMATCH[2]}" ] || fail "scored epochs inside the calibration region: $REGION"
grep -q '"calibration_region"' "$TMP/out/calibrated_fast.json" || fail "no calibration_region in the layout"
# The estimator's own per-pose column says the same: every pose it put at
# x < -0.3 m is outside a region whose hull lies at x > 0.3 m.
awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) { if ($i == "x") cx = i; if ($i == "status") cs = i;
                                               if ($i == "outside_calibration_region") co = i }
                   if (!co) { print "no outside_calibration_region column"; exit 1 }; next }
         $cs != "invalid" && $cx < -0.3 { n++; if ($co != 1) bad++ }
         END { if (!co) exit 1; print n " poses at x < -0.3 m, " bad + 0 " of them inside";
               exit !(n > 1000 && bad == 0) }' "$TMP/out/poses_fast.csv" ||
  fail "outside_calibration_region column wrong"
grep -q '"calibration_covariance"' "$TMP/out/calibrated_fast.json" || fail "no calibration_covariance"
echo PASS
