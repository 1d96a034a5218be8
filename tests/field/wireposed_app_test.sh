#!/usr/bin/env bash
# wireposed as an operator meets it: $1 = bin dir, $2 = source root.
#
# --help; the config check (--check: every problem, one line each, with the
# key's path); at start every refusal is ONE clear line on stderr and exit 1
# (malformed key, unreachable or unresolvable A/D host, port in use, log_dir
# not writable); the A/D stand-in's own errors; SIGTERM while the A/D module
# is silent (a request hanging): exit 0 within 1 s. Loopback only, free ports,
# every run under `timeout`.
set -u
BIN="$(cd "$1" && pwd)"
SRC="$(cd "$2" && pwd)"
D="$BIN/wireposed"
SIM="$BIN/wirepose_simulate"
W="$(mktemp -d)"
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill -TERM "$p" 2> /dev/null; done
  for p in "${PIDS[@]}"; do { wait "$p"; } 2> /dev/null; done
  rm -rf "$W"
}
trap cleanup EXIT
FAILS=0
CASES=0
fail() { echo "FAIL: $*" >&2; FAILS=$((FAILS + 1)); }
for app in "$D" "$SIM"; do [ -x "$app" ] || { echo "FAIL: $app not built" >&2; exit 1; }; done
# Debian's python3 (scripts/common.sh); a python3 earlier on PATH may start slowly.
PY=/usr/bin/python3
[ -x "$PY" ] || PY="$(command -v python3)" || { echo "FAIL: python3 is needed" >&2; exit 1; }
LAYOUT="$SRC/data/layouts/ic9254_nominal.json"
free_port() { "$PY" -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
AD=$(free_port)
PLC=$(free_port)
HTTP=$(free_port)

# config NAME PYTHON: the shipped example on this run's ports, edited by PYTHON (c is the dict).
config() {
  "$PY" - "$SRC/data/field/wireposed.json" "$W/$1.json" "$LAYOUT" "$AD" "$PLC" "$HTTP" "$W/logs" "$2" << 'EOF'
import json, sys
src, out, layout, ad, plc, http, logs, edit = sys.argv[1:]
c = json.load(open(src))
c["layout"] = layout
c["input"]["port"] = int(ad)
c["plc"]["port"] = int(plc)
c["status_page"]["port"] = int(http)
c["log_dir"] = logs
del c["mqtt"]
exec(edit)
json.dump(c, open(out, "w"), indent=1)
EOF
}

# expect_one_line NAME EXPECTED_SUBSTRING CMD...: exit 1, one stderr line holding the text.
expect_one_line() {
  local name="$1" want="$2"
  shift 2
  CASES=$((CASES + 1))
  local err="$W/$name.err" rc
  timeout 20 "$@" > "$W/$name.out" 2> "$err"
  rc=$?
  [ "$rc" -eq 1 ] || fail "$name: exit $rc, expected 1 ($(head -c 300 "$err"))"
  local n
  n=$(wc -l < "$err")
  [ "$n" -eq 1 ] || fail "$name: $n stderr lines, expected 1: $(head -c 400 "$err")"
  grep -qF -- "$want" "$err" || fail "$name: \"$want\" not in: $(cat "$err")"
}

# --help: exit 0, the daemon's flags, not glog's.
CASES=$((CASES + 1))
"$D" --help > "$W/help" 2>&1 || fail "--help exit non-zero"
grep -q -- "-config" "$W/help" && grep -q -- "-check" "$W/help" || fail "--help lacks its flags"
grep -q -- "logtostderr" "$W/help" && fail "--help lists glog's flags"
expect_one_line no_config "--config is required" "$D"
expect_one_line stray_argument "unexpected argument" "$D" --config=x.json extra

# --check on a good config: exit 0, one summary line on stdout.
config good 'pass'
CASES=$((CASES + 1))
timeout 20 "$D" --config="$W/good.json" --check > "$W/check.out" 2> "$W/check.err" ||
  fail "--check of a good config failed: $(cat "$W/check.err")"
grep -q "config ok" "$W/check.out" || fail "--check: no 'config ok' line"

# Every problem, one line each, with its path.
config three 'c["input"]["pol_hz"] = 5; c["plc"]["unit"] = 999; c["input"]["channels"][1]["format"] = "float"'
CASES=$((CASES + 1))
timeout 20 "$D" --config="$W/three.json" --check > /dev/null 2> "$W/three.err"
[ $? -eq 1 ] || fail "--check of a bad config: exit not 1"
[ "$(wc -l < "$W/three.err")" -eq 3 ] || fail "--check: expected 3 lines: $(cat "$W/three.err")"
grep -q "input.pol_hz: unknown key (did you mean \"poll_hz\"?)" "$W/three.err" || fail "--check: pol_hz"
grep -q "plc.unit: must be an integer in \[0, 255\]" "$W/three.err" || fail "--check: plc.unit"
grep -q "input.channels\[1\].format" "$W/three.err" || fail "--check: format"
# Without --check: the first problem, one line, and how to see the rest.
expect_one_line three_start "(and 2 more: run with --check)" "$D" --config="$W/three.json"

# Malformed keys and values, one line each naming the key's path.
config k1 'c["stale_after"] = 5'
expect_one_line unknown_key 'stale_after: unknown key (did you mean "stale_after_ms"?)' "$D" --config="$W/k1.json"
config k2 'c["input"]["channels"][0]["regster"] = 0'
expect_one_line channel_key 'input.channels[0].regster: unknown key' "$D" --config="$W/k2.json"
config k3 'c["input"]["timeout_ms"] = "fast"'
expect_one_line value_type 'input.timeout_ms: must be an integer, not string' "$D" --config="$W/k3.json"
config k4 'c["estimator"]["reading_delay"] = 0.1'
expect_one_line estimator_key 'estimator.reading_delay: unknown key' "$D" --config="$W/k4.json"
config k5 'c["input"]["channels"][3]["transducer"] = "T5"'
expect_one_line transducer 'input.channels[3].transducer: "T5" is not a transducer of the layout' "$D" --config="$W/k5.json"
printf '{"layout": "x.json",\n "input": {]\n}\n' > "$W/syntax.json"
expect_one_line syntax "syntax.json:2:" "$D" --config="$W/syntax.json"
expect_one_line missing_file "nonexistent.json" "$D" --config="$W/nonexistent.json"

# Unreachable A/D module (nothing listens), unresolvable host: one line, quickly.
config good2 'pass'
CASES=$((CASES + 1))
start=$(date +%s%N)
expect_one_line unreachable "input: A/D module 127.0.0.1:$AD: cannot connect: Connection refused" \
  "$D" --config="$W/good2.json"
[ $((($(date +%s%N) - start) / 1000000)) -lt 3000 ] || fail "unreachable: took more than 3 s"
config nohost 'c["input"]["host"] = "no-such-host.invalid"'
expect_one_line unresolvable 'cannot resolve host "no-such-host.invalid"' "$D" --config="$W/nohost.json"

# The stand-in on AD: the daemon starts; then the ports in use.
"$SIM" --layout="$LAYOUT" --maneuver=crosscut --rate_hz=20 --serve_modbus=127.0.0.1:$AD \
  > "$W/ad.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do grep -q "serving" "$W/ad.log" && break; sleep 0.05; done
grep -q "serving" "$W/ad.log" || fail "the stand-in did not start: $(cat "$W/ad.log")"
expect_one_line standin_port_in_use "A/D stand-in: cannot listen on 127.0.0.1:$AD: Address already in use" \
  "$SIM" --layout="$LAYOUT" --maneuver=crosscut --serve_modbus=127.0.0.1:$AD
expect_one_line standin_bad_address "--serve_modbus=nowhere: expected HOST:PORT" \
  "$SIM" --layout="$LAYOUT" --serve_modbus=nowhere
expect_one_line standin_bad_fault 'fault "burnout:T9:1": "T9" is not a transducer' \
  "$SIM" --layout="$LAYOUT" --serve_modbus=127.0.0.1:1 --serve_fault=burnout:T9:1
config plc_busy "c['plc']['port'] = $AD"
expect_one_line plc_port_in_use "plc: cannot listen on 127.0.0.1:$AD: Address already in use" \
  "$D" --config="$W/plc_busy.json"
config http_busy "c['status_page']['port'] = $AD"
expect_one_line http_port_in_use "status_page: cannot listen on 127.0.0.1:$AD" \
  "$D" --config="$W/http_busy.json"
touch "$W/a_file"
config logs_bad "c['log_dir'] = '$W/a_file/logs'"
expect_one_line log_dir "log_dir $W/a_file/logs" "$D" --config="$W/logs_bad.json"

# Runs: the daemon against the stand-in, SIGTERM: exit 0 within a second, even
# with a client holding a connection to the status page open and silent.
config run 'pass'
CASES=$((CASES + 1))
"$D" --config="$W/run.json" > "$W/run.log" 2>&1 &
DPID=$!
PIDS+=($DPID)
for _ in $(seq 100); do grep -q "input ok" "$W/run.log" && break; sleep 0.05; done
grep -q "input ok" "$W/run.log" || fail "the daemon did not get input: $(cat "$W/run.log")"
"$PY" -c 'import socket, sys, time
s = socket.create_connection(("127.0.0.1", int(sys.argv[1])))
time.sleep(5)' "$HTTP" &
PIDS+=($!)
sleep 0.5
start=$(date +%s%N)
kill -TERM $DPID
wait $DPID
rc=$?
ms=$((($(date +%s%N) - start) / 1000000))
[ "$rc" -eq 0 ] || fail "SIGTERM: exit $rc"
[ "$ms" -lt 1000 ] || fail "SIGTERM: took $ms ms"
grep -q "stopped: " "$W/run.log" || fail "no summary line at stop"

# SIGTERM while the module is silent (every request waits its 800 ms timeout):
# the request is aborted, exit 0 within a second.
kill -TERM "${PIDS[0]}" 2> /dev/null
{ wait "${PIDS[0]}"; } 2> /dev/null
"$SIM" --layout="$LAYOUT" --maneuver=crosscut --rate_hz=20 --serve_modbus=127.0.0.1:$AD \
  --serve_fault=silent:2 > "$W/ad2.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 100); do grep -q "serving" "$W/ad2.log" && break; sleep 0.05; done
config silent 'c["input"]["timeout_ms"] = 800'
CASES=$((CASES + 1))
"$D" --config="$W/silent.json" > "$W/silent.log" 2>&1 &
DPID=$!
PIDS+=($DPID)
for _ in $(seq 100); do grep -q "input ok" "$W/silent.log" && break; sleep 0.05; done
for _ in $(seq 100); do grep -q "input lost" "$W/silent.log" && break; sleep 0.05; done
grep -q "input lost" "$W/silent.log" || fail "silent module: no 'input lost': $(cat "$W/silent.log")"
sleep 0.3
start=$(date +%s%N)
kill -TERM $DPID
wait $DPID
rc=$?
ms=$((($(date +%s%N) - start) / 1000000))
[ "$rc" -eq 0 ] || fail "SIGTERM while silent: exit $rc"
[ "$ms" -lt 1000 ] || fail "SIGTERM while silent: took $ms ms"

# The systemd unit: an unprivileged user, the check before the start, reload = SIGHUP.
UNIT="$SRC/data/systemd/wireposed.service"
CASES=$((CASES + 1))
grep -q '^User=wirepose$' "$UNIT" || fail "unit: not run as the unprivileged user wirepose"
grep -q '^ExecStartPre=.* --check$' "$UNIT" || fail "unit: no config check before the start"
grep -q '^ExecReload=/bin/kill -HUP \$MAINPID$' "$UNIT" || fail "unit: reload is not SIGHUP"
if command -v systemd-analyze > /dev/null; then
  sed "s|/usr/local/bin/wireposed|$D|" "$UNIT" > "$W/wireposed.service"
  timeout 20 systemd-analyze verify "$W/wireposed.service" > "$W/unit.log" 2>&1 ||
    fail "systemd-analyze verify: $(cat "$W/unit.log")"
  grep -q . "$W/unit.log" && fail "systemd-analyze verify warns: $(cat "$W/unit.log")"
else
  echo "note: systemd-analyze not installed: the unit's syntax is not verified here" >&2
fi

echo "wireposed_app_test: $CASES cases, $FAILS failures"
[ "$FAILS" -eq 0 ]
