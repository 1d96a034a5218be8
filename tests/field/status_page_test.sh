#!/usr/bin/env bash
# The status page in a real browser (headless Chromium): $1 = bin dir, $2 = source root.
#
# The A/D stand-in serves the crosscut 15 s in (the machine moving and
# turning), T2 burning out 2.5 s later; wireposed serves the page. Two DOM
# dumps taken one after the other (a few seconds apart) (after the page's script has fetched /status.json)
# must show a pose, and a different one; the plan view must hold the four
# cables, the machine, the error ellipse and the protection level circle;
# the second must list T2's burnout among the alarms and in the channel
# table. A screenshot must be a real picture. No Chromium: the test FAILS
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
LAYOUT="$SRC/data/layouts/ic9254_nominal.json"
free_port() { "$PY" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
AD=$(free_port)
HTTP=$(free_port)
EPOCH=$("$PY" -c 'import time; print("%.3f" % (time.time() - 15.0))')

"$PY" - "$SRC/data/field/wireposed.json" "$W/c.json" "$LAYOUT" "$AD" "$HTTP" "$W/logs" << 'EOF'
import json, sys
src, out, layout, ad, http, logs = sys.argv[1:]
c = json.load(open(src))
c["layout"] = layout
c["input"]["port"] = int(ad)
c["input"]["poll_hz"] = 10
c["status_page"]["port"] = int(http)
c["log_dir"] = logs
del c["mqtt"]
del c["plc"]
json.dump(c, open(out, "w"), indent=1)
EOF
"$BIN/wirepose_simulate" --layout="$LAYOUT" --maneuver=crosscut --rate_hz=10 \
  --serve_modbus=127.0.0.1:$AD --serve_epoch="$EPOCH" --serve_fault=burnout:T2:17.5 \
  > "$W/ad.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do grep -q serving "$W/ad.log" && break; sleep 0.05; done
"$BIN/wireposed" --config="$W/c.json" > "$W/d.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do grep -q "input ok" "$W/d.log" && break; sleep 0.05; done
grep -q "input ok" "$W/d.log" || { echo "FAIL: wireposed did not start: $(cat "$W/d.log")" >&2; exit 1; }

URL="http://127.0.0.1:$HTTP/"
chrome() {
  local profile
  profile="$(mktemp -d "$W/profile.XXXXXX")"
  timeout 60 "$CHROMIUM" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --user-data-dir="$profile" "$@" 2> "$W/chromium.err"
}
# The text of element `id` in a DOM dump.
text_of() { "$PY" -c '
import re, sys
m = re.search(r"id=\"%s\"[^>]*>([^<]*)<" % sys.argv[2], open(sys.argv[1]).read())
print(m.group(1) if m else "")' "$1" "$2"; }

# The DOM as rendered, without the script's own text.
dump() {
  chrome --virtual-time-budget=2000 --dump-dom "$URL" |
    "$PY" -c 'import re, sys; sys.stdout.write(re.sub(r"<script>.*?</script>", "", sys.stdin.read(), flags=re.S))'
}
dump > "$W/dom1.html"
dump > "$W/dom2.html"
chrome --virtual-time-budget=2000 --window-size=1280,900 --screenshot="$W/page.png" "$URL" > /dev/null

for k in 1 2; do
  f="$W/dom$k.html"
  [ -s "$f" ] || { fail "dump $k is empty: $(tail -3 "$W/chromium.err")"; continue; }
  for id in pose-x pose-y pose-heading; do
    v=$(text_of "$f" $id)
    [[ "$v" =~ ^-?[0-9]+\.[0-9]+$ ]] || fail "dump $k: #$id is \"$v\", not a number (did the script run?)"
  done
  n=$(grep -o 'class="cable"' "$f" | wc -l)
  [ "$n" -eq 4 ] || fail "dump $k: $n cables drawn, expected 4"
  grep -q 'id="machine"' "$f" || fail "dump $k: no machine outline"
  grep -q 'id="ellipse"' "$f" || fail "dump $k: no error ellipse"
  grep -q 'id="hpl"' "$f" || fail "dump $k: no protection level circle"
  [ "$(grep -o 'class="channel"' "$f" | wc -l)" -eq 4 ] || fail "dump $k: not 4 channel rows"
  # A planar layout claims no attitude.
  [ "$(text_of "$f" pose-att)" = "planar (not modelled)" ] || fail "dump $k: #pose-att is \"$(text_of "$f" pose-att)\""
  [ "$(grep -c 'class="inclinometer"' "$f")" -eq 0 ] || fail "dump $k: inclinometer rows on a planar layout"
done
p1="$(text_of "$W/dom1.html" pose-x),$(text_of "$W/dom1.html" pose-y),$(text_of "$W/dom1.html" pose-heading)"
p2="$(text_of "$W/dom2.html" pose-x),$(text_of "$W/dom2.html" pose-y),$(text_of "$W/dom2.html" pose-heading)"
[ "$p1" != "$p2" ] || fail "the pose did not move between the dumps: $p1"
s1=$(text_of "$W/dom1.html" pose-seq)
s2=$(text_of "$W/dom2.html" pose-seq)
[ -n "$s1" ] && [ -n "$s2" ] && [ "$s2" -gt "$s1" ] || fail "sample number did not advance: $s1 -> $s2"
# T2's burnout (17.5 s after the epoch) shows in the second dump with its reason.
grep -q "T2 left out: burnout" "$W/dom2.html" || fail "the alarms do not list T2's burnout"
grep -q '<td class="l">burnout</td>' "$W/dom2.html" || fail "the channel table does not show the burnout"
grep -q 'data-id="T2"[^>]*stroke="#999"' "$W/dom2.html" || fail "T2's cable is not drawn as without a reading"
# The screenshot: a PNG of the window size with real content.
if [ -s "$W/page.png" ]; then
  "$PY" - "$W/page.png" << 'EOF' || fail "the screenshot is not a 1280x900 PNG with content"
import struct, sys, zlib
data = open(sys.argv[1], "rb").read()
assert data[:8] == b"\x89PNG\r\n\x1a\n"
w, h = struct.unpack(">II", data[16:24])
assert (w, h) == (1280, 900), (w, h)
assert len(data) > 20000, len(data)  # a blank page compresses to a few KB
EOF
else
  fail "no screenshot: $(tail -3 "$W/chromium.err")"
fi
echo "status_page_test: poses $p1 -> $p2, samples $s1 -> $s2, $FAILS failures"
[ "$FAILS" -eq 0 ]
