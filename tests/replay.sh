#!/usr/bin/env bash
# chore replay and chore diff on real mission logs:
#   - replaying a chore run log (normal, blocked, controller killed) reports identical
#   - a knowledge-base value that matters makes --check report the first divergence (exit 1)
#   - --resimulate gives the same outcome (same command and seed)
#   - chore diff of the blocked vs the normal window mission names the replan first
# Usage: replay.sh CHORE_BINARY WORKDIR
set -uo pipefail
CHORE=$(readlink -f "$1")
WORK=$2
mkdir -p "$WORK"
cd "$WORK" || exit 1
fail() { echo "FAIL: $*"; exit 1; }

"$CHORE" run "wipe the window" --quiet --log normal.lcm --json normal.json >/dev/null 2>normal.err || fail "normal mission: $(tail -3 normal.err)"
"$CHORE" run "wipe the window" --scene-variant blocked --quiet --log blocked.lcm >/dev/null 2>blocked.err || fail "blocked mission"
"$CHORE" run "wipe the window" --kill-controller-at 15 --quiet --log killed.lcm >/dev/null 2>&1
[ $? = 1 ] || fail "the killed mission should fail"

for log in normal blocked killed; do
  "$CHORE" replay $log.lcm --check --json replay_$log.json >replay_$log.out 2>&1 || fail "replay of $log: $(cat replay_$log.out)"
  echo "ok: $(head -2 replay_$log.out | tr '\n' ' ')"
done
python3 - <<'PY' || fail "replay JSON"
import json
for log in ("normal", "blocked", "killed"):
    r = json.load(open(f"replay_{log}.json"))
    assert r["identical"] is True and r["first_divergence"] is None, r["first_divergence"]
    c = r["compared"]
    assert c["outputs"] == c["recorded_outputs"] > 10, c
    assert c["by_channel"]["CHORE_MISSION_EVENT"] >= 10 and c["by_channel"]["CHORE_CONTROLLER_CONFIG"] > 10, c
PY

# a changed value that matters: the window's normal stiffness
"$CHORE" replay normal.lcm --check --set wipe_window.cartesian.stiffness.translational=200,500,1000 --json changed.json >changed.out 2>&1
rc=$?
[ $rc = 1 ] || fail "replay with a changed stiffness: exit $rc, expected 1: $(cat changed.out)"
python3 - <<'PY' || fail "the first divergence"
import json
d = json.load(open("changed.json"))["first_divergence"]
assert d["channel"] == "CHORE_CONTROLLER_CONFIG" and d["field"] == "/cartesian/0/k_tra/0", d
assert d["recorded"] == 100.0 and d["replayed"] == 200.0, d
assert d["t"] > 30, d  # at the first work configuration, after the drive
print(f"ok: changed stiffness: first divergence at {d['t']:.3f} s on {d['channel']} {d['field']}: {d['recorded']} -> {d['replayed']}")
PY
# a bad --set: exit 2, and the edited copy of the knowledge base is not left behind (nor is
# the one of a good --set above)
mkdir -p tmpdir && rm -f tmpdir/*
TMPDIR=$PWD/tmpdir "$CHORE" replay normal.lcm --set wipe_window.no_such_param=1 >/dev/null 2>&1; rc=$?
[ $rc = 2 ] || fail "replay with an unknown parameter: exit $rc, expected 2"
TMPDIR=$PWD/tmpdir "$CHORE" replay normal.lcm --set wipe_window.path.speed=0.2 >/dev/null 2>&1
[ -z "$(ls tmpdir)" ] || fail "temporary files left: $(ls tmpdir)"

# the same command and seed against the simulator: the same outcome
"$CHORE" replay normal.lcm --resimulate --check --quiet --json resim.json >resim.out 2>&1 || fail "resimulation: $(cat resim.out)"
echo "ok: $(grep resimulation resim.out)"

# blocked vs normal: the replan first
"$CHORE" diff normal.lcm blocked.lcm --json diff.json >diff.out 2>&1 || fail "diff: $(cat diff.out)"
python3 - <<'PY' || fail "diff"
import json
r = json.load(open("diff.json"))
f = r["first_difference"]
assert f["what"] == "replans", f
assert "local_minimum" in f["note"], f
assert r["inputs_differ"] == {"variant": ["", "blocked"]}, r["inputs_differ"]
print(f"ok: chore diff normal vs blocked: first difference: {f['what']}: {f['note']}")
PY
"$CHORE" diff normal.lcm normal.lcm --json same.json >/dev/null 2>&1 || fail "diff of a log with itself"
python3 -c "import json,sys; r=json.load(open('same.json')); sys.exit(0 if r['identical_outcome'] and not r['differences'] else 1)" ||
  fail "a log differs from itself"
echo "ok: a log does not differ from itself"
full=$(stat -c %s normal.lcm)
rm -f normal.lcm blocked.lcm killed.lcm
# --log-rate: the 1 kHz channels decimated, a smaller log that inspect reads and replay refuses
"$CHORE" run "wipe the window" --quiet --log-rate 50 --log slim.lcm >/dev/null 2>&1 || fail "run --log-rate"
slim=$(stat -c %s slim.lcm)
[ $((slim * 4)) -lt "$full" ] || fail "a 50 Hz log ($slim bytes) should be under a quarter of the full one ($full)"
"$CHORE" inspect slim.lcm >/dev/null 2>&1 || fail "inspect of a decimated log"
"$CHORE" replay slim.lcm --check >slim_replay.out 2>&1
[ $? = 2 ] || fail "replay of a decimated log should exit 2"
grep -q "replay needs every message" slim_replay.out || fail "replay of a decimated log said: $(cat slim_replay.out)"
echo "ok: --log-rate 50: $slim of $full bytes; inspect reads it, replay refuses it"
rm -f slim.lcm

# chore run --set: the mission runs on an edited copy of the knowledge base (the base one keeps
# its value), the result and the log record the edit, and the replay makes the same copy
export CHORE_HOME="$WORK/set_home"
"$CHORE" run "clean the mug" --quiet --json mug.json >/dev/null 2>&1 || fail "mug mission"
"$CHORE" run "clean the mug" --set clean_mug.path.speed=0.025 --quiet --log set.lcm --json set.json >/dev/null 2>set.err || fail "run --set: $(cat set.err)"
python3 - <<'PY' || fail "run --set JSON"
import json
a, b = json.load(open("mug.json")), json.load(open("set.json"))
assert b["kb_edits"]["set"] == ["clean_mug.path.speed=0.025"], b["kb_edits"]
assert b["sim_time_s"] > a["sim_time_s"] + 5, (a["sim_time_s"], b["sim_time_s"])  # the slower path took longer
PY
[ "$("$CHORE" kb get clean_mug.path.speed --json - | python3 -c 'import json,sys; print(json.load(sys.stdin)["value"])')" = "0.05" ] ||
  fail "run --set changed the knowledge base itself"
"$CHORE" replay set.lcm --check >set_replay.out 2>&1 || fail "replay of the --set mission: $(cat set_replay.out)"
before=$(ls "${TMPDIR:-/tmp}" | grep -c chore_kb_ || true)
"$CHORE" run "clean the mug" --set clean_mug.path.speed=fast --quiet >/dev/null 2>bad.err
[ $? = 2 ] || fail "a bad --set should exit 2"
grep -q "not a number in m/s" bad.err || fail "bad --set said: $(cat bad.err)"
after=$(ls "${TMPDIR:-/tmp}" | grep -c chore_kb_ || true)
[ "$before" = "$after" ] || fail "a refused --set left a copy behind"
echo "ok: chore run --set runs on an edited copy, replays identically"

exit 0
