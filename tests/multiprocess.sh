#!/usr/bin/env bash
# The components as separate processes on UDP multicast inside a network namespace of this
# test's own (only lo up, 224.0.0.0/4 routed to lo, ttl=0): nothing leaves the namespace.
#   0. no plant yet: chore send hears the executive take the command at once, the mission ends
#      "no robot state" (exit 1) after 5 s; a stop while it waits ends it at once
#   1. a command naming an unknown object: chore send exits 2 and lists the known ones
#   2. "stop" ends a running mission
#   3. "wipe the window": the controller process is killed mid-mission; the executive reports
#      "controller silent" within 100 ms of sim time after the last controller message, the
#      mission ends with exit 1 and that reason, the executive keeps serving ("status")
#   4. lcm-logger recorded the run; chore inspect reads its log
# Usage: multiprocess.sh CHORE_BINARY WORKDIR. Exit 77 (skipped) without network namespaces.
set -uo pipefail
CHORE=$(readlink -f "$1")
WORK=$2
mkdir -p "$WORK"
NS="chore_test_$$"
URL="udpm://239.255.76.67:7667?ttl=0"
if ! ip netns add "$NS" 2>/dev/null; then
  echo "SKIP: cannot create a network namespace (needs root and iproute2)"
  exit 77
fi
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done
  sleep 0.5
  for p in "${PIDS[@]}"; do kill -9 "$p" 2>/dev/null; done
  ip netns del "$NS" 2>/dev/null
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  for f in "$WORK"/*.err; do echo "--- $f"; tail -5 "$f"; done
  exit 1
}
# waitFor TEXT FILE SECONDS: until FILE holds TEXT
waitFor() {
  for _ in $(seq $(($3 * 10))); do
    grep -q "$1" "$2" 2>/dev/null && return 0
    sleep 0.1
  done
  return 1
}
ip -n "$NS" link set lo up
ip -n "$NS" link set lo multicast on
ip -n "$NS" route add 224.0.0.0/4 dev lo
[ "$(ip -n "$NS" -o link show | wc -l)" = 1 ] || fail "the namespace has more than lo"
E=(ip netns exec "$NS")

"${E[@]}" lcm-logger --quiet --lcm-url="$URL" --force "$WORK/multiprocess.lcm" >"$WORK/logger.err" 2>&1 & LOGGER=$!; PIDS+=($LOGGER)
"${E[@]}" "$CHORE" node controller --lcm "$URL" 2>"$WORK/controller.err" & CTRL=$!; PIDS+=($CTRL)
"${E[@]}" "$CHORE" node planner --lcm "$URL" 2>"$WORK/planner.err" & PIDS+=($!)
"${E[@]}" "$CHORE" serve --lcm "$URL" 2>"$WORK/serve.err" & PIDS+=($!)
sleep 1

# 0. no plant: the executive answers at once (send's connect timeout is 2 s here) and the
# mission ends for the missing robot state; a stop while it waits ends it at once
"${E[@]}" "$CHORE" send "wipe the window" --lcm "$URL" --connect-timeout 2 --json "$WORK/noplant.json" >"$WORK/noplant.out" 2>"$WORK/noplant.err"
rc=$?
[ $rc = 1 ] || fail "no plant: exit $rc, expected 1"
grep -q "the executive runs" "$WORK/noplant.err" || fail "no plant: chore send did not hear the executive take the command"
python3 -c "import json,sys; r=json.load(open(sys.argv[1])); assert r['reason'].startswith('no robot state'), r['reason']" "$WORK/noplant.json" ||
  fail "no plant: the mission's reason"
echo "ok: no plant -> $(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['reason'])" "$WORK/noplant.json")"
"${E[@]}" "$CHORE" send "wipe the window" --lcm "$URL" --json "$WORK/waitstop.json" >"$WORK/waitstop.out" 2>"$WORK/waitstop.err" &
SEND=$!
waitFor "the executive runs" "$WORK/waitstop.err" 10 || fail "no plant: no answer to the second command"
T0=$(date +%s.%N)
"${E[@]}" "$CHORE" send stop --lcm "$URL" --connect-timeout 10 >"$WORK/waitstop_stop.out" 2>&1 || fail "send stop while waiting"
wait "$SEND"
T1=$(date +%s.%N)
python3 -c "import json,sys; r=json.load(open(sys.argv[1])); assert r['reason'] == 'stopped by the user', r['reason']" "$WORK/waitstop.json" ||
  fail "a stop while waiting for the plant: the mission's reason"
python3 -c "import sys; assert float(sys.argv[2]) - float(sys.argv[1]) < 3.0" "$T0" "$T1" || fail "a stop while waiting took more than 3 s"
echo "ok: stop while waiting for the plant ends the mission \"stopped by the user\""

"${E[@]}" "$CHORE" node plant --lcm "$URL" --speed 0 2>"$WORK/plant.err" & PIDS+=($!)
sleep 1

# 1. unknown object
"${E[@]}" "$CHORE" send "wipe the sofa" --lcm "$URL" --connect-timeout 20 >"$WORK/unknown.out" 2>"$WORK/unknown.err"
rc=$?
[ $rc = 2 ] || fail "unknown object: exit $rc, expected 2"
grep -q "known objects: .*kitchen_window" "$WORK/unknown.err" || fail "unknown object: the known objects are not listed"
echo "ok: \"wipe the sofa\" -> exit 2: $(cat "$WORK/unknown.err")"

# 2. "stop" while a mission runs: it ends with that reason (exit 1), the robot holds
"${E[@]}" "$CHORE" send "wipe the window" --lcm "$URL" --json "$WORK/stopped.json" >"$WORK/stopped.out" 2>"$WORK/stopped.err" &
SEND=$!
waitFor "fetch_tool" "$WORK/stopped.err" 30
"${E[@]}" "$CHORE" send stop --lcm "$URL" --connect-timeout 10 >"$WORK/stop.out" 2>&1 || fail "send stop: $(cat "$WORK/stop.out")"
wait "$SEND"
rc=$?
[ $rc = 1 ] || fail "a stopped mission: exit $rc, expected 1"
python3 -c "import json,sys; r=json.load(open(sys.argv[1])); assert r['reason'] == 'stopped by the user', r['reason']" "$WORK/stopped.json" ||
  fail "the stopped mission's reason"
echo "ok: \"stop\" during a mission: $(cat "$WORK/stop.out"); the mission ends \"stopped by the user\", exit 1"

# 3. kill the controller once the robot drives
"${E[@]}" "$CHORE" send "wipe the window" --lcm "$URL" --json "$WORK/mission.json" >"$WORK/send.out" 2>"$WORK/send.err" &
SEND=$!
waitFor "drive " "$WORK/send.err" 60 || fail "the mission did not reach the drive phase in 60 s"
sleep 1
kill -9 "$CTRL"
echo "ok: killed the controller process during: $(grep -a 'drive ' "$WORK/send.err" | tail -1 | tr -d '\r')"
wait "$SEND"
rc=$?
[ $rc = 1 ] || fail "after the kill: chore send exit $rc, expected 1"
python3 - "$WORK/mission.json" <<'EOF' || fail "the mission summary"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["success"] is False, r["success"]
assert r["reason"] == "controller silent", r["reason"]
sil = [d for d in r["detections"] if d["type"] == "controller_silent"]
assert len(sil) == 1, r["detections"]
lag = sil[0]["t"] - sil[0]["detail"]["since_s"]
assert 0 < lag <= 0.1 + 1e-6, lag
holds = [d for d in r["decisions"] if d["detail"]["action"] == "hold safely"]
assert holds, r["decisions"]
print(f"ok: controller silent reported {1000 * lag:.0f} ms (sim) after the controller's last message, then: hold safely; exit 1")
EOF
"${E[@]}" "$CHORE" send status --lcm "$URL" --connect-timeout 10 >"$WORK/status.out" 2>&1 || fail "chore serve did not answer status after the failed mission"
grep -q '"idle"' "$WORK/status.out" || fail "status: $(cat "$WORK/status.out")"
echo "ok: the executive still serves: $(cat "$WORK/status.out")"
# 4. the same mission id again (chore send repeats its command when the end did not reach it):
# that mission's end at once, no new mission
MID=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['mission_id'])" "$WORK/mission.json")
"${E[@]}" "$CHORE" send "wipe the window" --id "$MID" --lcm "$URL" --json "$WORK/again.json" --connect-timeout 10 >"$WORK/again.out" 2>"$WORK/again.err"
rc=$?
[ $rc = 1 ] || fail "the same id again: exit $rc, expected the mission's 1"
python3 -c "import json,sys; r=json.load(open(sys.argv[1])); assert r['mission_id'] == int(sys.argv[2]) and r['reason'] == 'controller silent', r" "$WORK/again.json" "$MID" ||
  fail "the same id again: not that mission's end"
"${E[@]}" "$CHORE" send status --lcm "$URL" --connect-timeout 10 >"$WORK/status2.out" 2>&1 || fail "status after the repeat"
python3 -c "import json,sys; n=[json.loads(open(f).read().split(' ', 1)[1])['missions_run'] for f in sys.argv[1:]]; assert n[0] == n[1], n" "$WORK/status.out" "$WORK/status2.out" ||
  fail "the same id again started a mission: $(cat "$WORK/status.out") / $(cat "$WORK/status2.out")"
echo "ok: the same id again ($MID): that mission's end, exit 1, no new mission"
kill -INT "$LOGGER"; wait "$LOGGER" 2>/dev/null
[ -s "$WORK/multiprocess.lcm" ] || fail "lcm-logger recorded nothing"
echo "ok: lcm-logger recorded $(stat -c %s "$WORK/multiprocess.lcm") bytes"
# chore inspect reads lcm-logger's log of the multi-process run (its stamps are wall clock; the
# messages carry sim time)
"$CHORE" inspect "$WORK/multiprocess.lcm" --mission "$MID" --html "$WORK/multiprocess.html" --json "$WORK/inspect.json" >"$WORK/inspect.out" 2>&1
rc=$?
[ $rc = 0 ] || fail "inspect of lcm-logger's log: exit $rc: $(tail -3 "$WORK/inspect.out")"
python3 - "$WORK/inspect.json" <<'EOF2' || fail "inspect of lcm-logger's log"
import json, sys
r = json.load(open(sys.argv[1]))
types = [e["type"] for e in r["timeline"]]
assert "controller_silent" in types, types
assert r["mission"]["reason"] == "controller silent", r["mission"]
assert r["key_figures"]["status_messages"] > 100
# the stopped missions too, as a rule; lcm-logger's UDP socket may drop its few early events when
# the machine is loaded (seen once with the mission test running alongside), so only this one is a must
assert 1 <= len(r["missions"]) <= 4, r["missions"]  # (with the two that waited for the plant)
print(f"ok: chore inspect of lcm-logger's log: {r['records']} records, {len(r['missions'])} missions, the killed one's timeline has {len(types)} entries incl. controller_silent")
EOF2
rm -f "$WORK/multiprocess.lcm"
exit 0
