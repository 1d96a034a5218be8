#!/usr/bin/env bash
# The status page of a tilted machine in a real browser (headless Chromium):
# $1 = bin dir, $2 = source root.
#
# The A/D stand-in serves the crosscut on a 5 deg gradient with an
# inclinometer (int16 hundredths of a degree, input registers 8 and 9, status
# registers 108 and 109), 15 s in; the roll axis reads open circuit from
# 16.5 s on. One DOM dump taken after that must show the attitude taken as
# level with the A/D reason, the pitch axis still read, both axes in the
# channel table and the event among the alarms. No Chromium: the test FAILS
# (scripts/common.sh installs it); it never skips.
set -u
BIN="$(cd "$1" && pwd)"
SRC="$(cd "$2" && pwd)"
W="$(mktemp -d)"
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill -TERM "$p" 2> /dev/null; done
  for p in "${PIDS[@]}"; do { wait "$p"; } 2> /dev/null; done
  rm -rf "$W"
}
trap cleanup EXIT
FAILS=0
fail() { echo "FAIL: $*" >&2; FAILS=$((FAILS + 1)); }
CHROMIUM="$(command -v chromium || true)"
[ -n "$CHROMIUM" ] || CHROMIUM=/usr/bin/chromium
[ -x "$CHROMIUM" ] || { echo "FAIL: chromium is not installed (scripts/common.sh installs it)" >&2; exit 1; }
PY=/usr/bin/python3
[ -x "$PY" ] || PY="$(command -v python3)" || { echo "FAIL: python3 is needed" >&2; exit 1; }
free_port() { "$PY" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
AD=$(free_port)
HTTP=$(free_port)
EPOCH=$("$PY" -c 'import time; print("%.3f" % (time.time() - 15.0))')

"$PY" - "$SRC" "$W" "$AD" "$HTTP" << 'EOF'
import json, sys
src, w, ad, http = sys.argv[1:]
layout = json.load(open(src + "/data/layouts/ic9254_nominal.json"))
layout["inclinometer"] = {"sigma_deg": 0.1}
json.dump(layout, open(w + "/tilt.json", "w"), indent=1)
c = json.load(open(src + "/data/field/wireposed.json"))
c["layout"] = w + "/tilt.json"
c["input"]["port"] = int(ad)
c["input"]["poll_hz"] = 10
for axis, reg in (("roll_deg", 8), ("pitch_deg", 9)):
    c["input"]["channels"].append({"attitude": axis, "register": reg, "table": "input",
                                   "format": "int16", "scale": 0.01, "offset": 0,
                                   "quantity": "degrees", "status_register": 100 + reg})
c["status_page"]["port"] = int(http)
c["log_dir"] = w + "/logs"
del c["mqtt"]
del c["plc"]
json.dump(c, open(w + "/c.json", "w"), indent=1)
EOF
"$BIN/wirepose_simulate" --layout="$W/tilt.json" --maneuver=crosscut --rate_hz=10 \
  --seam=gradient --seam_slope_deg=5 --seam_direction_deg=20 --inclinometer \
  --serve_modbus=127.0.0.1:$AD --serve_config="$W/c.json" --serve_epoch="$EPOCH" \
  --serve_fault=burnout:roll_deg:16.5 > "$W/ad.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do grep -q serving "$W/ad.log" && break; sleep 0.05; done
grep -q serving "$W/ad.log" || { echo "FAIL: the stand-in did not start: $(cat "$W/ad.log")" >&2; exit 1; }
"$BIN/wireposed" --config="$W/c.json" > "$W/d.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do grep -q "input ok" "$W/d.log" && break; sleep 0.05; done
grep -q "input ok" "$W/d.log" || { echo "FAIL: wireposed did not start: $(cat "$W/d.log")" >&2; exit 1; }
# Past the start of the burnout (bounded: at most 3 s).
for _ in $(seq 60); do
  "$PY" -c 'import sys, time; sys.exit(0 if time.time() - float(sys.argv[1]) > 16.8 else 1)' "$EPOCH" && break
  sleep 0.05
done

URL="http://127.0.0.1:$HTTP/"
profile="$(mktemp -d "$W/profile.XXXXXX")"
timeout 60 "$CHROMIUM" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
  --disable-background-networking --disable-component-update --disable-sync \
  --user-data-dir="$profile" --virtual-time-budget=2000 --dump-dom "$URL" 2> "$W/chromium.err" |
  "$PY" -c 'import re, sys; sys.stdout.write(re.sub(r"<script>.*?</script>", "", sys.stdin.read(), flags=re.S))' \
    > "$W/dom.html"
text_of() { "$PY" -c '
import re, sys
m = re.search(r"id=\"%s\"[^>]*>([^<]*)<" % sys.argv[2], open(sys.argv[1]).read())
print(m.group(1) if m else "")' "$1" "$2"; }

f="$W/dom.html"
if [ ! -s "$f" ]; then
  fail "the dump is empty: $(tail -3 "$W/chromium.err")"
else
  src=$(text_of "$f" pose-att-src)
  [ "$src" = "level_assumed: roll_deg burnout (status register 1)" ] ||
    fail "#pose-att-src is \"$src\", not level_assumed with the roll axis' burnout"
  att=$(text_of "$f" pose-att)
  # Level assumed: roll and pitch 0 (the level attitude), z a number.
  [[ "$att" =~ ^-?[0-9]+\.[0-9]{3}\ /\ -?0\.00\ /\ -?0\.00$ ]] || fail "#pose-att is \"$att\""
  sig=$(text_of "$f" pose-att-sigma)
  [[ "$sig" =~ ^[0-9]+\.[0-9]{3}\ /\ 2\.50\ /\ 2\.50$ ]] || fail "#pose-att-sigma is \"$sig\", not 2.5 deg carried"
  [ "$(grep -o 'class="inclinometer"' "$f" | wc -l)" -eq 2 ] || fail "not 2 inclinometer rows in the channel table"
  grep -q '<td class="l">roll_deg</td><td class="l">burnout</td>' "$f" || fail "the roll axis' burnout is not in the channel table"
  grep -q '<td class="l">pitch_deg</td><td class="l">ok</td>' "$f" || fail "the pitch axis is not shown as read"
  grep -q "attitude level_assumed: roll_deg burnout (status register 1) (machine taken as level)" "$f" ||
    fail "the alarms do not list the attitude taken as level"
  [ "$(grep -o 'class="channel"' "$f" | wc -l)" -eq 4 ] || fail "not 4 cable rows"
fi
echo "status_page_inclinometer_test: attitude \"$(text_of "$f" pose-att)\", source \"$(text_of "$f" pose-att-src)\", $FAILS failures"
[ "$FAILS" -eq 0 ]
