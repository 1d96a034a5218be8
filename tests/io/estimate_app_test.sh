#!/usr/bin/env bash
# wirepose_estimate end to end: $1 = bin dir, $2 = source root.
#
# Readings are computed here, independently of the library, from known poses
# on the nominal layout (data/layouts/ic9254_nominal.json, SCENARIO.md):
#   A1 = (0,-4,4), A2 = (0,4,4), M9 = (0,4,3.5), M10 = (0,-4,3.5) (machine frame),
#   T1 = A1-M9, T2 = A1-M10, T3 = A2-M9, T4 = A2-M10, zero_length 0, scale 1,
# so reading = |(x,y) + R(h) b_xy - a_xy, b_z - a_z| (IC 9254 eqs. 1-2), and the
# estimator must give those poses back (pose -> lengths -> pose).
set -u
BIN="$1"
SRC="$2"
APP="$BIN/wirepose_estimate"
LAYOUT="$SRC/data/layouts/ic9254_nominal.json"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
FAILS=0
fail() { echo "FAIL: $*" >&2; FAILS=$((FAILS + 1)); }

[ -x "$APP" ] || { echo "FAIL: $APP not built" >&2; exit 1; }

# Truth: 20 samples at 5 Hz, 0.1 ft and 0.3 deg per sample (0.5 ft/s and
# 1.5 deg/s, inside the SCENARIO.md limits of 0.54 ft/s and 3.23 deg/s).
N=20
awk -v n=$N 'BEGIN {
  pi = atan2(0, -1);
  print "t,x,y,heading_deg" > "'"$WORK/truth.csv"'";
  print "t,T1,T2,T3,T4" > "'"$WORK/readings.csv"'";
  print "t,T1,T2,T3,T4" > "'"$WORK/volts.csv"'";
  # anchors a[k] (x y z), attachments b[k] (x y z); pairs per transducer.
  ax[1] = 0; ay[1] = -4; az[1] = 4;  ax[2] = 0; ay[2] = 4; az[2] = 4;
  bx[1] = 0; by[1] = 4; bz[1] = 3.5; bx[2] = 0; by[2] = -4; bz[2] = 3.5;
  ta[1] = 1; tb[1] = 1; ta[2] = 1; tb[2] = 2; ta[3] = 2; tb[3] = 1; ta[4] = 2; tb[4] = 2;
  # calibration lines of the layout (offset_v, slope_v_per_unit).
  off[1] = 0.03460; sl[1] = 0.155364; off[2] = 0.02820; sl[2] = 0.15564;
  off[3] = 0.03080; sl[3] = 0.155376; off[4] = 0.02780; sl[4] = 0.155904;
  for (i = 0; i < n; ++i) {
    t = 0.2 * i; x = 10 + 0.1 * i; y = 0.05 * i; hd = 0.3 * i; h = hd * pi / 180;
    printf "%.1f,%.10f,%.10f,%.10f\n", t, x, y, hd > "'"$WORK/truth.csv"'";
    row = sprintf("%.1f", t); vrow = row;
    for (k = 1; k <= 4; ++k) {
      px = x + cos(h) * bx[tb[k]] - sin(h) * by[tb[k]];
      py = y + sin(h) * bx[tb[k]] + cos(h) * by[tb[k]];
      dx = px - ax[ta[k]]; dy = py - ay[ta[k]]; dz = bz[tb[k]] - az[ta[k]];
      d = sqrt(dx * dx + dy * dy + dz * dz);
      row = row sprintf(",%.10f", d);
      vrow = vrow sprintf(",%.12f", off[k] + sl[k] * d);
    }
    print row > "'"$WORK/readings.csv"'";
    print vrow > "'"$WORK/volts.csv"'";
  }
}'

# Column index (1-based) of a name in a CSV header line.
col() { echo "$1" | tr ',' '\n' | grep -nx "$2" | cut -d: -f1; }

# Checks a poses file against the truth: rows, required columns, status ok,
# pose within 1e-6 ft / 1e-6 deg (noise-free readings: the exact pose).
check_poses() {
  local poses="$1" what="$2"
  [ -f "$poses" ] || { fail "$what: no poses file"; return; }
  local rows_in rows_out header
  rows_in=$(($(wc -l < "$WORK/readings.csv") - 1))
  rows_out=$(($(wc -l < "$poses") - 1))
  [ "$rows_in" = "$rows_out" ] || fail "$what: $rows_out rows out for $rows_in in"
  header=$(head -n 1 "$poses")
  for c in t x y heading_deg sigma_x sigma_y sigma_heading_deg status excluded; do
    [ -n "$(col "$header" $c)" ] || fail "$what: required column $c missing"
  done
  local ct cx cy ch cs
  ct=$(col "$header" t); cx=$(col "$header" x); cy=$(col "$header" y)
  ch=$(col "$header" heading_deg); cs=$(col "$header" status)
  local bad
  bad=$(paste -d, "$WORK/truth.csv" "$poses" | awk -F, -v ct=$ct -v cx=$cx -v cy=$cy \
      -v ch=$ch -v cs=$cs 'NR > 1 {
        o = 4;  # truth has 4 columns before the poses fields
        if ($(o + cs) != "ok") { print "line " NR ": status " $(o + cs); next }
        if ($1 + 0 != $(o + ct) + 0) print "line " NR ": t " $(o + ct) " for " $1;
        ex = $(o + cx) - $2; ey = $(o + cy) - $3; eh = $(o + ch) - $4;
        if (ex < 0) ex = -ex; if (ey < 0) ey = -ey; if (eh < 0) eh = -eh;
        if (ex > 1e-6 || ey > 1e-6 || eh > 1e-6)
          print "line " NR ": pose error " ex " " ey " " eh;
      }')
  [ -z "$bad" ] || fail "$what: $(echo "$bad" | head -n 3 | tr '\n' ' ')"
}

# 1. A file in, a file out.
if ! "$APP" --layout="$LAYOUT" --readings="$WORK/readings.csv" --poses="$WORK/poses.csv" \
    2> "$WORK/err.txt"; then
  fail "file run exited non-zero: $(cat "$WORK/err.txt")"
fi
check_poses "$WORK/poses.csv" "file run"
grep -q "$N rows: $N ok" "$WORK/err.txt" || fail "summary line: $(cat "$WORK/err.txt")"

# 2. Standard input to standard output.
"$APP" --layout="$LAYOUT" --readings=- --poses=- < "$WORK/readings.csv" \
    > "$WORK/stdout.csv" 2> "$WORK/err.txt" || fail "stdin run: $(cat "$WORK/err.txt")"
check_poses "$WORK/stdout.csv" "stdin/stdout run"
cmp -s "$WORK/stdout.csv" "$WORK/poses.csv" || fail "stdout differs from the file run"

# 3. Streaming: each pose row is out before the next reading is sent.
mkfifo "$WORK/in.fifo" "$WORK/out.fifo"
"$APP" --layout="$LAYOUT" --readings=- --poses=- < "$WORK/in.fifo" > "$WORK/out.fifo" \
    2> /dev/null &
APP_PID=$!
exec 3> "$WORK/in.fifo"
exec 4< "$WORK/out.fifo"
head -n 2 "$WORK/readings.csv" >&3
if read -r -t 20 line <&4 && read -r -t 20 line <&4; then
  case "$line" in 0,*) ;; *) fail "streaming: first row is \"$line\"" ;; esac
else
  fail "streaming: no row within 20 s of its reading (not flushed per row?)"
fi
tail -n +3 "$WORK/readings.csv" >&3
exec 3>&-
rest=$(cat <&4 | wc -l)
exec 4<&-
wait "$APP_PID" || fail "streaming run exited non-zero"
[ "$rest" = $((N - 1)) ] || fail "streaming: $rest rows after the first, expected $((N - 1))"

# 4. Volts through each transducer's calibration give the same poses.
"$APP" --layout="$LAYOUT" --readings="$WORK/volts.csv" --poses="$WORK/vposes.csv" --volts \
    2> "$WORK/err.txt" || fail "--volts run: $(cat "$WORK/err.txt")"
check_poses "$WORK/vposes.csv" "--volts run"

# --volts with a transducer that has no calibration is refused.
cat > "$WORK/nocal.json" << 'EOF'
{"name": "nocal", "units": "ft",
 "anchors": [{"id": "A1", "xyz": [0, -4, 4]}, {"id": "A2", "xyz": [0, 4, 4]}],
 "attachments": [{"id": "M9", "xyz": [0, 4, 3.5]}, {"id": "M10", "xyz": [0, -4, 3.5]}],
 "transducers": [
  {"id": "T1", "anchor": "A1", "attachment": "M9", "range": 62.5, "sigma": 0.0208,
   "calibration": {"offset_v": 0.0346, "slope_v_per_unit": 0.155364}},
  {"id": "T2", "anchor": "A1", "attachment": "M10", "range": 62.5, "sigma": 0.0208,
   "calibration": {"offset_v": 0.0282, "slope_v_per_unit": 0.15564}},
  {"id": "T3", "anchor": "A2", "attachment": "M9", "range": 62.5, "sigma": 0.0208,
   "calibration": {"offset_v": 0.0308, "slope_v_per_unit": 0.155376}},
  {"id": "T4", "anchor": "A2", "attachment": "M10", "range": 62.5, "sigma": 0.0208}]}
EOF
if "$APP" --layout="$WORK/nocal.json" --readings="$WORK/volts.csv" \
    --poses="$WORK/nocal_poses.csv" --volts 2> "$WORK/err.txt"; then
  fail "--volts without calibration exited 0"
fi
grep -q 'T4.*no calibration' "$WORK/err.txt" || fail "--volts without calibration: $(cat "$WORK/err.txt")"
[ ! -e "$WORK/nocal_poses.csv" ] || fail "--volts without calibration left a poses file"

# 5. Bad inputs: non-zero exit, one message naming the line, no output left
# behind, and an existing poses file untouched.
# (Malformed data rows stop a run only with --strict: $STRICT below.)
STRICT=""
expect_error() {  # name, readings file, expected text in the message, [layout]
  local name="$1" readings="$2" needle="$3" layout="${4:-$LAYOUT}"
  local out="$WORK/out_$name.csv"
  local keep="$WORK/keep_$name.csv"
  if "$APP" --layout="$layout" --readings="$readings" --poses="$out" $STRICT 2> "$WORK/err.txt"; then
    fail "$name: exited 0"
  fi
  grep -qF -- "$needle" "$WORK/err.txt" || fail "$name: message \"$(cat "$WORK/err.txt")\" lacks \"$needle\""
  [ "$(wc -l < "$WORK/err.txt")" = 1 ] || fail "$name: not one error line: $(cat "$WORK/err.txt")"
  [ ! -e "$out" ] || fail "$name: left a poses file"
  ls "$WORK" | grep -q "out_$name.csv.tmp" && fail "$name: left a temporary file"
  echo old > "$keep"
  "$APP" --layout="$layout" --readings="$readings" --poses="$keep" $STRICT 2> /dev/null
  [ "$(cat "$keep")" = old ] || fail "$name: overwrote an existing poses file"
}

printf '\x7fELF\x02\x01\x01\x00\x00\x00\x00\x00\n\x03\x00>\x00' > "$WORK/binary.csv"
expect_error not_csv_binary "$WORK/binary.csv" "binary.csv:1: byte 0x7f"
expect_error not_csv_json "$LAYOUT" "ic9254_nominal.json:1:"
{ echo "t,T1,T2,T4"; echo "0,1,2,3"; } > "$WORK/missing_column.csv"
expect_error missing_column "$WORK/missing_column.csv" \
    "missing_column.csv:1: no column for transducer \"T3\""
STRICT="--strict"
{ head -n 3 "$WORK/readings.csv"; echo "zero,1,2,3,4"; tail -n +4 "$WORK/readings.csv"; } \
    > "$WORK/bad_time.csv"
expect_error non_numeric_t "$WORK/bad_time.csv" "bad_time.csv:4: column t"
{ head -n 5 "$WORK/readings.csv"; echo "0.1,10,12,12,10"; } > "$WORK/backwards.csv"
expect_error time_backwards "$WORK/backwards.csv" "backwards.csv:6: column t: time goes backwards"
{ head -n 3 "$WORK/readings.csv"; echo "0.4,10,12,12"; } > "$WORK/short_row.csv"
expect_error short_row "$WORK/short_row.csv" "short_row.csv:4: 4 fields, header has 5"
{ head -n 3 "$WORK/readings.csv"; echo "0.4,10,abc,12,10"; } > "$WORK/bad_reading.csv"
expect_error bad_reading "$WORK/bad_reading.csv" "bad_reading.csv:4: column T2"
STRICT=""
: > "$WORK/empty.csv"
expect_error empty "$WORK/empty.csv" "empty.csv: empty input"
expect_error unknown_layout "$WORK/readings.csv" "$WORK/no_such_layout.json" \
    "$WORK/no_such_layout.json"
expect_error missing_readings "$WORK/no_such_readings.csv" "no_such_readings.csv: cannot open"

# Bad input on standard input with --strict: non-zero exit and the rows
# before it only.
if "$APP" --layout="$LAYOUT" --readings=- --poses=- --strict < "$WORK/backwards.csv" \
    > "$WORK/partial.csv" 2> "$WORK/err.txt"; then
  fail "stdin bad input exited 0"
fi
grep -q "<stdin>:6" "$WORK/err.txt" || fail "stdin bad input: $(cat "$WORK/err.txt")"
[ "$(wc -l < "$WORK/partial.csv")" = 5 ] || fail "stdin bad input: $(wc -l < "$WORK/partial.csv") lines out"

# Without --strict the stream survives a garbled line (issue 17): it becomes
# one invalid row and every later row still comes out, each at once, with the
# same poses as without the bad line.
{ head -n 8 "$WORK/readings.csv"; echo "1.4,12.3.4,12,12,10"; tail -n +9 "$WORK/readings.csv"; } \
    > "$WORK/garbled.csv"
"$APP" --layout="$LAYOUT" --readings=- --poses=- < "$WORK/garbled.csv" > "$WORK/survived.csv" \
    2> "$WORK/err.txt" || fail "garbled line: exit non-zero: $(cat "$WORK/err.txt")"
[ "$(wc -l < "$WORK/survived.csv")" = $((N + 2)) ] || fail "garbled line: $(wc -l < "$WORK/survived.csv") lines out"
sed -n 9p "$WORK/survived.csv" | grep -q ',invalid,.*<stdin>:9: column T1: reading "12.3.4" is not a number' \
  || fail "garbled line: row 9 is $(sed -n 9p "$WORK/survived.csv")"
sed 9d "$WORK/survived.csv" | cmp -s - "$WORK/poses.csv" || fail "garbled line: the other rows differ from the clean run"
grep -q "$((N + 1)) rows: $N ok, 0 excluded, 0 alarm, 1 invalid (1 of them malformed" "$WORK/err.txt" \
  || fail "garbled line: summary: $(cat "$WORK/err.txt")"
mkfifo "$WORK/in2.fifo" "$WORK/out2.fifo"
"$APP" --layout="$LAYOUT" --readings=- --poses=- < "$WORK/in2.fifo" > "$WORK/out2.fifo" 2> /dev/null &
APP_PID=$!
exec 3> "$WORK/in2.fifo"
exec 4< "$WORK/out2.fifo"
{ head -n 2 "$WORK/readings.csv"; echo "0.2,garbage,,,"; sed -n 3p "$WORK/readings.csv"; } >&3
got=0
for k in 1 2 3 4; do read -r -t 20 line <&4 && got=$((got + 1)); done
[ "$got" = 4 ] || fail "streaming past a garbled line: $got of 4 lines within 20 s each"
case "$line" in 0.2,*,ok,*) ;; *) fail "streaming past a garbled line: last row \"$line\"" ;; esac
exec 3>&-
cat <&4 > /dev/null
exec 4<&-
wait "$APP_PID" || fail "streaming past a garbled line: exit non-zero"

# Limits in the layout's units give the same run as in metres (layout in ft:
# 0.54 ft/s = 0.164592 m/s; 0.3 ft = 0.09144 m).
"$APP" --layout="$LAYOUT" --readings="$WORK/readings.csv" --poses="$WORK/u1.csv" \
  --max_speed=0.54 --horizontal_alert_limit=0.3 2> /dev/null || fail "--max_speed run"
"$APP" --layout="$LAYOUT" --readings="$WORK/readings.csv" --poses="$WORK/u2.csv" \
  --max_speed_m_per_s=0.164592 --horizontal_alert_limit_m=0.09144 2> /dev/null || fail "metric run"
# (0.54 * 0.3048 is not exactly 0.164592 in binary: compare statuses and
# poses to 1e-9, not bytes.)
status_col=$(col "$(head -n 1 "$WORK/u1.csv")" status)
diffs=$(paste -d, "$WORK/u1.csv" "$WORK/u2.csv" | awk -F, -v s="$status_col" -v n="$(head -n 1 "$WORK/u1.csv" | tr ',' '\n' | wc -l)" '
  NR > 1 { if ($s != $(n + s)) print NR ": " $s " vs " $(n + s);
           for (k = 2; k <= 4; ++k) { d = $k - $(n + k); if (d > 1e-9 || d < -1e-9) print NR ": col " k } }')
[ -z "$diffs" ] || fail "layout-unit and metric flags differ: $(echo "$diffs" | head -3 | tr '\n' ' ')"
grep -q ",alarm," "$WORK/u1.csv" || fail "--horizontal_alert_limit=0.3 gave no alarm (test cannot fail)"

# 6. --help answers and exits 0; a bad flag value is an error.
"$APP" --help > "$WORK/help.txt" 2>&1 || fail "--help exited non-zero"
grep -q -- "-readings" "$WORK/help.txt" || fail "--help does not list --readings"
if "$APP" --layout="$LAYOUT" --readings="$WORK/readings.csv" --poses=- --loss=l2 \
    > /dev/null 2> "$WORK/err.txt"; then
  fail "--loss=l2 exited 0"
fi
grep -q "loss=l2" "$WORK/err.txt" || fail "--loss=l2: $(cat "$WORK/err.txt")"

if [ "$FAILS" -ne 0 ]; then
  echo "$FAILS failure(s)" >&2
  exit 1
fi
echo "estimate_app_test: all checks passed"
