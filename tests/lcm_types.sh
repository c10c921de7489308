#!/usr/bin/env bash
# The generated Python types decode a mission log, every record of it (lcm-gen --python of
# messages/*.lcm; a fingerprint that does not match a type fails its decode); the Java types for
# lcm-spy are in build/messages/chore_msgs.jar when javac and lcm.jar were found, and load.
# Usage: lcm_types.sh CHORE_BINARY PYTHON_TYPES_DIR JAR_OR_EMPTY WORKDIR
set -uo pipefail
CHORE=$(readlink -f "$1")
PYDIR=$(readlink -f "$2")
JAR=${3:+$(readlink -f "$3")}
WORK=$4
mkdir -p "$WORK"
cd "$WORK" || exit 1
fail() { echo "FAIL: $*"; exit 1; }
export CHORE_HOME="$WORK/home"  # a knowledge base of its own (tests run in parallel)

"$CHORE" run "clean the mug" --quiet --log mug.lcm >/dev/null 2>mug.err || fail "mission: $(tail -3 mug.err)"
trap 'rm -f "$WORK/mug.lcm"' EXIT  # ~100 MB
PYTHONPATH="$PYDIR" python3 - mug.lcm <<'PY' || fail "python decode"
import struct, sys, collections, inspect
import chore_msgs
types = {}
for name in dir(chore_msgs):
    t = getattr(chore_msgs, name)
    if inspect.isclass(t) and hasattr(t, "_get_packed_fingerprint"):
        types[t._get_packed_fingerprint()] = t
assert len(types) >= 14, sorted(t.__name__ for t in types.values())
counts = collections.Counter()
channels = {}
with open(sys.argv[1], "rb") as f:
    data = f.read()
off = 0
while off < len(data):
    sync, _, _, clen, dlen = struct.unpack(">IqqII", data[off:off + 28])
    assert sync == 0xEDA1DA01, ("sync", off)
    ch = data[off + 28:off + 28 + clen].decode()
    payload = data[off + 28 + clen:off + 28 + clen + dlen]
    off += 28 + clen + dlen
    t = types.get(payload[:8])
    assert t is not None, ("no type for", ch)
    msg = t.decode(payload)  # raises on a fingerprint or length mismatch
    counts[t.__name__] += 1
    channels[ch] = t.__name__
    if t.__name__ == "robot_state_t" and counts[t.__name__] == 1:
        assert msg.n == len(msg.q) > 20, msg.n
    if t.__name__ == "mission_event_t":
        assert msg.type, msg
for need in ("robot_state_t", "controller_status_t", "controller_config_t", "plan_request_t", "plan_response_t", "mission_event_t"):
    assert counts[need] > 0, (need, dict(counts))
print("ok: decoded %d records of %d types on %d channels" % (sum(counts.values()), len(counts), len(channels)))
PY
if [ -n "$JAR" ]; then
  [ -f "$JAR" ] || fail "no $JAR"
  jar tf "$JAR" >jar.txt || fail "jar tf $JAR"  # (a file: grep -q on a pipe would SIGPIPE it)
  grep -q "chore_msgs/robot_state_t.class" jar.txt || fail "the jar holds no robot_state_t"
  cat > Load.java <<'JAVA'
public class Load {
  public static void main(String[] a) throws Exception {
    Class<?> c = Class.forName("chore_msgs.robot_state_t");
    Object m = c.getConstructor().newInstance();
    System.out.println("ok: java loads " + c.getName() + " fingerprint " + c.getField("LCM_FINGERPRINT").getLong(null));
  }
}
JAVA
  javac -cp "/usr/share/java/lcm.jar:$JAR" Load.java && java -cp "/usr/share/java/lcm.jar:$JAR:." Load || fail "java types"
fi
echo "ok"
