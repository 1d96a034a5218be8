#!/usr/bin/env bash
# Bad input against every app: $1 = bin dir, $2 = source root (exit 0 = all pass).
#
# FORMATS.md and the preamble: on bad input an app prints ONE clear error line on
# stderr, exits non-zero, never crashes (no signal, sanitizer report, CHECK
# failure or uncaught exception), never hangs, and never leaves a partial output
# file: an output that did not exist before a failed run does not exist after it
# (nor does any temporary beside it), one that did exist is unchanged. --help of
# every app exits 0 and describes the app's own flags only (not glog's).
#
# Each case runs under `timeout 20` with its outputs in a fresh directory $O.
set -u
BIN="$1"
SRC="$2"
W="$(mktemp -d)"
chmod 755 "$W"  # the read-only-directory cases may run as an unprivileged user
trap 'chmod -R u+w "$W" 2> /dev/null; rm -rf "$W"' EXIT
O="$W/o"
FAILS=0
CASES=0
fail() { echo "FAIL: $*" >&2; FAILS=$((FAILS + 1)); }

EST="$BIN/wirepose_estimate"
SIM="$BIN/wirepose_simulate"
CAL="$BIN/wirepose_calibrate"
LAY="$BIN/wirepose_layout"
UWB="$BIN/wirepose_uwb_convert"
CMP="$BIN/wirepose_compare"
for app in "$EST" "$SIM" "$CAL" "$LAY" "$UWB" "$CMP"; do
  [ -x "$app" ] || { echo "FAIL: $app not built" >&2; exit 1; }
done
NOMINAL="$SRC/data/layouts/ic9254_nominal.json"
UWB_LAYOUT="$SRC/data/layouts/uwb_planar_rbl.json"
PROBLEM="$SRC/data/layout_problems/ic9254_reference.json"
BENCH="$SRC/data/calibration/ic9254_appendix_a.csv"
UWB_CSV="$SRC/tests/realdata/data/uwb_short.csv"
MOCAP_CSV="$SRC/tests/realdata/data/mocap_short.csv"

# Running as root ignores directory permissions: run the read-only-directory
# cases as `nobody` when we can, skip them otherwise.
AS_USER=()
RO_OK=1
if [ "$(id -u)" = 0 ]; then
  if setpriv --reuid=65534 --regid=65534 --clear-groups true 2> /dev/null; then
    AS_USER=(setpriv --reuid=65534 --regid=65534 --clear-groups)
  else
    RO_OK=0
  fi
fi

# ---------------------------------------------------------------- fixtures
D="$W/d"
mkdir -p "$D" "$D/adir"
: > "$D/empty"
# Binary garbage, deterministic: every byte value, NULs and high bytes.
awk 'BEGIN { for (r = 0; r < 16; ++r) for (i = 0; i < 256; ++i) printf "%c", (i * 7 + r) % 256 }' \
  > "$D/garbage" 2> /dev/null
printf '\x00\x01\x02\xff\xfe\xfd\x89PNG\r\n\x1a\n\x00\x00' >> "$D/garbage"

# Readings of the nominal layout (SCENARIO.md: A1 = (0,-4,4), A2 = (0,4,4),
# M9 = (0,4,3.5), M10 = (0,-4,3.5)) at x = 10 + 0.1 i, y = 0, heading 0:
# T1 = A1-M9 = T4 = A2-M10 = |(x, 8, 0.5)|, T2 = A1-M10 = T3 = A2-M9 = |(x, 0, 0.5)|.
awk 'BEGIN { print "t,T1,T2,T3,T4";
  for (i = 0; i < 10; ++i) { x = 10 + 0.1 * i; a = sqrt(x * x + 64.25); b = sqrt(x * x + 0.25);
    printf "%.1f,%.6f,%.6f,%.6f,%.6f\n", 0.2 * i, a, b, b, a } }' > "$D/good.csv"
GOOD_ROW="$(sed -n 2p "$D/good.csv")"
good_rows() { sed -n 2,4p "$D/good.csv"; }
mk_readings() {  # mk_readings NAME HEADER ROW... : header, two good rows, then the rows
  local name="$1" header="$2"; shift 2
  { echo "$header"; sed -n 2,3p "$D/good.csv"; for r in "$@"; do echo "$r"; done; } > "$D/$name"
}
mk_readings r_fields3.csv "t,T1,T2,T3,T4" "0.6,10.1,10.2,10.3"
mk_readings r_fields6.csv "t,T1,T2,T3,T4" "0.6,10.1,10.2,10.3,10.4,10.5"
mk_readings r_t_text.csv "t,T1,T2,T3,T4" "abc,12.8,10.0,10.0,12.8"
mk_readings r_t_nan.csv "t,T1,T2,T3,T4" "nan,12.8,10.0,10.0,12.8"
mk_readings r_t_inf.csv "t,T1,T2,T3,T4" "inf,12.8,10.0,10.0,12.8"
mk_readings r_t_back.csv "t,T1,T2,T3,T4" "0.1,12.8,10.0,10.0,12.8"
mk_readings r_val_text.csv "t,T1,T2,T3,T4" "0.6,12.8,ten,10.0,12.8"
mk_readings r_val_trail.csv "t,T1,T2,T3,T4" "0.6,12.8,10.0ft,10.0,12.8"
mk_readings r_nul.csv "t,T1,T2,T3,T4" "$(printf '0.6,12.8,10.0,10.0,12.8\x01')"
printf 't,T1,T2,T3\n0.0,12.8,10.0,10.0\n' > "$D/r_missing_col.csv"
printf 't,T1,T2,T2,T4\n0.0,12.8,10.0,10.0,12.8\n' > "$D/r_dup_col.csv"
printf 'T1,T2,T3,T4\n12.8,10.0,10.0,12.8\n' > "$D/r_no_t.csv"
printf '\n\n  \n' > "$D/r_blank.csv"
printf 't,T1,T2,T3,T4\n' > "$D/r_header_only.csv"
sed 's/$/\r/' "$D/good.csv" > "$D/r_crlf.csv"
# Readings with odd but legal values: missing (empty / nan), inf, negative,
# huge. Each row must give a pose row, never a crash, and never an `ok` row
# with a non-finite pose.
{ head -n 4 "$D/good.csv"
  echo "0.6,,10.1,10.1,"
  echo "0.8,nan,nan,nan,nan"
  echo "1.0,inf,10.1,10.1,12.9"
  echo "1.2,-inf,10.1,10.1,12.9"
  echo "1.4,-5,10.1,10.1,12.9"
  echo "1.6,1e300,10.1,10.1,12.9"
  echo "1.8,1e308,1e308,1e308,1e308"
  echo "2.0,-1e308,-1e308,-1e308,-1e308"
  echo "2.2,0,0,0,0"
  echo "2.4,12.9,10.1,10.1,12.9"
  echo "1e15,12.9,10.1,10.1,12.9"
  echo "1e300,12.9,10.1,10.1,12.9"
} > "$D/r_odd_values.csv"

# Layouts: take the nominal one apart with small text edits.
nominal_with() {  # nominal_with NAME SED_EXPR
  sed -e "$2" "$NOMINAL" > "$D/$1"
}
nominal_with l_nan.json 's/"range": 62.5/"range": NaN/'
nominal_with l_nan_string.json '0,/"range": 62.5/s//"range": "NaN"/'
nominal_with l_inf_overflow.json '0,/"xyz": \[0.0, -4.0, 4.0\]/s//"xyz": [1e999, -4.0, 4.0]/'
nominal_with l_range_string.json '0,/"range": 62.5/s//"range": "62.5"/'
nominal_with l_range_neg.json '0,/"range": 62.5/s//"range": -62.5/'
nominal_with l_sigma_zero.json '0,/"sigma": 0.0208/s//"sigma": 0/'
nominal_with l_xyz_four.json '0,/"xyz": \[0.0, -4.0, 4.0\]/s//"xyz": [0.0, -4.0, 4.0, 1.0]/'
nominal_with l_xyz_string.json '0,/"xyz": \[0.0, -4.0, 4.0\]/s//"xyz": "0,-4,4"/'
nominal_with l_xyz_null.json '0,/"xyz": \[0.0, -4.0, 4.0\]/s//"xyz": [null, -4.0, 4.0]/'
nominal_with l_units.json 's/"units": "ft"/"units": "furlong"/'
nominal_with l_units_num.json 's/"units": "ft"/"units": 3/'
nominal_with l_anchor_ref.json '0,/"anchor": "A1"/s//"anchor": "A9"/'
nominal_with l_dup_anchor.json 's/"id": "A2"/"id": "A1"/'
nominal_with l_dup_transducer.json 's/"id": "T2"/"id": "T1"/'
nominal_with l_id_t.json 's/"id": "T2"/"id": "t"/'
nominal_with l_id_num.json 's/"id": "T2"/"id": 2/'
nominal_with l_slope_zero.json 's/"slope_v_per_unit": 0.155364/"slope_v_per_unit": 0/'
nominal_with l_truncated.json '12,$d'
nominal_with l_coincident.json 's/"xyz": \[0.0, 4.0, 4.0\]/"xyz": [0.0, -4.0, 4.0]/'
nominal_with l_huge.json 's/"xyz": \[0.0, -4.0, 4.0\]/"xyz": [1e300, -4.0, 4.0]/; s/"xyz": \[0.0, 4.0, 4.0\]/"xyz": [1e300, 4.0, 4.0]/'
nominal_with l_no_cal.json 's/"calibration": {[^}]*}}/"scale": 1.0}/' 
# Typo'd keys (issue 17: "zero_lenght" loaded without complaint) and the
# survey priors' bad values (issue 11); an "x-" key is a comment.
nominal_with l_typo_zero.json '0,/"zero_length": 0.0/s//"zero_lenght": 0.0/'
nominal_with l_typo_anchor.json '0,/"xyz": \[0.0, 4.0, 4.0\]/s//"xyz": [0.0, 4.0, 4.0], "xyz_sigam": [0.1, 0.1, 0]/'
nominal_with l_typo_top.json 's/"units": "ft"/"units": "ft", "anchor": []/'
nominal_with l_comment.json 's/"units": "ft"/"units": "ft", "x-note": {"surveyed by": "J. Doe", "n": 3}/'
nominal_with l_prior_neg.json '0,/"zero_length": 0.0/s//"zero_length": 0.0, "zero_length_sigma": -0.1/'
nominal_with l_prior_nan.json '0,/"zero_length": 0.0/s//"zero_length": 0.0, "scale_sigma": "NaN"/'
nominal_with l_prior_units.json '0,/"xyz": \[0.0, 4.0, 4.0\]/s//"xyz": [0.0, 4.0, 4.0], "xyz_sigma": [0.1, 500, 0]/'
echo '[1, 2, 3]' > "$D/l_array.json"
echo '"just a string"' > "$D/l_string.json"
echo '{}' > "$D/l_object.json"
echo '{"name": "x", "units": "ft", "anchors": {}, "attachments": [], "transducers": []}' \
  > "$D/l_anchors_obj.json"
echo '{"name": "x", "units": "ft", "anchors": [], "attachments": [], "transducers": []}' \
  > "$D/l_none.json"
awk 'BEGIN { for (i = 0; i < 200000; ++i) printf "["; for (i = 0; i < 200000; ++i) printf "]"; print "" }' \
  > "$D/l_deep.json"
awk 'BEGIN { printf "{\"units\": \"ft\", \"deep\": "; for (i = 0; i < 100000; ++i) printf "{\"a\": "; \
  printf "1"; for (i = 0; i < 100000; ++i) printf "}"; print "}" }' > "$D/l_deep_obj.json"
# Degenerate geometry (valid JSON and ids): three cables on one anchor, and
# three anchors on one line with one attachment.
cat > "$D/l_one_anchor.json" << 'EOF'
{"name": "one-anchor", "units": "ft",
 "anchors": [{"id": "A1", "xyz": [0.0, 0.0, 4.0]}],
 "attachments": [{"id": "M1", "xyz": [0.0, 4.0, 3.5]}, {"id": "M2", "xyz": [0.0, -4.0, 3.5]},
                 {"id": "M3", "xyz": [5.0, 0.0, 3.5]}],
 "transducers": [
  {"id": "T1", "anchor": "A1", "attachment": "M1", "range": 62.5, "sigma": 0.0208},
  {"id": "T2", "anchor": "A1", "attachment": "M2", "range": 62.5, "sigma": 0.0208},
  {"id": "T3", "anchor": "A1", "attachment": "M3", "range": 62.5, "sigma": 0.0208}]}
EOF
cat > "$D/l_one_attachment.json" << 'EOF'
{"name": "collinear", "units": "ft",
 "anchors": [{"id": "A1", "xyz": [0.0, -4.0, 4.0]}, {"id": "A2", "xyz": [0.0, 0.0, 4.0]},
             {"id": "A3", "xyz": [0.0, 4.0, 4.0]}],
 "attachments": [{"id": "M1", "xyz": [0.0, 0.0, 3.5]}],
 "transducers": [
  {"id": "T1", "anchor": "A1", "attachment": "M1", "range": 62.5, "sigma": 0.0208},
  {"id": "T2", "anchor": "A2", "attachment": "M1", "range": 62.5, "sigma": 0.0208},
  {"id": "T3", "anchor": "A3", "attachment": "M1", "range": 62.5, "sigma": 0.0208}]}
EOF
printf 't,T1,T2,T3\n0.0,10.0,10.0,10.0\n0.2,10.0,10.0,10.0\n0.4,10.1,10.0,10.1\n' > "$D/r_three.csv"

# ---------------------------------------------------------------- harness
reset_out() { chmod -R u+w "$O" 2> /dev/null; rm -rf "$O"; mkdir -p "$O"; }
snapshot() { (cd "$O" && find . -mindepth 1 -printf '%p %y %m\n' | sort && \
  find . -type f -exec md5sum {} + | sort); }
PRE=""      # space-separated files created in $O (content "GOOD <name>") before a case
SETUP=""    # a command run after PRE (e.g. chmod) before a case

# bad ID PATTERN CMD... : the command must fail cleanly. PATTERN is an extended
# regex the (single) stderr line must match.
bad() {
  local id="$1" pat="$2"; shift 2
  CASES=$((CASES + 1))
  reset_out
  local f
  for f in $PRE; do echo "GOOD $f" > "$O/$f"; done
  [ -n "$SETUP" ] && eval "$SETUP"
  local before after rc lines
  before="$(snapshot)"
  timeout 20 "$@" > "$W/stdout" 2> "$W/stderr" < /dev/null
  rc=$?
  after="$(snapshot)"
  PRE=""
  SETUP=""
  if [ "$rc" = 0 ]; then
    fail "$id: exit 0 on bad input; stderr: $(head -c 300 "$W/stderr")"; return
  fi
  if [ "$rc" = 124 ]; then fail "$id: timed out (hang)"; return; fi
  if [ "$rc" -ge 128 ]; then
    fail "$id: killed by signal $((rc - 128)); stderr: $(tail -c 300 "$W/stderr")"; return
  fi
  if grep -Eq 'Sanitizer|runtime error|Check failed|terminate called|Aborted|Segmentation' \
      "$W/stderr"; then
    fail "$id: crash report on stderr: $(grep -Em 2 'Sanitizer|runtime error|Check failed|terminate|Abort|Segm' "$W/stderr")"
  fi
  lines="$(grep -c . "$W/stderr")"
  if [ "$lines" != 1 ]; then
    fail "$id: $lines stderr lines, expected one error line: $(head -c 400 "$W/stderr" | tr '\n' '|')"
  elif ! grep -Eq -- "$pat" "$W/stderr"; then
    fail "$id: error line does not match /$pat/: $(cat "$W/stderr")"
  fi
  if [ "$before" != "$after" ]; then
    fail "$id: output directory changed by a failed run: before [$(echo $before)] after [$(echo $after)]"
  fi
}

# ok ID CMD... : the command must succeed (used for legal-but-odd input).
ok() {
  local id="$1"; shift
  CASES=$((CASES + 1))
  timeout 20 "$@" > "$W/stdout" 2> "$W/stderr" < /dev/null
  local rc=$?
  if [ "$rc" != 0 ]; then
    fail "$id: exit $rc; stderr: $(head -c 400 "$W/stderr" | tr '\n' '|')"
    return 1
  fi
  if grep -Eq 'Sanitizer|runtime error|Check failed|terminate called' "$W/stderr"; then
    fail "$id: crash report on stderr: $(head -c 300 "$W/stderr")"
  fi
  return 0
}

# help APP KEYFLAG : --help exits 0 within the time limit, names the app's key
# flag, and does not dump glog's flags.
help_check() {
  local app="$1" key="$2" name
  name="$(basename "$app")"
  CASES=$((CASES + 1))
  timeout 20 "$app" --help > "$W/help" 2>&1 < /dev/null
  local rc=$?
  [ "$rc" = 0 ] || { fail "$name --help: exit $rc"; return; }
  grep -q -- "$key" "$W/help" || fail "$name --help does not describe $key"
  if grep -q -- "-logtostderr\|-stderrthreshold\|-flagfile" "$W/help"; then
    fail "$name --help dumps gflags/glog's own flags ($(wc -l < "$W/help") lines; expected the app's flags only, as wirepose_estimate --help does)"
  fi
}

# Generic command-line abuse shared by every app: an unknown flag, a stray
# positional argument, a flag of the wrong type.
generic() {
  local app="$1" name
  name="$(basename "$app")"
  bad "$name unknown flag" "unknown command line flag 'no_such_flag'" "$app" --no_such_flag=1
  bad "$name positional" 'unexpected argument' "$app" stray_argument
}

# ================================================================ --help
help_check "$EST" "--readings"
help_check "$SIM" "--maneuver"
help_check "$CAL" "--bench"
help_check "$LAY" "--problem"
help_check "$UWB" "--mocap"
help_check "$CMP" "--truth"
for app in "$EST" "$SIM" "$CAL" "$LAY" "$UWB" "$CMP"; do generic "$app"; done

# ================================================================ wirepose_estimate
E() { bad "estimate: $1" "^wirepose_estimate: .*$2" "$EST" "${@:3}"; }
P="--poses=$O/poses.csv"
R="--readings=$D/good.csv"
E "no flags" "--layout is required" 
E "no --layout" "--layout is required" $R $P
E "--layout empty value" "--layout is required" --layout= $R $P
E "--loss bogus" "--loss=bogus" --layout="$NOMINAL" $R $P --loss=bogus
bad "estimate: --volts=maybe" "volts" "$EST" --layout="$NOMINAL" $R $P --volts=maybe
bad "estimate: --recovery_samples=abc" "recovery_samples" "$EST" --layout="$NOMINAL" $R $P \
  --recovery_samples=abc
# Numeric options out of their domain are refused before any row is read.
E "--false_alarm_probability=2" "false_alarm" --layout="$NOMINAL" $R $P --false_alarm_probability=2
E "--loss_scale=-1" "loss_scale" --layout="$NOMINAL" $R $P --loss_scale=-1
E "--max_gap_s=nan" "max_gap" --layout="$NOMINAL" $R $P --max_gap_s=nan
E "--reading_delay_s=-1" "reading_delay_s" --layout="$NOMINAL" $R $P --reading_delay_s=-1
E "--reading_time_jitter_s=inf" "reading_time_jitter_s" --layout="$NOMINAL" $R $P \
  --reading_time_jitter_s=inf
E "--white_error_fraction=nan" "white_error_fraction" --layout="$NOMINAL" $R $P \
  --white_error_fraction=nan
E "--heading_alert_limit_deg=-1" "alert limits" --layout="$NOMINAL" $R $P \
  --heading_alert_limit_deg=-1
# The layout file.
E "layout missing" "nonexistent.json" --layout="$D/nonexistent.json" $R $P
E "layout is a directory" "adir" --layout="$D/adir" $R $P
E "layout empty" "empty" --layout="$D/empty" $R $P
E "layout garbage" "garbage.*JSON" --layout="$D/garbage" $R $P
E "layout truncated" "l_truncated.json.*JSON" --layout="$D/l_truncated.json" $R $P
E "layout NaN literal" "l_nan.json.*JSON" --layout="$D/l_nan.json" $R $P
E "layout \"NaN\" string" "l_nan_string.json.*range" --layout="$D/l_nan_string.json" $R $P
E "layout 1e999" "l_inf_overflow.json.*(xyz|finite|overflow)" --layout="$D/l_inf_overflow.json" $R $P
E "layout range string" "l_range_string.json.*range" --layout="$D/l_range_string.json" $R $P
E "layout range < 0" "l_range_neg.json.*range" --layout="$D/l_range_neg.json" $R $P
E "layout sigma 0" "l_sigma_zero.json.*sigma" --layout="$D/l_sigma_zero.json" $R $P
E "layout xyz 4 numbers" "l_xyz_four.json.*xyz" --layout="$D/l_xyz_four.json" $R $P
E "layout xyz string" "l_xyz_string.json.*xyz" --layout="$D/l_xyz_string.json" $R $P
E "layout xyz null" "l_xyz_null.json.*xyz" --layout="$D/l_xyz_null.json" $R $P
E "layout units unknown" "l_units.json.*units" --layout="$D/l_units.json" $R $P
E "layout units number" "l_units_num.json.*units" --layout="$D/l_units_num.json" $R $P
E "layout anchor ref" "l_anchor_ref.json.*A9" --layout="$D/l_anchor_ref.json" $R $P
E "layout duplicate anchor" "l_dup_anchor.json.*duplicate" --layout="$D/l_dup_anchor.json" $R $P
E "layout duplicate transducer" "l_dup_transducer.json.*duplicate" \
  --layout="$D/l_dup_transducer.json" $R $P
E "layout transducer id t" "l_id_t.json.*reserved" --layout="$D/l_id_t.json" $R $P
E "layout typo zero_lenght" \
  'l_typo_zero.json: transducers\[0\]\.zero_lenght: unknown key \(did you mean "zero_length"\?\)' \
  --layout="$D/l_typo_zero.json" $R $P
E "layout typo xyz_sigam" \
  'l_typo_anchor.json: anchors\[1\]\.xyz_sigam: unknown key \(did you mean "xyz_sigma"\?\)' \
  --layout="$D/l_typo_anchor.json" $R $P
E "layout typo top-level anchor" \
  'l_typo_top.json: anchor: unknown key \(did you mean "anchors"\?\)' --layout="$D/l_typo_top.json" $R $P
ok "estimate: layout with an x- comment" "$EST" --layout="$D/l_comment.json" $R $P
E "layout prior negative" 'l_prior_neg.json: transducers\[0\]\.zero_length_sigma: .*>= 0' \
  --layout="$D/l_prior_neg.json" $R $P
E "layout prior NaN" 'l_prior_nan.json: transducers\[0\]\.scale_sigma: .*number' \
  --layout="$D/l_prior_nan.json" $R $P
E "layout prior beyond the units" 'l_prior_units.json: anchors\[1\]\.xyz_sigma' \
  --layout="$D/l_prior_units.json" $R $P
# Every app reads a layout through the same strict reader.
bad "simulate: layout typo zero_lenght" \
  '^wirepose_simulate: .*l_typo_zero.json: transducers\[0\]\.zero_lenght: unknown key' \
  "$SIM" --layout="$D/l_typo_zero.json" --readings="$O/r.csv" --truth="$O/t.csv"
bad "calibrate: layout typo zero_lenght" \
  '^wirepose_calibrate: .*l_typo_zero.json: transducers\[0\]\.zero_lenght: unknown key' \
  "$CAL" --layout="$D/l_typo_zero.json" --readings="$D/good.csv" --solve=zero_length \
  --out="$O/cal.json"
E "layout id number" "l_id_num.json.*id" --layout="$D/l_id_num.json" $R $P
E "layout slope 0" "l_slope_zero.json.*slope" --layout="$D/l_slope_zero.json" $R $P
E "layout coincident anchors" "l_coincident.json.*coincides" --layout="$D/l_coincident.json" $R $P
E "layout top-level array" "l_array.json.*object" --layout="$D/l_array.json" $R $P
E "layout top-level string" "l_string.json.*object" --layout="$D/l_string.json" $R $P
E "layout {}" "l_object.json.*(units|anchors)" --layout="$D/l_object.json" $R $P
E "layout anchors object" "l_anchors_obj.json.*anchors" --layout="$D/l_anchors_obj.json" $R $P
E "layout no transducers" "l_none.json.*transducers" --layout="$D/l_none.json" $R $P
E "layout deep array" "l_deep.json" --layout="$D/l_deep.json" $R $P
E "layout deep object" "l_deep_obj.json" --layout="$D/l_deep_obj.json" $R $P
# The readings file.
L="--layout=$NOMINAL"
E "readings missing" "nonexistent.csv" $L --readings="$D/nonexistent.csv" $P
E "readings is a directory" "adir" $L --readings="$D/adir" $P
E "readings empty" "empty.*(empty|header)" $L --readings="$D/empty" $P
E "readings blank lines" "r_blank.csv.*(empty|header)" $L --readings="$D/r_blank.csv" $P
E "readings stdin empty" "stdin.*(empty|header)" $L --readings=- $P
E "readings --readings=" "readings" $L --readings= $P
E "readings garbage" "garbage:1" $L --readings="$D/garbage" $P
E "readings control byte" "r_nul.csv:4.*byte" $L --readings="$D/r_nul.csv" $P --strict
E "readings missing column" "r_missing_col.csv:1.*T4" $L --readings="$D/r_missing_col.csv" $P
E "readings duplicate column" "r_dup_col.csv:1.*duplicate" $L --readings="$D/r_dup_col.csv" $P
E "readings no t column" "r_no_t.csv:1.*t" $L --readings="$D/r_no_t.csv" $P
E "readings 3 fields" "r_fields3.csv:4.*fields" $L --readings="$D/r_fields3.csv" $P --strict
E "readings 6 fields" "r_fields6.csv:4.*fields" $L --readings="$D/r_fields6.csv" $P --strict
E "readings t text" "r_t_text.csv:4.*abc" $L --readings="$D/r_t_text.csv" $P --strict
E "readings t nan" "r_t_nan.csv:4.*nan" $L --readings="$D/r_t_nan.csv" $P --strict
E "readings t inf" "r_t_inf.csv:4.*inf" $L --readings="$D/r_t_inf.csv" $P --strict
E "readings t backwards" "r_t_back.csv:4.*backwards" $L --readings="$D/r_t_back.csv" $P --strict
E "readings value text" "r_val_text.csv:4.*ten" $L --readings="$D/r_val_text.csv" $P --strict
E "readings value 10.0ft" "r_val_trail.csv:4.*10.0ft" $L --readings="$D/r_val_trail.csv" $P --strict
E "--volts without calibration" "calibration" --layout="$D/l_no_cal.json" $R $P --volts
# A failed run leaves an existing poses file as it was, and leaves no temporary.
PRE="poses.csv"
E "bad row keeps old poses" "r_t_back.csv:4" $L --readings="$D/r_t_back.csv" $P --strict
PRE="poses.csv"
E "bad layout keeps old poses" "l_truncated.json" --layout="$D/l_truncated.json" $R $P
# Output paths that cannot be written.
E "poses in missing directory" "nodir/poses.csv" $L $R --poses="$O/nodir/poses.csv"
SETUP="mkdir '$O/poses.csv'"
E "poses is a directory" "poses.csv" $L $R $P
if [ "$RO_OK" = 1 ]; then
  SETUP="mkdir '$O/ro'; chmod 555 '$O/ro'"
  bad "estimate: poses in read-only directory" "^wirepose_estimate: .*ro/poses.csv" \
    "${AS_USER[@]}" "$EST" $L $R --poses="$O/ro/poses.csv"
  SETUP="mkdir '$O/ro'; echo 'GOOD ro' > '$O/ro/poses.csv'; chmod 555 '$O/ro'"
  bad "estimate: old poses in read-only directory" "^wirepose_estimate: .*ro/poses.csv" \
    "${AS_USER[@]}" "$EST" $L $R --poses="$O/ro/poses.csv"
fi

# Without --strict a malformed data row becomes one `invalid` row with the
# reason in its message and the run goes on (issue 17: a garbled line ended
# the online stream): exit 0, one row out per row in, the reason named.
for bad_row in r_fields3:fields r_fields6:fields r_t_text:abc r_t_nan:nan r_t_inf:inf \
    r_t_back:backwards r_val_text:ten r_val_trail:10.0ft r_nul:byte; do
  f="${bad_row%%:*}"; why="${bad_row#*:}"
  reset_out
  if ok "estimate: survives $f" "$EST" $L --readings="$D/$f.csv" $P; then
    rows_in=$(($(grep -c . "$D/$f.csv") - 1))
    rows_out=$(($(wc -l < "$O/poses.csv") - 1))
    [ "$rows_in" = "$rows_out" ] || fail "estimate: survives $f: $rows_out rows out for $rows_in in"
    row4="$(sed -n 4p "$O/poses.csv")"
    case "$row4" in
      *,invalid,*"$f.csv:4"*"$why"*"the estimator's state is kept"*) ;;
      *) fail "estimate: survives $f: row 4 is not an invalid row naming $why: $row4" ;;
    esac
    grep -q "1 of them malformed" "$W/stderr" || fail "estimate: survives $f: summary: $(cat "$W/stderr")"
  fi
done
# A misspelt optional column (readings: reading_delay_s) would be ignored like
# any unknown column: the run goes on, and stderr names it with the column
# meant.
{ echo "t,T1,T2,T3,T4,readng_delay_s"; sed -n '2,$p' "$D/good.csv" | sed 's/$/,0.1/'; } \
  > "$D/r_typo_col.csv"
reset_out
if ok "estimate: readings column typo" "$EST" $L --readings="$D/r_typo_col.csv" $P; then
  grep -q 'r_typo_col.csv:1: column readng_delay_s: column not read (did you mean "reading_delay_s"?)' \
    "$W/stderr" || fail "estimate: readings column typo not named: $(head -c 300 "$W/stderr")"
fi
# Flags in the layout's units, or in metres: not both.
E "--max_speed and --max_speed_m_per_s" "max_speed and --max_speed_m_per_s" $L $R $P \
  --max_speed=0.54 --max_speed_m_per_s=0.16
E "--horizontal_alert_limit twice" "horizontal_alert_limit and --horizontal_alert_limit_m" $L $R $P \
  --horizontal_alert_limit=1 --horizontal_alert_limit_m=0.3
E "--accel_sigma twice" "accel_sigma and --accel_sigma_m_per_s2" $L $R $P \
  --accel_sigma=0.1 --accel_sigma_m_per_s2=0.03

# Legal input that must work.
reset_out
if ok "estimate: good readings" "$EST" $L $R $P; then
  [ "$(wc -l < "$O/poses.csv")" = 11 ] || fail "estimate: good readings: $(wc -l < "$O/poses.csv") lines"
  cp "$O/poses.csv" "$W/poses_lf.csv"
fi
# Outputs are ordinary files: created with the mode the umask gives (as `touch`
# would), not mkstemp's 0600, and a replaced file keeps its mode.
CASES=$((CASES + 1))
touch "$O/touched"
if [ -f "$O/poses.csv" ] && [ "$(stat -c %a "$O/poses.csv")" != "$(stat -c %a "$O/touched")" ]; then
  fail "estimate: new poses file has mode $(stat -c %a "$O/poses.csv"), expected $(stat -c %a "$O/touched") (umask $(umask))"
fi
chmod 644 "$O/poses.csv"
if timeout 20 "$EST" $L $R $P 2> /dev/null && [ "$(stat -c %a "$O/poses.csv")" != 644 ]; then
  fail "estimate: replacing a 644 poses file left mode $(stat -c %a "$O/poses.csv")"
fi
# CRLF line endings: the same poses as LF.
if ok "estimate: CRLF readings" "$EST" $L --readings="$D/r_crlf.csv" --poses="$O/crlf.csv"; then
  cmp -s "$O/crlf.csv" "$W/poses_lf.csv" || fail "estimate: CRLF readings give other poses than LF"
fi
# Header only: a valid, empty run (a poses header, no rows).
if ok "estimate: header only" "$EST" $L --readings="$D/r_header_only.csv" --poses="$O/h.csv"; then
  [ "$(wc -l < "$O/h.csv")" = 1 ] || fail "estimate: header only: $(wc -l < "$O/h.csv") lines out"
fi
# Missing, non-finite, negative and huge readings: one row each, no crash, and
# no `ok`/`excluded` row with a non-finite pose or sigma.
if ok "estimate: odd values" "$EST" $L --readings="$D/r_odd_values.csv" --poses="$O/odd.csv"; then
  rows_in=$(($(wc -l < "$D/r_odd_values.csv") - 1))
  rows_out=$(($(wc -l < "$O/odd.csv") - 1))
  [ "$rows_in" = "$rows_out" ] || fail "estimate: odd values: $rows_out rows out for $rows_in"
  bad_rows="$(awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) c[$i] = i; next }
    { s = $(c["status"]);
      if (s != "ok" && s != "excluded" && s != "alarm" && s != "invalid") print NR ": status " s;
      if (s == "ok" || s == "excluded")
        for (k in c) if (k ~ /^(x|y|heading_deg|sigma_x|sigma_y|sigma_heading_deg)$/ &&
                         tolower($(c[k])) ~ /nan|inf/) print NR ": " s " with " k "=" $(c[k]) }' \
      "$O/odd.csv")"
  [ -z "$bad_rows" ] || fail "estimate: odd values: $(echo "$bad_rows" | head -5 | tr '\n' '|')"
fi
# Degenerate geometry: three cables on one anchor cannot fix a heading and a
# position... each row must come out, flagged (not `ok`), or the layout refused.
for lay in l_one_anchor.json l_one_attachment.json; do
  CASES=$((CASES + 1))
  timeout 20 "$EST" --layout="$D/$lay" --readings="$D/r_three.csv" --poses="$O/deg.csv" \
    > /dev/null 2> "$W/stderr" < /dev/null
  rc=$?
  if [ "$rc" -ge 124 ]; then
    fail "estimate: $lay: exit $rc (crash or hang): $(tail -c 300 "$W/stderr")"
  elif [ "$rc" = 0 ]; then
    n_ok="$(awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) c[$i] = i; next }
      $(c["status"]) == "ok" || $(c["status"]) == "excluded"' "$O/deg.csv" | wc -l)"
    [ "$n_ok" = 0 ] || fail "estimate: $lay: $n_ok unobservable poses reported as ok/excluded: $(sed -n 2p "$O/deg.csv")"
  elif [ "$(grep -c . "$W/stderr")" != 1 ]; then
    fail "estimate: $lay refused without one error line: $(head -c 300 "$W/stderr")"
  fi
  rm -f "$O/deg.csv"
done
# Huge but finite coordinates: no crash, no `ok` row with a non-finite pose.
CASES=$((CASES + 1))
timeout 20 "$EST" --layout="$D/l_huge.json" $R --poses="$O/huge.csv" > /dev/null 2> "$W/stderr" < /dev/null
rc=$?
if [ "$rc" -ge 124 ]; then
  fail "estimate: l_huge.json: exit $rc: $(tail -c 300 "$W/stderr")"
elif [ "$rc" = 0 ] && awk -F, 'NR > 1 && ($0 ~ /nan|inf/) && ($0 ~ /,ok,|,excluded,/)' \
    "$O/huge.csv" | grep -q .; then
  fail "estimate: l_huge.json: ok row with a non-finite pose"
fi

# ================================================================ wirepose_simulate
S() { bad "simulate: $1" "^wirepose_simulate: .*$2" "$SIM" "${@:3}"; }
RT="--readings=$O/r.csv --truth=$O/t.csv"
S "no flags" "--layout is required"
S "no --readings" "--readings is required" --layout="$NOMINAL" --truth="$O/t.csv"
S "no --truth" "--truth is required" --layout="$NOMINAL" --readings="$O/r.csv"
S "same file" "same file" --layout="$NOMINAL" --readings="$O/r.csv" --truth="$O/r.csv"
S "rate 0" "rate_hz" --layout="$NOMINAL" $RT --rate_hz=0
S "rate -5" "rate_hz" --layout="$NOMINAL" $RT --rate_hz=-5
S "rate nan" "rate_hz" --layout="$NOMINAL" $RT --rate_hz=nan
bad "simulate: rate text" "illegal value 'fast'.*rate_hz" "$SIM" --layout="$NOMINAL" $RT --rate_hz=fast
bad "simulate: seed -1" "illegal value '-1'.*seed" "$SIM" --layout="$NOMINAL" $RT --seed=-1
S "errors bogus" "--errors=bogus" --layout="$NOMINAL" $RT --errors=bogus
S "transducer bogus" "--transducer=bogus" --layout="$NOMINAL" $RT --transducer=bogus
S "adc bogus" "--adc=maybe" --layout="$NOMINAL" $RT --adc=maybe
S "sampling bogus" "--sampling=bogus" --layout="$NOMINAL" $RT --sampling=bogus
S "linearity 200" "linearity" --layout="$NOMINAL" $RT --linearity_pct_fs=200
S "fault bogus" "--fault" --layout="$NOMINAL" $RT --fault=bogus
S "fault unknown transducer" "--fault.*T9" --layout="$NOMINAL" $RT --fault=stuck:T9:10:0
S "fault bad time" "--fault" --layout="$NOMINAL" $RT --fault=stuck:T1:abc:0
S "fault nan size" "--fault" --layout="$NOMINAL" $RT --fault=jump:T1:10:nan
S "layout missing" "nonexistent.json" --layout="$D/nonexistent.json" $RT
S "layout directory" "adir" --layout="$D/adir" $RT
S "layout garbage" "garbage" --layout="$D/garbage" $RT
S "layout deep" "l_deep.json" --layout="$D/l_deep.json" $RT
S "layout xyz string" "xyz" --layout="$D/l_xyz_string.json" $RT
S "maneuver missing file" "--maneuver=" --layout="$NOMINAL" $RT --maneuver="$D/nonexistent.csv"
S "maneuver directory" "--maneuver=" --layout="$NOMINAL" $RT --maneuver="$D/adir"
S "maneuver empty" "--maneuver=" --layout="$NOMINAL" $RT --maneuver="$D/empty"
S "maneuver garbage" "--maneuver=" --layout="$NOMINAL" $RT --maneuver="$D/garbage"
printf 't,x,y,heading_deg\n0,10,0,0\n1,abc,0,0\n' > "$D/m_text.csv"
printf 't,x,y,heading_deg\n0,10,0,0\n1,nan,0,0\n' > "$D/m_nan.csv"
printf 't,x,y,heading_deg\n0,10,0,0\n-1,11,0,0\n' > "$D/m_back.csv"
printf 't,x,y\n0,10,0\n1,11,0\n' > "$D/m_nohead.csv"
printf 't,x,y,heading_deg\n0,10,0,0\n1,11,0\n' > "$D/m_fields.csv"
printf 't,x,y,heading_deg\n' > "$D/m_header.csv"
printf 't,x,y,heading_deg\n0,10,0,0\n1e12,11,0,0\n' > "$D/m_long.csv"
S "maneuver text value" "m_text.csv" --layout="$NOMINAL" $RT --maneuver="$D/m_text.csv"
S "maneuver nan value" "m_nan.csv" --layout="$NOMINAL" $RT --maneuver="$D/m_nan.csv"
S "maneuver time backwards" "m_back.csv" --layout="$NOMINAL" $RT --maneuver="$D/m_back.csv"
S "maneuver no heading column" "m_nohead.csv.*heading_deg" --layout="$NOMINAL" $RT \
  --maneuver="$D/m_nohead.csv"
S "maneuver wrong field count" "m_fields.csv:3" --layout="$NOMINAL" $RT --maneuver="$D/m_fields.csv"
S "maneuver header only" "m_header.csv" --layout="$NOMINAL" $RT --maneuver="$D/m_header.csv"
# Far too many samples: refused up front, not a hang or an out-of-memory kill.
S "maneuver 1e12 s long" "(samples|long|rate|m_long)" --layout="$NOMINAL" $RT --maneuver="$D/m_long.csv"
S "rate 1e6 Hz" "(samples|rate)" --layout="$NOMINAL" $RT --rate_hz=1e6
# Outputs: both files or neither.
S "readings in missing directory" "nodir" --layout="$NOMINAL" --readings="$O/nodir/r.csv" --truth="$O/t.csv"
S "truth in missing directory" "nodir" --layout="$NOMINAL" --readings="$O/r.csv" --truth="$O/nodir/t.csv"
PRE="r.csv t.csv"
SETUP="rm '$O/t.csv'; mkdir '$O/t.csv'"
S "truth is a directory" "t.csv" --layout="$NOMINAL" $RT
PRE="r.csv t.csv"
S "bad fault keeps old outputs" "--fault" --layout="$NOMINAL" $RT --fault=stuck:T9:10:0
if [ "$RO_OK" = 1 ]; then
  SETUP="chmod 777 '$O'; mkdir '$O/ro'; chmod 555 '$O/ro'"
  bad "simulate: truth in read-only directory" "^wirepose_simulate: .*ro/t.csv" \
    "${AS_USER[@]}" "$SIM" --layout="$NOMINAL" --readings="$O/r.csv" --truth="$O/ro/t.csv"
fi

# ================================================================ wirepose_calibrate
C() { bad "calibrate: $1" "^wirepose_calibrate: .*$2" "$CAL" "${@:3}"; }
BST="--bench_step_travel=3:375"  # appendix A's misprint: no warnings before the error line
C "no flags" "--bench"
C "bench and layout" "not both" --bench="$BENCH" --layout="$NOMINAL" --out="$O/x.json"
C "bench no --out" "--out" --bench="$BENCH"
C "bench missing" "nonexistent.csv" --bench="$D/nonexistent.csv" --out="$O/b.json"
C "bench directory" "adir" --bench="$D/adir" --out="$O/b.json"
C "bench empty" "empty" --bench="$D/empty" --out="$O/b.json"
C "bench garbage" "garbage" --bench="$D/garbage" --out="$O/b.json"
head -n 1 "$BENCH" > "$D/b_header.csv"
C "bench header only" "b_header.csv" --bench="$D/b_header.csv" --out="$O/b.json"
{ head -n 3 "$BENCH"; echo "1,4,562.50,nan,7.319,5"; tail -n +5 "$BENCH"; } > "$D/b_nan.csv"
C "bench nan volts" "b_nan.csv:4" --bench="$D/b_nan.csv" --out="$O/b.json"
{ head -n 3 "$BENCH"; echo "1,4,562.50"; tail -n +5 "$BENCH"; } > "$D/b_fields.csv"
C "bench wrong field count" "b_fields.csv:4" --bench="$D/b_fields.csv" --out="$O/b.json"
{ head -n 3 "$BENCH"; echo "1,4,562.50,abc,7.319,5"; tail -n +5 "$BENCH"; } > "$D/b_text.csv"
C "bench text volts" "b_text.csv:4" --bench="$D/b_text.csv" --out="$O/b.json"
{ head -n 1 "$BENCH"; echo "1,1,0.00,0.035,0.035,0"; } > "$D/b_one.csv"
C "bench one point" "(point|step|fit|b_one)" --bench="$D/b_one.csv" --out="$O/b.json"
{ head -n 1 "$BENCH"; for s in 1 2 3; do echo "1,$s,100.00,2.0,2.0,0"; done; } > "$D/b_same.csv"
C "bench all travels equal" "(travel|fit|b_same|degenerate)" --bench="$D/b_same.csv" --out="$O/b.json"
C "bench step travel bogus" "--bench_step_travel" --bench="$BENCH" --out="$O/b.json" \
  --bench_step_travel=three
C "bench volts column bogus" "(volts_column|nope)" --bench="$BENCH" --out="$O/b.json" \
  --bench_volts_column=nope
C "bench --map without merge" "--map" --bench="$BENCH" $BST --out="$O/b.json" --map=1:T1
C "bench merge_into missing" "nonexistent.json" --bench="$BENCH" $BST --out="$O/b.json" \
  --merge_into="$D/nonexistent.json"
C "bench merge_into garbage" "garbage" --bench="$BENCH" $BST --out="$O/b.json" --merge_into="$D/garbage"
C "bench --out in missing directory" "nodir" --bench="$BENCH" $BST --out="$O/nodir/b.json"
# --out and --merged_out are outputs of one run: all or nothing.
cp "$NOMINAL" "$D/merge.json"
C "bench merged_out in missing directory" "nodir" --bench="$BENCH" --bench_step_travel=3:375 \
  --out="$O/b.json" --merge_into="$D/merge.json" --merged_out="$O/nodir/m.json"
SETUP="mkdir '$O/m.json'"
C "bench merged_out is a directory" "m.json" --bench="$BENCH" $BST --out="$O/b.json" \
  --merge_into="$D/merge.json" --merged_out="$O/m.json"
PRE="b.json"
C "bench failure keeps old --out" "b_nan.csv" --bench="$D/b_nan.csv" --out="$O/b.json"
C "geometric no readings" "--readings" --layout="$NOMINAL" --solve=anchors --out="$O/c.json"
C "geometric no solve" "--solve" --layout="$NOMINAL" $R --out="$O/c.json"
C "geometric no out" "--out" --layout="$NOMINAL" $R --solve=anchors
C "geometric solve bogus" "wheels" --layout="$NOMINAL" $R --solve=wheels --out="$O/c.json"
C "geometric layout garbage" "garbage" --layout="$D/garbage" $R --solve=anchors --out="$O/c.json"
C "geometric layout deep" "l_deep.json" --layout="$D/l_deep.json" $R --solve=anchors --out="$O/c.json"
C "geometric readings missing" "nonexistent.csv" $L --readings="$D/nonexistent.csv" \
  --solve=anchors --out="$O/c.json"
C "geometric readings directory" "adir" $L --readings="$D/adir" --solve=anchors --out="$O/c.json"
C "geometric readings empty" "empty" $L --readings="$D/empty" --solve=anchors --out="$O/c.json"
C "geometric readings garbage" "garbage" $L --readings="$D/garbage" --solve=anchors --out="$O/c.json"
C "geometric readings missing column" "T4" $L --readings="$D/r_missing_col.csv" --solve=anchors \
  --out="$O/c.json"
C "geometric readings 3 fields" "r_fields3.csv:4" $L --readings="$D/r_fields3.csv" \
  --solve=anchors --out="$O/c.json"
C "geometric readings t backwards" "r_t_back.csv:4" $L --readings="$D/r_t_back.csv" \
  --solve=anchors --out="$O/c.json"
C "geometric readings t text" "r_t_text.csv:4" $L --readings="$D/r_t_text.csv" --solve=anchors \
  --out="$O/c.json"
C "geometric readings value text" "r_val_text.csv:4" $L --readings="$D/r_val_text.csv" \
  --solve=anchors --out="$O/c.json"
C "geometric truth missing" "nonexistent.csv" $L $R --truth="$D/nonexistent.csv" \
  --solve=anchors --out="$O/c.json"
C "geometric truth garbage" "garbage" $L $R --truth="$D/garbage" --solve=anchors --out="$O/c.json"
C "geometric max_rows -1" "max_rows" $L $R --solve=anchors --out="$O/c.json" --max_rows=-1
C "geometric huber 0" "huber" $L $R --solve=anchors --out="$O/c.json" --huber_sigmas=0
C "geometric initial_pose bad" "initial_pose" $L $R --solve=anchors --out="$O/c.json" \
  --initial_pose=1,2
C "geometric initial_pose nan" "initial_pose" $L $R --solve=anchors --out="$O/c.json" \
  --initial_pose=nan,0,0
C "plan with readings" "plan" $L $R --solve=anchors --plan_out="$O/p.csv"
C "plan no solve" "--solve" $L --plan_out="$O/p.csv"
C "plan region bad" "--plan_region" $L --solve=anchors --plan_out="$O/p.csv" --plan_region=1,2,3
C "plan region nan" "--plan_region" $L --solve=anchors --plan_out="$O/p.csv" \
  --plan_region=nan,45,-6,6,-30,90
C "plan region inverted" "(region|x_min|plan)" $L --solve=anchors --plan_out="$O/p.csv" \
  --plan_region=45,10,-6,6,-30,90
C "plan max_poses 0" "planner: max_poses must be >= 1" $L --solve=anchors --plan_out="$O/p.csv" --plan_max_poses=0
C "plan target 0" "(target|std_dev)" $L --solve=anchors --plan_out="$O/p.csv" --plan_target_std_dev=0
C "plan out in missing directory" "nodir" $L --solve=anchors --plan_out="$O/nodir/p.csv" \
  --plan_max_poses=5

# ================================================================ wirepose_layout
Y() { bad "layout: $1" "^wirepose_layout: .*$2" "$LAY" "${@:3}"; }
FAST="--max_evals=10 --search_poses=2 --dense_poses=2 --verify=false --progress=false"
Y "no flags" "--problem is required"
Y "no --out" "--out is required" --problem="$PROBLEM"
Y "max_evals 0" "max_evals" --problem="$PROBLEM" --out="$O/L.json" --max_evals=0
Y "global bogus" "(global|bogus)" --problem="$PROBLEM" --out="$O/L.json" $FAST --global=bogus
Y "problem missing" "nonexistent.json" --problem="$D/nonexistent.json" --out="$O/L.json"
Y "problem directory" "adir" --problem="$D/adir" --out="$O/L.json"
Y "problem empty" "empty" --problem="$D/empty" --out="$O/L.json"
Y "problem garbage" "garbage" --problem="$D/garbage" --out="$O/L.json"
Y "problem deep array" "l_deep.json" --problem="$D/l_deep.json" --out="$O/L.json"
Y "problem deep object" "l_deep_obj.json" --problem="$D/l_deep_obj.json" --out="$O/L.json"
Y "problem is a layout" "ic9254_nominal.json" --problem="$NOMINAL" --out="$O/L.json"
sed 's/"seam_height": 6.0/"seam_height": "six"/' "$PROBLEM" > "$D/p_type.json"
Y "problem wrong type" "p_type.json.*seam_height" --problem="$D/p_type.json" --out="$O/L.json"
sed 's/"seam_height": 6.0/"seam_height": 1e999/' "$PROBLEM" > "$D/p_inf.json"
Y "problem 1e999" "p_inf.json.*(seam_height|JSON)" --problem="$D/p_inf.json" --out="$O/L.json"
sed 's/"seam_height": 6.0/"seam_height": -6.0/' "$PROBLEM" > "$D/p_neg.json"
Y "problem negative seam" "p_neg.json.*seam_height" --problem="$D/p_neg.json" --out="$O/L.json"
sed 's/"name": "advance"/"name": "sideways"/' "$PROBLEM" > "$D/p_maneuver.json"
Y "problem unknown maneuver" "p_maneuver.json.*sideways" --problem="$D/p_maneuver.json" --out="$O/L.json"
sed 's/"range": 62.5/"range": 0/' "$PROBLEM" > "$D/p_range.json"
Y "problem range 0" "p_range.json.*range" --problem="$D/p_range.json" --out="$O/L.json"
Y "out in missing directory" "nodir" --problem="$PROBLEM" --out="$O/nodir/L.json" $FAST
# --out and --report are outputs of one run: all or nothing.
Y "report in missing directory" "nodir" --problem="$PROBLEM" --out="$O/L.json" \
  --report="$O/nodir/R.svg" $FAST
echo '{"name": 5}' > "$D/p_name_num.json"
Y "problem name a number" "p_name_num.json.*name" --problem="$D/p_name_num.json" --out="$O/L.json"
sed 's/"name": "conveyor_boom"/"name": ["conveyor_boom"]/' "$PROBLEM" > "$D/p_keepout_name.json"
Y "problem keep_out name an array" "p_keepout_name.json.*name" --problem="$D/p_keepout_name.json" \
  --out="$O/L.json"
# Typos in the problem file are refused with the key's path and the known key
# (issue 17: these were ignored, or gave an unrelated message); invalid JSON
# gives the line and column.
sed 's/"one_transducer_lost"/"one_transducer_loss"/' "$PROBLEM" > "$D/p_typo_lost.json"
Y "problem typo one_transducer_loss" \
  'p_typo_lost.json: objective.one_transducer_loss: unknown key \(did you mean "one_transducer_lost"\?\)' \
  --problem="$D/p_typo_lost.json" --out="$O/L.json"
sed 's/"body_clearance"/"body_clearence"/' "$PROBLEM" > "$D/p_typo_body.json"
Y "problem typo body_clearence" \
  'p_typo_body.json: constraints.body_clearence: unknown key \(did you mean "body_clearance"\?\)' \
  --problem="$D/p_typo_body.json" --out="$O/L.json"
sed 's/"seam_height"/"seam_hieght"/' "$PROBLEM" > "$D/p_typo_seam.json"
Y "problem typo seam_hieght" \
  'p_typo_seam.json: mine.seam_hieght: unknown key \(did you mean "seam_height"\?\)' \
  --problem="$D/p_typo_seam.json" --out="$O/L.json"
sed '0,/"initial"/s//"intial"/' "$PROBLEM" > "$D/p_typo_initial.json"
Y "problem typo anchors[0].intial" \
  'p_typo_initial.json: anchors\[0\].intial: unknown key \(did you mean "initial"\?\)' \
  --problem="$D/p_typo_initial.json" --out="$O/L.json"
sed 's/"mine": {/"mine" {/' "$PROBLEM" > "$D/p_syntax.json"
Y "problem invalid JSON" 'p_syntax.json:4:10: not valid JSON' --problem="$D/p_syntax.json" \
  --out="$O/L.json"
# "x-" keys are comments: accepted anywhere. (Targets a 10-evaluation search
# meets: a missed target is exit status 2.)
sed -e 's/"seam_height": 6.0/"x-survey": "2024-03", "seam_height": 6.0/' \
  -e 's/"target_position": 0.10, "target_heading_deg": 0.5/"target_position": 100, "target_heading_deg": 1000/' \
  "$PROBLEM" > "$D/p_comment.json"
reset_out
ok "layout: x- comment key" "$LAY" --problem="$D/p_comment.json" --out="$O/L.json" $FAST
SETUP="mkdir '$O/R.svg'"
Y "report is a directory" "R.svg" --problem="$PROBLEM" --out="$O/L.json" --report="$O/R.svg" $FAST
PRE="L.json"
Y "bad problem keeps old out" "p_type.json" --problem="$D/p_type.json" --out="$O/L.json"

# ================================================================ wirepose_uwb_convert
U() { bad "uwb_convert: $1" "^wirepose_uwb_convert: .*$2" "$UWB" "${@:3}"; }
UA="--uwb=$UWB_CSV --mocap=$MOCAP_CSV --layout=$UWB_LAYOUT"
UO="--readings=$O/r.csv --truth=$O/t.csv"
U "no flags" "required"
U "no --truth" "required" $UA --readings="$O/r.csv"
U "uwb missing" "nonexistent.csv" --uwb="$D/nonexistent.csv" --mocap="$MOCAP_CSV" \
  --layout="$UWB_LAYOUT" $UO
U "uwb directory" "adir" --uwb="$D/adir" --mocap="$MOCAP_CSV" --layout="$UWB_LAYOUT" $UO
U "uwb empty" "empty" --uwb="$D/empty" --mocap="$MOCAP_CSV" --layout="$UWB_LAYOUT" $UO
U "uwb garbage" "garbage" --uwb="$D/garbage" --mocap="$MOCAP_CSV" --layout="$UWB_LAYOUT" $UO
U "mocap empty" "empty" --uwb="$UWB_CSV" --mocap="$D/empty" --layout="$UWB_LAYOUT" $UO
U "mocap garbage" "garbage" --uwb="$UWB_CSV" --mocap="$D/garbage" --layout="$UWB_LAYOUT" $UO
U "layout mismatch" "(transducer|column|field)" --uwb="$UWB_CSV" --mocap="$MOCAP_CSV" \
  --layout="$NOMINAL" $UO
U "layout garbage" "garbage" --uwb="$UWB_CSV" --mocap="$MOCAP_CSV" --layout="$D/garbage" $UO
head -n 5 "$UWB_CSV" | cut -d, -f1-10 > "$D/u_fields.csv"
U "uwb short rows" "u_fields.csv:1" --uwb="$D/u_fields.csv" --mocap="$MOCAP_CSV" \
  --layout="$UWB_LAYOUT" $UO
{ head -n 3 "$UWB_CSV"; sed -n 4p "$UWB_CSV" | sed 's/^[^,]*,/not a time,/'; tail -n +5 "$UWB_CSV"; } \
  > "$D/u_stamp.csv"
U "uwb bad stamp" "u_stamp.csv:4" --uwb="$D/u_stamp.csv" --mocap="$MOCAP_CSV" \
  --layout="$UWB_LAYOUT" $UO
{ head -n 3 "$UWB_CSV"; sed -n 4p "$UWB_CSV" | sed 's/,[^,]*$/,abc/'; tail -n +5 "$UWB_CSV"; } \
  > "$D/u_range.csv"
U "uwb bad range" "u_range.csv:4" --uwb="$D/u_range.csv" --mocap="$MOCAP_CSV" \
  --layout="$UWB_LAYOUT" $UO
{ head -n 3 "$UWB_CSV"; sed -n 2p "$UWB_CSV"; tail -n +5 "$UWB_CSV"; } > "$D/u_back.csv"
U "uwb time backwards" "u_back.csv:4" --uwb="$D/u_back.csv" --mocap="$MOCAP_CSV" \
  --layout="$UWB_LAYOUT" $UO
U "time_offset nan" "(time_offset|finite|truth)" $UA $UO --time_offset_s=nan
U "readings in missing directory" "nodir" $UA --readings="$O/nodir/r.csv" --truth="$O/t.csv"
U "truth in missing directory" "nodir" $UA --readings="$O/r.csv" --truth="$O/nodir/t.csv"
U "stamps in missing directory" "nodir" $UA $UO --stamps="$O/nodir/s.csv"
SETUP="mkdir '$O/t.csv'"
U "truth is a directory" "t.csv" $UA $UO
# A gap limit longer than the run interpolates across everything, as 1e9 s does
# (not an int64 overflow of the limit in nanoseconds that rejects every row).
reset_out
ok "uwb_convert: --max_truth_gap_s=1e12" "$UWB" $UA $UO --max_truth_gap_s=1e12
# CRLF line endings: the same outputs as LF.
sed 's/$/\r/' "$UWB_CSV" > "$D/u_crlf.csv"
sed 's/$/\r/' "$MOCAP_CSV" > "$D/mocap_crlf.csv"
reset_out
if ok "uwb_convert: LF" "$UWB" $UA $UO --stamps="$O/s.csv" &&
   ok "uwb_convert: CRLF" "$UWB" --uwb="$D/u_crlf.csv" --mocap="$D/mocap_crlf.csv" \
     --layout="$UWB_LAYOUT" --readings="$O/r2.csv" --truth="$O/t2.csv" --stamps="$O/s2.csv"; then
  cmp -s "$O/r.csv" "$O/r2.csv" && cmp -s "$O/t.csv" "$O/t2.csv" && cmp -s "$O/s.csv" "$O/s2.csv" \
    || fail "uwb_convert: CRLF input gives other outputs than LF"
fi
PRE="r.csv t.csv"
U "bad uwb keeps old outputs" "garbage" --uwb="$D/garbage" --mocap="$MOCAP_CSV" \
  --layout="$UWB_LAYOUT" $UO

# ================================================================ wirepose_compare
M() { bad "compare: $1" "^wirepose_compare: .*$2" "$CMP" "${@:3}"; }
printf 't,x,y,heading_deg,fault\n0.0,10,0,0,\n0.2,10.1,0,0,\n0.4,10.2,0,0,\n' > "$D/truth.csv"
reset_out
ok "compare: make poses" "$EST" $L --readings="$D/good.csv" --poses="$D/poses.csv" || true
awk 'NR <= 4' "$D/poses.csv" > "$D/poses3.csv"
M "no flags" "required"
M "no --truth" "required" --poses="$D/poses3.csv"
M "stamps without out_poses" "go together" --poses="$D/poses3.csv" --truth="$D/truth.csv" \
  --stamps="$D/truth.csv"
M "poses missing" "nonexistent.csv" --poses="$D/nonexistent.csv" --truth="$D/truth.csv"
M "poses directory" "adir" --poses="$D/adir" --truth="$D/truth.csv"
M "poses empty" "empty" --poses="$D/empty" --truth="$D/truth.csv"
M "poses garbage" "garbage" --poses="$D/garbage" --truth="$D/truth.csv"
M "truth empty" "empty" --poses="$D/poses3.csv" --truth="$D/empty"
M "truth garbage" "garbage" --poses="$D/poses3.csv" --truth="$D/garbage"
M "poses header only" "(poses|epoch|row|header)" --poses="$D/r_header_only.csv" --truth="$D/truth.csv"
printf 't,x,y\n0.0,10,0\n' > "$D/truth_nohead.csv"
M "truth missing column" "truth_nohead.csv.*heading_deg" --poses="$D/poses3.csv" \
  --truth="$D/truth_nohead.csv"
printf 't,x,y,heading_deg,fault\n0.0,10,0,0,\n0.2,abc,0,0,\n0.4,10.2,0,0,\n' > "$D/truth_text.csv"
M "truth text value" "truth_text.csv:3" --poses="$D/poses3.csv" --truth="$D/truth_text.csv"
printf 't,x,y,heading_deg,fault\n0.0,10,0,0,\n0.2,10.1,0\n' > "$D/truth_fields.csv"
M "truth wrong field count" "truth_fields.csv:3" --poses="$D/poses3.csv" --truth="$D/truth_fields.csv"
printf 't,x,y,heading_deg,fault\n5.0,10,0,0,\n5.2,10.1,0,0,\n5.4,10.2,0,0,\n' > "$D/truth_far.csv"
M "truth at other times" "(time|epoch|match|aligned)" --poses="$D/poses3.csv" --truth="$D/truth_far.csv"
M "layout garbage" "garbage" --poses="$D/poses3.csv" --truth="$D/truth.csv" --layout="$D/garbage"
M "svg in missing directory" "nodir" --poses="$D/poses3.csv" --truth="$D/truth.csv" \
  --svg="$O/nodir/x.svg"
printf 't,stamp\n0.0,a\n0.2,b\n0.4,c\n' > "$D/stamps.csv"
M "out_poses in missing directory" "nodir" --poses="$D/poses3.csv" --truth="$D/truth.csv" \
  --stamps="$D/stamps.csv" --out_poses="$O/nodir/p.csv"
M "svg fails, out_poses not written" "nodir" --poses="$D/poses3.csv" --truth="$D/truth.csv" \
  --stamps="$D/stamps.csv" --out_poses="$O/p.csv" --svg="$O/nodir/x.svg"
SETUP="mkdir '$O/x.svg'"
M "svg is a directory, out_poses not written" "x.svg" --poses="$D/poses3.csv" --truth="$D/truth.csv" \
  --stamps="$D/stamps.csv" --out_poses="$O/p.csv" --svg="$O/x.svg"
sed 's/$/\r/' "$D/poses3.csv" > "$D/poses3_crlf.csv"
sed 's/$/\r/' "$D/truth.csv" > "$D/truth_crlf.csv"
if ok "compare: LF" "$CMP" --poses="$D/poses3.csv" --truth="$D/truth.csv"; then
  tail -n 1 "$W/stdout" > "$W/summary_lf"
  if ok "compare: CRLF" "$CMP" --poses="$D/poses3_crlf.csv" --truth="$D/truth_crlf.csv"; then
    tail -n 1 "$W/stdout" | cmp -s - "$W/summary_lf" || fail "compare: CRLF gives another summary than LF"
  fi
fi
PRE="x.svg"
M "bad truth keeps old svg" "truth_text.csv" --poses="$D/poses3.csv" --truth="$D/truth_text.csv" \
  --svg="$O/x.svg"

echo "bad_input_test: $CASES cases, $FAILS failures"
[ "$FAILS" = 0 ] && echo PASS
[ "$FAILS" = 0 ]
