#!/bin/bash
# wirepose_simulate from the command line: $1 = bin dir, $2 = source root.
# Checks --help, the FORMATS.md outputs, seeds, faults, --volts, and that bad
# flags give one error line, a non-zero exit and no output files.
set -u
BIN="$1"
SRC="$2"
APP="$BIN/wirepose_simulate"
LAYOUT="$SRC/data/layouts/ic9254_nominal.json"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$APP" --help > "$TMP/help.txt" 2>&1 || fail "--help exits non-zero"
grep -q -- "--maneuver" "$TMP/help.txt" || fail "--help does not list --maneuver"
grep -q -- "--fault" "$TMP/help.txt" || fail "--help does not list --fault"
for f in seam seam_slope_deg seam_direction_deg seam_roll_slope_deg seam_wavelength \
    seam_roll_direction inclinometer inclinometer_sigma_deg inclinometer_bias_deg \
    inclinometer_lag_s inclinometer_roll_offset_deg inclinometer_pitch_offset_deg; do
  grep -q -- "-$f " "$TMP/help.txt" || fail "--help does not list --$f"
done

# Advance at 5 Hz: 556 samples (0 .. 111.0 s, SCENARIO.md 1.5*40/0.54 = 111.1 s).
"$APP" --layout="$LAYOUT" --maneuver=advance --rate_hz=5 --seed=3 \
  --readings="$TMP/r.csv" --truth="$TMP/t.csv" 2> "$TMP/err.txt" || fail "advance run: $(cat "$TMP/err.txt")"
# The paper's 5 Hz hold: the file says how it was sampled (delay 1 / (2 x 5 Hz),
# jitter 1 / (5 Hz sqrt 12) = 0.0577350 s), in two columns after the ids.
[ "$(head -1 "$TMP/r.csv")" = "t,T1,T2,T3,T4,reading_delay_s,reading_time_jitter_s" ] \
  || fail "readings header: $(head -1 "$TMP/r.csv")"
awk -F, 'NR > 1 && ($6 != "0.1" || $7 != "0.057735") { bad = 1 } END { exit bad }' "$TMP/r.csv" \
  || fail "sampling columns: $(sed -n 2p "$TMP/r.csv")"
[ "$(head -1 "$TMP/t.csv")" = "t,x,y,heading_deg,fault" ] || fail "truth header"
[ "$(wc -l < "$TMP/r.csv")" -eq 557 ] || fail "readings rows: $(wc -l < "$TMP/r.csv")"
[ "$(wc -l < "$TMP/t.csv")" -eq 557 ] || fail "truth rows"
[ "$(tail -1 "$TMP/t.csv" | cut -d, -f1)" = "111.000000" ] || fail "last advance time"
# First advance sample: (10, 0, 0); T1 = |(10, 8, -0.5)| = 12.81600 ft, within
# the paper model's budget (< 0.1 ft).
awk -F, 'NR==2 { d = $2 - 12.816005; if (d < -0.1 || d > 0.1) exit 1 }' "$TMP/r.csv" \
  || fail "first T1 reading far from 12.816 ft: $(sed -n 2p "$TMP/r.csv")"

# Same seed: same files; another seed: different readings.
"$APP" --layout="$LAYOUT" --maneuver=advance --seed=3 --readings="$TMP/r2.csv" \
  --truth="$TMP/t2.csv" 2> /dev/null || fail "second run"
cmp -s "$TMP/r.csv" "$TMP/r2.csv" || fail "same seed gave different readings"
"$APP" --layout="$LAYOUT" --maneuver=advance --seed=4 --readings="$TMP/r3.csv" \
  --truth="$TMP/t3.csv" 2> /dev/null || fail "third run"
cmp -s "$TMP/r.csv" "$TMP/r3.csv" && fail "different seeds gave the same readings"
cmp -s "$TMP/t.csv" "$TMP/t3.csv" || fail "truth depends on the seed"

# Crosscut, exact, with a stuck T2 from 10 s and a dropout of T1: 366 rows
# (1.5*sqrt(26^2+4^2)/0.54 = 73.07 s); the fault column names T2 from 10 s on.
"$APP" --layout="$LAYOUT" --maneuver=crosscut --errors=none \
  --fault=stuck:T2:10:0,dropout:T1:20:0:21 --readings="$TMP/c.csv" --truth="$TMP/ct.csv" \
  2> "$TMP/err.txt" || fail "crosscut run: $(cat "$TMP/err.txt")"
[ "$(wc -l < "$TMP/c.csv")" -eq 367 ] || fail "crosscut rows"
[ "$(awk -F, '$1 == "9.800000" {print $5}' "$TMP/ct.csv")" = "" ] || fail "fault before start"
[ "$(awk -F, '$1 == "10.000000" {print $5}' "$TMP/ct.csv")" = "T2" ] || fail "fault at start"
[ "$(awk -F, '$1 == "20.000000" {print $5}' "$TMP/ct.csv")" = "T1;T2" ] || fail "two faults"
[ "$(awk -F, '$1 == "20.000000" {print $2}' "$TMP/c.csv")" = "" ] || fail "dropout not empty"
[ "$(awk -F, '$1 == "10.000000" {print $3}' "$TMP/c.csv")" = \
  "$(awk -F, '$1 == "50.000000" {print $3}' "$TMP/c.csv")" ] || fail "stuck T2 moved"

# --volts: A/D volts within 0..10 V, on the 12-bit grid of 10/4096 V.
"$APP" --layout="$LAYOUT" --maneuver=crosscut --volts --readings="$TMP/v.csv" \
  --truth="$TMP/vt.csv" 2> /dev/null || fail "volts run"
awk -F, 'NR > 1 { for (i = 2; i <= 5; ++i) { c = $i * 409.6; d = c - int(c + 0.5);
  if ($i < 0 || $i > 10 || d > 1e-6 || d < -1e-6) exit 1 } }' "$TMP/v.csv" \
  || fail "volts off the A/D grid"

# A poses CSV as the maneuver: resampled at 2 Hz over 0..3 s -> 7 rows.
printf 't,x,y,heading_deg\n0,10,0,0\n3,11.5,0,3\n' > "$TMP/poses.csv"
"$APP" --layout="$LAYOUT" --maneuver="$TMP/poses.csv" --rate_hz=2 --errors=none \
  --readings="$TMP/p.csv" --truth="$TMP/pt.csv" 2> /dev/null || fail "poses CSV run"
[ "$(wc -l < "$TMP/pt.csv")" -eq 8 ] || fail "poses CSV rows"
[ "$(sed -n 4p "$TMP/pt.csv")" = "1.000000,10.5,0,1," ] || fail "interpolated truth: $(sed -n 4p "$TMP/pt.csv")"

# A fault-free run through wirepose_estimate with its default flags: no alarm
# (issue 17: 40-100 per run when the estimator was not told of the hold).
EST="$BIN/wirepose_estimate"
for m in advance crosscut; do
  "$APP" --layout="$LAYOUT" --maneuver=$m --seed=5 --readings="$TMP/ff.csv" --truth="$TMP/fft.csv" \
    2> /dev/null || fail "$m fault-free run"
  "$EST" --layout="$LAYOUT" --readings="$TMP/ff.csv" --poses="$TMP/ffp.csv" 2> "$TMP/err.txt" \
    || fail "$m estimate: $(cat "$TMP/err.txt")"
  n=$(($(wc -l < "$TMP/ffp.csv") - 1))
  grep -q "$n rows: $n ok, 0 excluded, 0 alarm, 0 invalid" "$TMP/err.txt" \
    || fail "$m fault-free run, default estimator flags: $(head -2 "$TMP/err.txt" | tr '\n' ' ')"
done
# Without the sampling error the file has no sampling columns.
"$APP" --layout="$LAYOUT" --maneuver=advance --sampling=none --readings="$TMP/ns.csv" \
  --truth="$TMP/nst.csv" 2> /dev/null || fail "--sampling=none run"
[ "$(head -1 "$TMP/ns.csv")" = "t,T1,T2,T3,T4" ] || fail "--sampling=none header: $(head -1 "$TMP/ns.csv")"

# A maneuver beyond the machine's limits (SCENARIO.md 0.54 ft/s, 3.23 deg/s)
# is refused unless asked for: 10 ft in 2 s is 5 ft/s; 90 deg in 10 s is 9 deg/s.
printf 't,x,y,heading_deg\n0,10,0,0\n2,20,0,0\n' > "$TMP/fast.csv"
printf 't,x,y,heading_deg\n0,10,0,0\n10,10,0,90\n' > "$TMP/spin.csv"
if "$APP" --layout="$LAYOUT" --maneuver="$TMP/fast.csv" --readings="$TMP/f.csv" \
    --truth="$TMP/ft.csv" 2> "$TMP/err.txt"; then
  fail "a 5 ft/s maneuver was accepted"
fi
grep -q "move at 5 ft/s (from t = 0.00 s), beyond its speed limit of 0.54 ft/s.*--allow_beyond_limits" \
  "$TMP/err.txt" || fail "fast maneuver message: $(cat "$TMP/err.txt")"
[ -e "$TMP/f.csv" ] && fail "readings written for a refused maneuver"
if "$APP" --layout="$LAYOUT" --maneuver="$TMP/spin.csv" --readings="$TMP/f.csv" \
    --truth="$TMP/ft.csv" 2> "$TMP/err.txt"; then
  fail "a 9 deg/s maneuver was accepted"
fi
grep -q "turn at 9 deg/s.*3.23 deg/s" "$TMP/err.txt" || fail "spin message: $(cat "$TMP/err.txt")"
"$APP" --layout="$LAYOUT" --maneuver="$TMP/fast.csv" --allow_beyond_limits --readings="$TMP/f.csv" \
  --truth="$TMP/ft.csv" 2> "$TMP/err.txt" || fail "--allow_beyond_limits refused: $(cat "$TMP/err.txt")"
grep -q "warning: .*5 ft/s" "$TMP/err.txt" || fail "--allow_beyond_limits: no warning"

# Seam (simulator/seam.h). --seam=flat is today's output byte for byte.
"$APP" --layout="$LAYOUT" --maneuver=advance --seed=3 --seam=flat --readings="$TMP/sf.csv" \
  --truth="$TMP/sft.csv" 2> /dev/null || fail "--seam=flat run"
cmp -s "$TMP/r.csv" "$TMP/sf.csv" || fail "--seam=flat changed the readings"
cmp -s "$TMP/t.csv" "$TMP/sft.csv" || fail "--seam=flat changed the truth"
# A 5 deg gradient falling towards +x, exact model: the advance (heading 0)
# pitches 5 deg nose down (FORMATS.md: positive pitch lowers the +x end),
# roll 0, z = -tan(5 deg) x = -0.0874887 x; the truth gains three columns.
"$APP" --layout="$LAYOUT" --maneuver=advance --errors=none --seam=gradient --seam_slope_deg=5 \
  --readings="$TMP/g.csv" --truth="$TMP/gt.csv" 2> "$TMP/err.txt" || fail "gradient run: $(cat "$TMP/err.txt")"
[ "$(head -1 "$TMP/gt.csv")" = "t,x,y,heading_deg,fault,z,roll_deg,pitch_deg" ] \
  || fail "seam truth header: $(head -1 "$TMP/gt.csv")"
[ "$(head -1 "$TMP/g.csv")" = "t,T1,T2,T3,T4" ] || fail "seam readings header: $(head -1 "$TMP/g.csv")"
awk -F, 'NR > 1 { e = $6 + 0.0874886635 * $2; if (e > 1e-8 || e < -1e-8 || $7 > 1e-9 || $7 < -1e-9 ||
  $8 - 5 > 1e-9 || $8 - 5 < -1e-9) exit 1 }' "$TMP/gt.csv" || fail "gradient truth: $(sed -n 2p "$TMP/gt.csv")"
# The first T1 on that seam, by hand: M9 at (10, 4, 0) + Ry(5 deg) (0, 4, 3.5)
# = (10 + 3.5 sin 5, 4, -0.874887 + 3.5 cos 5), from A1 (0, -4, 4):
# |(10.305045, 8, -1.388205)| = 13.119492.
awk -F, 'NR == 2 { d = $2 - 13.119492; if (d > 1e-5 || d < -1e-5) exit 1 }' "$TMP/g.csv" \
  || fail "seam T1 by hand: $(sed -n 2p "$TMP/g.csv")"
# An inclinometer: roll_deg,pitch_deg after the ids, before the sampling columns.
"$APP" --layout="$LAYOUT" --maneuver=crosscut --seam=gradient+rolls --seam_slope_deg=2 \
  --seam_wavelength=30,45 --inclinometer --inclinometer_lag_s=0.5 --readings="$TMP/i.csv" \
  --truth="$TMP/it.csv" 2> "$TMP/err.txt" || fail "inclinometer run: $(cat "$TMP/err.txt")"
[ "$(head -1 "$TMP/i.csv")" = "t,T1,T2,T3,T4,roll_deg,pitch_deg,reading_delay_s,reading_time_jitter_s" ] \
  || fail "inclinometer header: $(head -1 "$TMP/i.csv")"
grep -q "inclinometer on" "$TMP/err.txt" || fail "inclinometer not reported"
# Within 1 deg of the truth (sigma 0.1, the lag and the hold add a little).
paste -d, "$TMP/i.csv" "$TMP/it.csv" | awk -F, 'NR > 1 { a = $6 - $16; b = $7 - $17;
  if (a > 1 || a < -1 || b > 1 || b < -1) exit 1 }' || fail "inclinometer far from the truth"
# Off the paper's ranges: a note, not an error.
"$APP" --layout="$LAYOUT" --seam=rolls --seam_wavelength=10 --readings="$TMP/n.csv" \
  --truth="$TMP/nt.csv" 2> "$TMP/err.txt" || fail "10 ft rolls refused"
grep -q "note: roll wavelength 10 ft outside IC 9254's 20-50 ft" "$TMP/err.txt" || fail "no wavelength note"

# Inch layout (the nominal one x 12 plus T5): the reference maneuvers are in
# feet and are converted, so the first T1 is 12 x 12.816005 = 153.79206 in.
"$APP" --layout="$SRC/data/layouts/ic9254_five_in.json" --maneuver=advance --errors=none \
  --readings="$TMP/in.csv" --truth="$TMP/int.csv" 2> "$TMP/err.txt" || fail "inch run: $(cat "$TMP/err.txt")"
awk -F, 'NR == 2 { d = $2 - 153.79206; if (d > 1e-4 || d < -1e-4 || $2 == "") exit 1 }' "$TMP/in.csv" \
  || fail "inch layout first T1: $(sed -n 2p "$TMP/in.csv")"
[ "$(sed -n 2p "$TMP/int.csv")" = "0.000000,120,0,0," ] || fail "inch truth: $(sed -n 2p "$TMP/int.csv")"
# Last sample 111.0 s of 111.11 s: x within 0.1 in of 50 ft = 600 in.
tail -1 "$TMP/int.csv" | awk -F, '$1 != "111.000000" || $2 < 599.9 || $2 > 600 { exit 1 }' \
  || fail "inch advance end: $(tail -1 "$TMP/int.csv")"

# Bad flags: non-zero exit, one line on stderr, no output files.
bad() {
  rm -f "$TMP/bad_r.csv" "$TMP/bad_t.csv"
  if "$APP" "$@" --readings="$TMP/bad_r.csv" --truth="$TMP/bad_t.csv" 2> "$TMP/err.txt"; then
    fail "accepted: $*"
  fi
  [ "$(wc -l < "$TMP/err.txt")" -eq 1 ] || fail "not one error line for $*: $(cat "$TMP/err.txt")"
  grep -q "wirepose_simulate:" "$TMP/err.txt" || fail "error not prefixed for $*"
  [ -e "$TMP/bad_r.csv" ] && fail "readings written for $*"
  [ -e "$TMP/bad_t.csv" ] && fail "truth written for $*"
  return 0
}
bad --layout="$LAYOUT" --maneuver=zigzag
bad --layout="$TMP/missing.json" --maneuver=advance
bad --maneuver=advance
bad --layout="$LAYOUT" --rate_hz=0
bad --layout="$LAYOUT" --rate_hz=-5
bad --layout="$LAYOUT" --rate_hz=nan
bad --layout="$LAYOUT" --fault=stuck:T9:10:0
bad --layout="$LAYOUT" --fault=melt:T1:10:0
bad --layout="$LAYOUT" --fault=jump:T1:ten:0
bad --layout="$LAYOUT" --fault=obstructed:T1:10:-1
bad --layout="$LAYOUT" --fault=jump:T1:10
bad --layout="$LAYOUT" --errors=some
bad --layout="$LAYOUT" --transducer=perfect
bad --layout="$LAYOUT" --sampling=sometimes
bad --layout="$LAYOUT" --adc=maybe
bad --layout="$LAYOUT" --linearity_pct_fs=-3
bad --layout="$LAYOUT" --errors=none --adc_noise_lsb=0.5
bad --layout="$LAYOUT" extra_argument
bad --layout="$LAYOUT" --seam=hilly
bad --layout="$LAYOUT" --seam=gradient --seam_slope_deg=46
bad --layout="$LAYOUT" --seam=gradient --seam_slope_deg=-1
bad --layout="$LAYOUT" --seam=gradient --seam_slope_deg=nan
bad --layout="$LAYOUT" --seam=gradient --seam_direction_deg=inf
bad --layout="$LAYOUT" --seam=rolls
bad --layout="$LAYOUT" --seam=rolls --seam_wavelength=0
bad --layout="$LAYOUT" --seam=rolls --seam_wavelength=-30
bad --layout="$LAYOUT" --seam=rolls --seam_wavelength=nan
bad --layout="$LAYOUT" --seam=rolls --seam_wavelength=30,abc
bad --layout="$LAYOUT" --seam=rolls --seam_wavelength=20,30,40,50,60
bad --layout="$LAYOUT" --seam=rolls --seam_wavelength=30 --seam_roll_slope_deg=50
bad --layout="$LAYOUT" --seam=rolls --seam_wavelength=30 --seam_roll_direction=z
bad --layout="$LAYOUT" --seam=gradient+rolls --seam_slope_deg=30 --seam_roll_slope_deg=30 --seam_wavelength=30
bad --layout="$LAYOUT" --seam_slope_deg=3
bad --layout="$LAYOUT" --seam=gradient --seam_wavelength=30
bad --layout="$LAYOUT" --inclinometer_sigma_deg=0.2
bad --layout="$LAYOUT" --inclinometer --inclinometer_sigma_deg=-1
bad --layout="$LAYOUT" --inclinometer --inclinometer_lag_s=nan
bad --layout="$LAYOUT" --inclinometer --inclinometer_roll_offset_deg=50
printf 't,x,y,heading_deg\n0,10,0,0\n0,11,0,0\n' > "$TMP/back.csv"
bad --layout="$LAYOUT" --maneuver="$TMP/back.csv"
if "$APP" --layout="$LAYOUT" --truth="$TMP/x.csv" 2> /dev/null; then fail "no --readings accepted"; fi
echo "PASS"
