#!/usr/bin/env bash
# chore inspect on a real mission log: timeline and key figures, damage handling (truncated and
# corrupt logs are read up to the damage, exit 1), and the HTML report rendered in headless
# Chromium, checked from the screenshot that its plots are drawn.
# Usage: report.sh CHORE_BINARY WORKDIR. Exit 77 (skipped) without chromium.
set -uo pipefail
CHORE=$(readlink -f "$1")
WORK=$2
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$WORK"
cd "$WORK" || exit 1
fail() { echo "FAIL: $*"; exit 1; }

"$CHORE" run "wipe the window" --quiet --log mission.lcm --json run.json >/dev/null 2>run.err || fail "the mission: $(tail -3 run.err)"
"$CHORE" inspect mission.lcm --html report.html --json inspect.json >inspect.out 2>&1 || fail "inspect: $(cat inspect.out)"
python3 - <<'PY' || fail "inspect JSON"
import json
r, run = json.load(open("inspect.json")), json.load(open("run.json"))
assert r["damage"] is None, r["damage"]
assert r["mission"]["success"] is True
phases = [e["detail"]["name"] for e in r["timeline"] if e["type"] == "phase"]
for p in ("fetch_tool", "drive", "approach", "execute", "retreat", "stow_tool"):
    assert p in phases, (p, phases)
kf = r["key_figures"]
assert abs(kf["coverage"] - run["coverage"]) < 1e-12 and kf["replans"] == run["replans"]
assert kf["status_messages"] > 5000 and kf["contact_cells_2cm"] > 50 and kf["base_path_m"] > 1
# the coverage map draws the footprint: its share of the pane within 5 points of the mission's coverage
assert abs(kf["coverage_map_share"] - run["coverage"]) < 0.05, (kf["coverage_map_share"], run["coverage"])
# the storage function of every level (5.64) is >= 0 at every status of the mission
assert len(kf["S_min_per_level_J"]) >= 3 and min(kf["S_min_per_level_J"]) >= 0, kf["S_min_per_level_J"]
print(f"ok: inspect: {len(r['timeline'])} timeline entries, {r['records']} records in {r['inspect_wall_time_s']:.2f} s")
PY

# a truncated log: read up to the cut, the damage's position reported, exit 1
size=$(stat -c %s mission.lcm)
head -c $((size / 2 + 7)) mission.lcm >truncated.lcm
"$CHORE" inspect truncated.lcm --json truncated.json >/dev/null 2>&1
rc=$?
[ $rc = 1 ] || fail "truncated log: exit $rc, expected 1"
# a corrupt one: 64 KiB of zeros a third into it (over several record headers)
cp mission.lcm corrupt.lcm
dd if=/dev/zero of=corrupt.lcm bs=1 count=65536 seek=$((size / 3)) conv=notrunc status=none
"$CHORE" inspect corrupt.lcm --json corrupt.json >/dev/null 2>&1
rc=$?
[ $rc = 1 ] || fail "corrupt log: exit $rc, expected 1"
python3 - "$size" <<'PY' || fail "damage reports"
import json, sys
size = int(sys.argv[1])
t, c = json.load(open("truncated.json")), json.load(open("corrupt.json"))
assert t["damage"] and "truncated" in t["damage"]["reason"], t["damage"]
assert size / 2 - 2000 < t["damage"]["offset"] <= size / 2 + 7, t["damage"]
assert c["damage"] and c["damage"]["offset"] <= size / 3 + 65536 and c["damage"]["offset"] > size / 3 - 4000, c["damage"]
assert len(t["timeline"]) > 2 and t["key_figures"]["status_messages"] > 1000  # what was before the damage
print(f"ok: truncated log damaged at byte {t['damage']['offset']} of {size}: {t['damage']['reason']}")
print(f"ok: corrupt log damaged at byte {c['damage']['offset']} (zeros at {size // 3}): {c['damage']['reason']}")
PY
# not a log, a missing file: exit 2
echo "hello" >notalog.lcm
"$CHORE" inspect notalog.lcm >/dev/null 2>&1; rc=$?
[ $rc = 2 ] || fail "not a log: exit $rc, expected 2"
"$CHORE" inspect does_not_exist.lcm >/dev/null 2>&1; rc=$?
[ $rc = 2 ] || fail "missing log: exit $rc, expected 2"
echo "ok: not a log and a missing file: exit 2"

# the report in headless Chromium
CHROMIUM=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$CHROMIUM" ]; then
  echo "SKIP: no chromium (scripts/test installs Debian's chromium)"
  exit 77
fi
shot() {
  rm -rf chromium-profile
  "$CHROMIUM" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking \
    --disable-component-update --disable-sync --user-data-dir="$WORK/chromium-profile" --hide-scrollbars \
    --window-size=1100,4200 --screenshot="$WORK/$2" "file://$WORK/$1" >chromium.log 2>&1
  [ -s "$2" ] || fail "chromium wrote no screenshot of $1: $(tail -3 chromium.log)"
}
COLORS=("storage_S1=#0050d0:300" "force=#e0007f:200" "force_limit=#d00000:100" "base_path=#1060ff:300"
        "coverage=#c7e9c0,#74c476,#31a354,#006d2c:300")
# from the report's DOM: the coverage map's wiped cells over the target's rectangle, the top view's
# scale bar and visible object labels (text, not tooltips)
python3 - <<'PY' || fail "the report's coverage map or top view"
import json, re
html = open("report.html").read()
run = json.load(open("run.json"))
cov = html[html.index('<figure id="coverage"'):]
cov = cov[:cov.index("</figure>")]
num = lambda a, tag: float(re.search(a + r'="([-0-9.e]+)"', tag).group(1))
target = re.search(r'<rect x="[^"]*" y="[^"]*" width="[^"]*" height="[^"]*" fill="#fff4d0"[^>]*>', cov).group(0)
tx, ty, tw, th = (num(k, target) for k in ("x", "y", "width", "height"))
cells = re.findall(r'<rect class="wiped"[^>]*>', cov)
px = num("width", cells[0])
inside = sum(1 for c in cells if tx - 1e-6 <= num("x", c) and num("x", c) + px <= tx + tw + 1e-6 and ty - 1e-6 <= num("y", c) and num("y", c) + px <= ty + th + 1e-6)
share = inside * px * px / (tw * th)
assert abs(share - run["coverage"]) < 0.05, (share, run["coverage"])
top = html[html.index('<figure id="topview"'):]
top = top[:top.index("</figure>")]
assert 'class="scalebar"' in top and ">1 m</text>" in top, "no scale bar"
labels = re.findall(r'<text class="label"[^>]*>([^<]+)</text>', top)
assert run["target"] in labels and "dock" in labels, labels
assert "start" in labels and "end" in labels, labels
assert top.count('class="heading"') >= 2, "no heading arrows along the base path"
print(f"ok: the coverage map covers {100 * share:.1f} % of the pane (mission coverage {100 * run['coverage']:.1f} %); the top view has a scale bar and {len(labels)} labels")
# the plots: nice ticks (a 1, 2 or 5 step, labels at its multiples), one quantity per axis with
# its unit, levels named by their tasks, phase names that do not overlap
figs = dict(re.findall(r'<figure id="([a-z_]+)">(.*?)</figure>', html, re.S))
for fid in ("storage_rate", "errors", "rot_errors", "force"):
    ticks = [float(t) for t in re.findall(r'<text class="ytick"[^>]*>([-0-9.e]+)</text>', figs[fid])]
    assert len(ticks) >= 3, (fid, ticks)
    steps = {round(b - a, 9) for a, b in zip(ticks, ticks[1:])}
    assert len(steps) == 1, (fid, ticks)
    step = steps.pop()
    mant = step / 10 ** __import__("math").floor(__import__("math").log10(step))
    assert min(abs(mant - m) for m in (1, 2, 5, 10)) < 1e-6, (fid, step)
    assert all(abs(t / step - round(t / step)) < 1e-6 for t in ticks), (fid, ticks)
    assert re.search(r'<text class="xtick"', figs[fid]), fid
for fid, unit in (("errors", "[m]"), ("rot_errors", "[rad]"), ("force", "[N]"), ("storage", "[J]")):
    ylabel = re.findall(r'transform="rotate\(-90[^>]*>([^<]+)</text>', figs[fid])
    assert ylabel and unit in ylabel[0], (fid, ylabel)
legend = re.findall(r'<text x="[^"]*" y="[^"]*" font-size="10">(S[0-9][^<]*)</text>', figs["storage"])
assert legend and any("cartesian" in l for l in legend), legend
phases = [(float(x), float(y), t) for x, y, t in re.findall(r'<text class="phase" x="([-0-9.]+)" y="([-0-9.]+)"[^>]*>([^<]+)</text>', figs["force"])]
assert len(phases) >= 5, phases
for i, (x, y, t) in enumerate(phases):
    for (x2, y2, t2) in phases[i + 1:]:
        if y == y2:
            assert x + 5.2 * len(t) <= x2 or x2 + 5.2 * len(t2) <= x, ("phase labels overlap", t, t2)
print(f"ok: the plots have nice ticks, units on every axis, levels named ({legend[0]}), {len(phases)} phase labels apart")
PY
shot report.html report.png
python3 "$HERE/png_colors.py" report.png "${COLORS[@]}" || fail "the report's plots are not all drawn"
# the check can fail: a page without the plots
echo "<html><body><h1>no plots</h1></body></html>" >blank.html
shot blank.html blank.png
if python3 "$HERE/png_colors.py" blank.png "${COLORS[@]}" >blank.out; then fail "the colour check passes a page without plots"; fi
echo "ok: a page without plots fails the check"
rm -f mission.lcm truncated.lcm corrupt.lcm  # ~130 MB
exit 0
