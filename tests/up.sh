#!/usr/bin/env bash
# chore up starts the four components as processes (inside a network namespace of this test's
# own: only lo up, 224.0.0.0/4 routed to lo, ttl=0), chore send runs "wipe the window" on them,
# chore down stops them all: no process is left behind.
# Usage: up.sh CHORE_BINARY WORKDIR. Exit 77 (skipped) without network namespaces.
set -uo pipefail
CHORE=$(readlink -f "$1")
WORK=$2
rm -rf "$WORK"; mkdir -p "$WORK"
export CHORE_HOME="$WORK/home"
NS="chore_up_$$"
if ! ip netns add "$NS" 2>/dev/null; then
  echo "SKIP: cannot create a network namespace (needs root and iproute2)"
  exit 77
fi
cleanup() {
  ip netns pids "$NS" 2>/dev/null | xargs -r kill -9 2>/dev/null
  ip netns del "$NS" 2>/dev/null
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*"
  tail -5 "$WORK/up.err" "$WORK"/home/up/*.log 2>/dev/null
  exit 1
}
ip -n "$NS" link set lo up
ip -n "$NS" link set lo multicast on
ip -n "$NS" route add 224.0.0.0/4 dev lo
E=(ip netns exec "$NS")
"${E[@]}" "$CHORE" up --json "$WORK/up.json" 2>"$WORK/up.err" &
UP=$!
for _ in $(seq 100); do grep -q "chore up: running" "$WORK/up.err" && break; sleep 0.1; done
grep -q "chore up: running" "$WORK/up.err" || fail "chore up did not start"
# a second chore up is refused while one runs
"${E[@]}" "$CHORE" up 2>"$WORK/up2.err"; rc=$?
[ $rc = 2 ] && grep -q "runs already" "$WORK/up2.err" || fail "a second chore up: exit $rc: $(cat "$WORK/up2.err")"
"${E[@]}" "$CHORE" send "wipe the window" --json "$WORK/mission.json" >"$WORK/send.out" 2>"$WORK/send.err"; rc=$?
[ $rc = 0 ] || fail "chore send on chore up: exit $rc: $(tail -3 "$WORK/send.err"; cat "$WORK/mission.json" 2>/dev/null | head -c 600)"
python3 -c "import json,sys; r=json.load(open(sys.argv[1])); assert r['success'] and r['coverage'] > 0.95, r" "$WORK/mission.json" || fail "the mission"
echo "ok: chore send \"wipe the window\" on chore up: $(head -1 "$WORK/send.out")"
grep -q "4 of 4 running" "$WORK/up.err" || fail "no health line in 5 s"
echo "ok: $(grep "4 of 4 running" "$WORK/up.err" | tail -1)"
"${E[@]}" "$CHORE" down 2>"$WORK/down.err" || fail "chore down: $(cat "$WORK/down.err")"
wait "$UP"; rc=$?
[ $rc = 0 ] || fail "chore up after chore down: exit $rc"
sleep 0.5
left=$(ip netns pids "$NS" | wc -l)
[ "$left" = 0 ] || fail "$left processes left behind: $(ip netns pids "$NS" | xargs -r ps -o pid,args -p)"
[ ! -e "$CHORE_HOME/up.json" ] || fail "chore up's record left behind"
python3 -c "import json,sys; r=json.load(open(sys.argv[1])); assert r['exit_code'] == 0 and len(r['processes']) == 4 and all(p['exit'] == 'exit 0' for p in r['processes']), r" "$WORK/up.json" ||
  fail "chore up's JSON (each process ended by chore up, exit 0)"
echo "ok: chore down stopped all four ($(tail -1 "$WORK/up.err")), none left"
exit 0
