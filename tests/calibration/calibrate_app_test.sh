#!/bin/bash
# wirepose_calibrate end to end: bench mode on appendix A (expected numbers:
# appendix B, see docs/CALIBRATION.md), merge into a layout, geometric mode on a
# wirepose_simulate run, refusals and bad input.
# Usage: bash calibrate_app_test.sh <bin_dir> <source_root>
set -u
BIN="$1"
SRC="$2"
APP="$BIN/wirepose_calibrate"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# --help
"$APP" --help > "$TMP/help.txt" 2>&1 || fail "--help exits non-zero"
grep -q -- "-solve" "$TMP/help.txt" || fail "--help does not describe --solve"

# Bench: appendix A with step 3 at 375 in reproduces appendix B transducers 1-4.
"$APP" --bench="$SRC/data/calibration/ic9254_appendix_a.csv" --bench_step_travel=3:375 \
  --out="$TMP/bench.json" > "$TMP/table.txt" 2> "$TMP/err.txt" || fail "bench run failed: $(cat "$TMP/err.txt")"
grep -Eq '^1 +5 +0\.03460 +0\.012947 .* 0\.239444 ' "$TMP/table.txt" || fail "transducer 1 line: $(cat "$TMP/table.txt")"
grep -Eq '^2 +5 +0\.02820 +0\.012970 .* 0\.223591 ' "$TMP/table.txt" || fail "transducer 2 line"
grep -Eq '^3 +5 +0\.03080 +0\.012948 .* 0\.355260 ' "$TMP/table.txt" || fail "transducer 3 line"
grep -Eq '^4 +5 +0\.02780 +0\.012992 .* 0\.246305 ' "$TMP/table.txt" || fail "transducer 4 line"
grep -q '"units": "in"' "$TMP/bench.json" || fail "bench JSON has no units"
# With transducer 5 from its ideal column: appendix B's transducer 5 and general
# equations, and its "+-" values as 3 x RMS about the general line.
"$APP" --bench="$SRC/data/calibration/ic9254_appendix_a.csv" --bench_step_travel=3:375 \
  --bench_use_ideal_for=5 --out="$TMP/bench_b.json" > "$TMP/table_b.txt" 2>&1 || fail "bench run with ideal 5 failed"
grep -Eq '^5 +5 +0\.02580 +0\.012940 .* 0\.030911 +2\.772926$' "$TMP/table_b.txt" || fail "transducer 5: $(cat "$TMP/table_b.txt")"
grep -Eq '^pooled +25 +0\.02944 +0\.012959 .* 1\.694514 +2\.050786$' "$TMP/table_b.txt" || fail "general equation"
grep -Eq '^4 +5 .* 3\.201727$' "$TMP/table_b.txt" || fail "transducer 4 +-"
grep -q '"pooled": {"id": "pooled", "offset_v": 0.029' "$TMP/bench.json" || fail "bench JSON pooled"

# The printed data (step 3 at 357) are flagged on stderr, and their lines miss
# the points by ~14 in against a stated 0.75 in: refused, nothing written,
# unless --accept_out_of_spec.
if "$APP" --bench="$SRC/data/calibration/ic9254_appendix_a.csv" --out="$TMP/printed.json" \
  > /dev/null 2> "$TMP/warn.txt"; then fail "bench beyond the stated accuracy exited 0"; fi
[ "$(grep -c 'implies travel 37' "$TMP/warn.txt")" = 5 ] || fail "step 3 warnings: $(cat "$TMP/warn.txt")"
[ "$(grep -c '^wirepose_calibrate: ' "$TMP/warn.txt")" = 1 ] || fail "not one error line: $(cat "$TMP/warn.txt")"
grep -q 'more than the stated accuracy.*transducer 1 14\.' "$TMP/warn.txt" || fail "accuracy message: $(cat "$TMP/warn.txt")"
[ ! -e "$TMP/printed.json" ] || fail "output written beyond the stated accuracy"
"$APP" --bench="$SRC/data/calibration/ic9254_appendix_a.csv" --out="$TMP/printed.json" \
  --accept_out_of_spec > /dev/null 2> "$TMP/warn.txt" || fail "--accept_out_of_spec still refused"
grep -q '^warning: .*stated accuracy' "$TMP/warn.txt" || fail "no accuracy warning with --accept_out_of_spec"
[ -s "$TMP/printed.json" ] || fail "--accept_out_of_spec wrote nothing"

# Merge into a copy of the nominal layout (feet): slope 12 x V/in; map 5 -> T2.
cp "$SRC/data/layouts/ic9254_nominal.json" "$TMP/layout.json"
"$APP" --bench="$SRC/data/calibration/ic9254_appendix_a.csv" --bench_step_travel=3:375 \
  --merge_into="$TMP/layout.json" --map=1:T1,5:T2 > /dev/null 2>&1 || fail "merge failed"
grep -q '"slope_v_per_unit": 0.15536000000000003' "$TMP/layout.json" || fail "T1 slope not merged: $(cat "$TMP/layout.json")"
grep -q '"offset_v": 0.0240000' "$TMP/layout.json" || fail "T2 did not get bench transducer 5"
if "$APP" --bench="$SRC/data/calibration/ic9254_appendix_a.csv" --bench_step_travel=3:375 --merge_into="$TMP/layout.json" \
  --map=9:T1 > /dev/null 2> "$TMP/err.txt"; then fail "bad --map accepted"; fi
[ "$(wc -l < "$TMP/err.txt")" = 1 ] || fail "bad --map: not one error line"

# Bad input: one line, non-zero, no output.
if "$APP" --bench="$TMP/missing.csv" --out="$TMP/none.json" 2> "$TMP/err.txt"; then fail "missing file accepted"; fi
[ "$(wc -l < "$TMP/err.txt")" = 1 ] || fail "missing file: not one error line"
[ ! -e "$TMP/none.json" ] || fail "output written on error"
if "$APP" --layout="$SRC/data/layouts/ic9254_nominal.json" --readings="$TMP/missing.csv" \
  --solve=wheels --out="$TMP/none.json" 2> "$TMP/err.txt"; then fail "bad --solve accepted"; fi
grep -q "unknown parameter group 'wheels'" "$TMP/err.txt" || fail "bad --solve message: $(cat "$TMP/err.txt")"

# Geometric: a simulated crosscut (exact model + white noise 0.03 pct FS),
# initial zero lengths 0.3 ft off the truth (0): estimates within 3 sigma of 0.
SIM="$BIN/wirepose_simulate"
[ -x "$SIM" ] || fail "wirepose_simulate not built"
"$SIM" --layout="$SRC/data/layouts/ic9254_nominal.json" --maneuver=crosscut --rate_hz=5 --seed=4 \
  --errors=none --transducer_noise_pct_fs=0.03 --readings="$TMP/r.csv" --truth="$TMP/t.csv" \
  2> /dev/null || fail "simulate failed"
sed 's/"zero_length": 0.0/"zero_length": 0.3/' "$SRC/data/layouts/ic9254_nominal.json" > "$TMP/init.json"
"$APP" --layout="$TMP/init.json" --readings="$TMP/r.csv" --truth="$TMP/t.csv" --solve=zero_length \
  --out="$TMP/cal.json" --report_json="$TMP/report.json" > "$TMP/geo.txt" 2> "$TMP/err.txt" \
  || fail "geometric run failed: $(cat "$TMP/err.txt")"
awk '/zero_length/ { v = $3; s = $4; if (v < 0) v = -v; if (v > 3 * s || s <= 0 || s > 0.05) bad = 1; n++ }
     END { exit (n == 4 && !bad) ? 0 : 1 }' "$TMP/geo.txt" || fail "zero lengths: $(cat "$TMP/geo.txt")"
grep -q '"units": "ft"' "$TMP/cal.json" || fail "calibrated layout not written"
grep -q '"status": "ok"' "$TMP/report.json" || fail "report JSON"

# The calibrated layout says where it was calibrated and how well.
grep -q '"calibration_region": {"poses": ' "$TMP/cal.json" || fail "no calibration_region: $(cat "$TMP/cal.json")"
grep -q '"transducers\[T1\].zero_length"' "$TMP/cal.json" || fail "no calibration_covariance"
# --solve=auto: every candidate's held-out figure, one chosen.
"$APP" --layout="$TMP/init.json" --readings="$TMP/r.csv" --truth="$TMP/t.csv" --solve=auto \
  --out="$TMP/auto.json" > "$TMP/auto.txt" 2> "$TMP/err.txt" || fail "--solve=auto failed: $(cat "$TMP/err.txt")"
[ "$(grep -c ' 5 folds' "$TMP/auto.txt")" = 9 ] || fail "not 9 candidates: $(cat "$TMP/auto.txt")"
[ "$(grep -c '<- chosen' "$TMP/auto.txt")" = 1 ] || fail "not one chosen: $(cat "$TMP/auto.txt")"
grep -Eq '^  none +[0-9]' "$TMP/auto.txt" || fail "no figure for the layout as it is"
# --endpoint_terms: the endpoint lists join the default candidates (the
# nominal layout's 4 cables share 2 anchors and 2 attachments: 3 < 4 terms).
"$APP" --layout="$TMP/init.json" --readings="$TMP/r.csv" --truth="$TMP/t.csv" --solve=auto \
  --endpoint_terms --out="$TMP/auto_ep.json" > "$TMP/auto_ep.txt" 2> "$TMP/err.txt" \
  || fail "--endpoint_terms failed: $(cat "$TMP/err.txt")"
[ "$(grep -c ' 5 folds' "$TMP/auto_ep.txt")" = 17 ] || fail "not 17 candidates: $(cat "$TMP/auto_ep.txt")"
grep -Eq '^  endpoint_zero_length +[0-9]' "$TMP/auto_ep.txt" || fail "no endpoint list: $(cat "$TMP/auto_ep.txt")"
if "$APP" --layout="$TMP/init.json" --readings="$TMP/r.csv" --truth="$TMP/t.csv" --solve=zero_length \
  --endpoint_terms --out="$TMP/none.json" 2> "$TMP/err.txt"; then fail "--endpoint_terms without auto accepted"; fi
[ "$(wc -l < "$TMP/err.txt")" = 1 ] && grep -q -- "--endpoint_terms needs --solve=auto" "$TMP/err.txt" \
  || fail "--endpoint_terms without auto: $(cat "$TMP/err.txt")"
[ ! -e "$TMP/none.json" ] || fail "output written on error"
# Unsurveyed readings: the second half of the crosscut without its truth;
# their poses solved and written; refused without --truth, one line.
ROWS=$(($(wc -l < "$TMP/r.csv") - 1))
HALF=$((ROWS / 2))
head -n $((HALF + 1)) "$TMP/r.csv" > "$TMP/r_surveyed.csv"
{ head -n 1 "$TMP/r.csv"; tail -n +$((HALF + 2)) "$TMP/r.csv"; } > "$TMP/r_unsurveyed.csv"
"$APP" --layout="$TMP/init.json" --readings="$TMP/r_surveyed.csv" --truth="$TMP/t.csv" \
  --unsurveyed_readings="$TMP/r_unsurveyed.csv" --solve=zero_length --out="$TMP/uns.json" \
  --poses_out="$TMP/uns_poses.csv" --report_json="$TMP/uns_report.json" > "$TMP/uns.txt" 2> "$TMP/err.txt" \
  || fail "unsurveyed run failed: $(cat "$TMP/err.txt")"
grep -q "($((ROWS - HALF)) unsurveyed, their poses solved)" "$TMP/uns.txt" || fail "unsurveyed rows: $(grep 'rows used' "$TMP/uns.txt")"
grep -q "\"unsurveyed_rows_used\": $((ROWS - HALF))" "$TMP/uns_report.json" || fail "report JSON: no unsurveyed_rows_used"
[ "$(($(wc -l < "$TMP/uns_poses.csv") - 1))" = $((ROWS - HALF)) ] || fail "poses_out: $(wc -l < "$TMP/uns_poses.csv") lines"
grep -q unsurveyed_rows_used "$TMP/report.json" && fail "unsurveyed_rows_used in a report without them"
if "$APP" --layout="$TMP/init.json" --readings="$TMP/r_surveyed.csv" \
  --unsurveyed_readings="$TMP/r_unsurveyed.csv" --solve=zero_length --out="$TMP/none.json" 2> "$TMP/err.txt"; then
  fail "--unsurveyed_readings without --truth accepted"
fi
[ "$(wc -l < "$TMP/err.txt")" = 1 ] && grep -q -- "--unsurveyed_readings needs --truth" "$TMP/err.txt" \
  || fail "--unsurveyed_readings without --truth: $(cat "$TMP/err.txt")"
[ ! -e "$TMP/none.json" ] || fail "output written on error"
# Transducer priors from a layout calibrated elsewhere (cal.json, zero lengths
# solved on the whole crosscut): printed, written as priors of the new
# calibration, which reports them; refusals in one line, nothing written.
"$APP" --layout="$TMP/init.json" --readings="$TMP/r_surveyed.csv" --truth="$TMP/t.csv" \
  --transducer_priors="$TMP/cal.json" --solve=zero_length --out="$TMP/tp.json" > "$TMP/tp.txt" 2> "$TMP/err.txt" \
  || fail "--transducer_priors run failed: $(cat "$TMP/err.txt")"
grep -q "^transducer priors from $TMP/cal.json: 4 zero lengths and 0 scales with priors (std devs x [0-9.]* for their correlation), 4 values without$" "$TMP/tp.txt" \
  || fail "priors line: $(grep 'transducer priors' "$TMP/tp.txt")"
grep -q "survey priors in the fit 4" "$TMP/tp.txt" || fail "the priors are not in the fit: $(grep 'priors' "$TMP/tp.txt")"
"$APP" --layout="$TMP/init.json" --readings="$TMP/r_surveyed.csv" --truth="$TMP/t.csv" \
  --transducer_priors="$TMP/cal.json" --transducer_prior_terms=scale --solve=zero_length --out="$TMP/tp2.json" \
  > "$TMP/tp2.txt" 2> "$TMP/err.txt" || fail "--transducer_prior_terms=scale failed: $(cat "$TMP/err.txt")"
grep -q "0 zero lengths and 0 scales with priors (std devs x 1.000 for their correlation), 4 values without" "$TMP/tp2.txt" \
  || fail "scale-only priors line: $(grep 'transducer priors' "$TMP/tp2.txt")"
for bad in "--transducer_priors=$TMP/missing.json:--transducer_priors: " \
  "--transducer_priors=$TMP/cal.json --transducer_prior_terms=anchors:--transducer_prior_terms: transducer prior terms: 'anchors'" \
  "--transducer_priors=$SRC/data/layouts/uwb_planar_rbl.json:--transducer_priors: $SRC/data/layouts/uwb_planar_rbl.json: units m, the layout's are ft"; do
  read -r -a flags <<<"${bad%%:*}"
  if "$APP" --layout="$TMP/init.json" --readings="$TMP/r.csv" --truth="$TMP/t.csv" --solve=zero_length \
    "${flags[@]}" --out="$TMP/none.json" 2> "$TMP/err.txt" > /dev/null; then fail "accepted: ${flags[*]}"; fi
  [ "$(wc -l < "$TMP/err.txt")" = 1 ] && grep -qF -- "${bad#*:}" "$TMP/err.txt" || fail "${flags[*]}: $(cat "$TMP/err.txt")"
  [ ! -e "$TMP/none.json" ] || fail "output written on error"
done
# The flags outside a geometric calibration: refused, not ignored.
if "$APP" --layout="$TMP/init.json" --readings="$TMP/r.csv" --truth="$TMP/t.csv" --solve=zero_length \
  --transducer_prior_terms=scale --out="$TMP/none.json" 2> "$TMP/err.txt" > /dev/null; then
  fail "--transducer_prior_terms without --transducer_priors accepted"; fi
grep -q -- "--transducer_prior_terms needs --transducer_priors" "$TMP/err.txt" || fail "$(cat "$TMP/err.txt")"
if "$APP" --bench="$SRC/data/calibration/ic9254_appendix_a.csv" --transducer_priors="$TMP/cal.json" \
  --out="$TMP/none.json" 2> "$TMP/err.txt" > /dev/null; then fail "--transducer_priors in bench mode accepted"; fi
grep -q -- "--transducer_priors is for a geometric calibration" "$TMP/err.txt" || fail "$(cat "$TMP/err.txt")"
[ ! -e "$TMP/none.json" ] || fail "output written on error"
# A prior in other units than the layout's: one line naming the key.
sed 's/"id": "A1", "xyz": \[0.0, -4.0, 4.0\]/"id": "A1", "xyz": [0.0, -4.0, 4.0], "xyz_sigma": [100, 1, 1]/' \
  "$SRC/data/layouts/ic9254_nominal.json" > "$TMP/bad_prior.json"
grep -q xyz_sigma "$TMP/bad_prior.json" || fail "test set-up: no prior inserted"
if "$APP" --layout="$TMP/bad_prior.json" --readings="$TMP/r.csv" --truth="$TMP/t.csv" --solve=zero_length \
  --out="$TMP/none.json" 2> "$TMP/err.txt" > /dev/null; then fail "bad prior accepted"; fi
[ "$(wc -l < "$TMP/err.txt")" = 1 ] || fail "bad prior: not one error line: $(cat "$TMP/err.txt")"
grep -q 'anchors\[0\].xyz_sigma\[0\]: 100 is larger than the longest range' "$TMP/err.txt" || fail "bad prior message: $(cat "$TMP/err.txt")"
# A typo in a layout key: refused with a suggestion.
sed 's/"range": 62.5, "sigma": 0.0208,/"range": 62.5, "sigma": 0.0208, "zero_lenght": 1.5,/' \
  "$SRC/data/layouts/ic9254_nominal.json" > "$TMP/typo.json"
if "$APP" --layout="$TMP/typo.json" --readings="$TMP/r.csv" --truth="$TMP/t.csv" --solve=zero_length \
  --out="$TMP/none.json" 2> "$TMP/err.txt" > /dev/null; then fail "typo accepted"; fi
grep -q 'transducers\[0\].zero_lenght: unknown key (did you mean "zero_length"?)' "$TMP/err.txt" || fail "typo message: $(cat "$TMP/err.txt")"

# Refusal: every row at the same pose (the first row repeated).
{ head -1 "$TMP/r.csv"; for i in $(seq 0 59); do sed -n 2p "$TMP/r.csv" | sed "s/^[^,]*/$i/"; done; } > "$TMP/same.csv"
if "$APP" --layout="$TMP/init.json" --readings="$TMP/same.csv" --solve=anchors,attachments \
  --out="$TMP/refused.json" 2> "$TMP/err.txt" > /dev/null; then fail "identical poses accepted"; fi
grep -q "not_identifiable" "$TMP/err.txt" || fail "refusal message: $(cat "$TMP/err.txt")"
grep -q "A2" "$TMP/err.txt" || fail "refusal does not name the parameters"
[ ! -e "$TMP/refused.json" ] || fail "a layout was written on refusal"
# Plan: poses for anchors + zero lengths to 0.02 ft with surveyed poses.
"$APP" --layout="$SRC/data/layouts/ic9254_nominal.json" --solve=anchors,zero_length \
  --plan_out="$TMP/plan.csv" > "$TMP/plan.txt" 2> "$TMP/err.txt" || fail "plan failed: $(cat "$TMP/err.txt")"
[ "$(head -1 "$TMP/plan.csv")" = "t,x,y,heading_deg" ] || fail "plan CSV header"
[ "$(wc -l < "$TMP/plan.csv")" -ge 3 ] || fail "plan has too few poses"
awk 'NR > 1 && /zero_length|\.x|\.y/ { if ($2 > 0.02) bad = 1 } END { exit bad }' "$TMP/plan.txt" \
  || fail "plan misses its target: $(cat "$TMP/plan.txt")"
grep -q 's of driving at the machine' "$TMP/plan.txt" || fail "plan without its drive time"
# In the reference mine (20 ft entry, 34 ft machine) few poses fit: zero
# lengths are still planned, from poses that fit.
"$APP" --layout="$SRC/data/layouts/ic9254_nominal.json" --solve=zero_length \
  --plan_problem="$SRC/data/layout_problems/ic9254_reference.json" \
  --plan_out="$TMP/plan_mine.csv" > "$TMP/plan.txt" 2> "$TMP/err.txt" || fail "plan in the mine failed: $(cat "$TMP/err.txt")"
grep -Eq 'poses \([0-9]+ of 280 grid poses feasible\)' "$TMP/plan.txt" || fail "plan: feasibility not reported: $(cat "$TMP/plan.txt")"
echo PASS
