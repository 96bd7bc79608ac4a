#!/usr/bin/env bash
# Where marrow view's frame goes on lavapipe under Xvfb, and its frame rate side by side with a
# peer (docs/PERFORMANCE.md, "Where the viewer's frame goes").
#
#   tools/profile_viewer.sh profile [FLAGS...]   perf profile of 600 frames of CesiumMan at 1280x720,
#                                                 shares by thread kind and code kind
#   tools/profile_viewer.sh cpu [FLAGS...]       CPU ms a frame (a 750-frame run minus a 150-frame
#                                                 one), and the X server's
#   tools/profile_viewer.sh side ROUNDS [PEER]   alternating runs: panel closed, panel open, then
#                                                 PEER (a command printing NAME_fps=N), ROUNDS times
#
# MARROW (default target/release/marrow) and MODEL (default CesiumMan.glb) may be set. perf,
# Xvfb and xvfb-run must be installed; lavapipe's shaders are JIT code without symbols, so they
# show as one unknown kind, split here by the thread that runs them.
set -euo pipefail
MARROW=${MARROW:-target/release/marrow}
MODEL=${MODEL:-tests/assets/CesiumMan/glTF-Binary/CesiumMan.glb}
unset WAYLAND_DISPLAY
export VK_ICD_FILENAMES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
view() { "$MARROW" view "$MODEL" --size 1280x720 --present-mode immediate "$@"; }
private_x() {
  Xvfb :87 -screen 0 1600x1000x24 -nolisten tcp >/dev/null 2>&1 &
  XVFB=$!
  trap 'kill $XVFB' EXIT
  export DISPLAY=:87
  sleep 1
}
case ${1:-} in
profile)
  shift
  private_x
  data=$(mktemp)
  perf record -q -F 1999 -o "$data" "$MARROW" view "$MODEL" --size 1280x720 \
    --present-mode immediate --exit-after-frames 600 "$@" 2>&1 | tail -1
  perf report -i "$data" --no-children --sort comm,dso,sym -g none -F overhead,comm,dso,sym \
    --percent-limit 0 2>/dev/null | python3 -c '
import re, sys, collections
shares = collections.Counter()
for line in sys.stdin:
    m = re.match(r"\s*([\d.]+)%\s+(\S+)\s+(.*?)\s+\[.\]\s+(\S+)", line)
    if not m:
        continue
    pct, comm, dso, sym = float(m[1]), m[2], m[3], m[4]
    thread = "rasteriser threads" if comm.startswith("llvmpipe") else "main and queue threads"
    if "JIT" in dso:
        kind = "JIT code (shaders)"
    elif "lvp" in dso:
        kind = "lavapipe C"
    elif "kernel" in dso:
        kind = "kernel (the frame copied to the X server; scheduling)"
    else:
        kind = "other user code (" + dso.split("/")[-1] + ")"
    shares[(thread, kind)] += pct
for (thread, kind), pct in sorted(shares.items(), key=lambda kv: -kv[1]):
    if pct >= 0.3:
        print(f"{pct:5.1f}%  {thread:24s} {kind}")'
  echo "lavapipe's hottest addresses (objdump -d them: rep stos rows are clears):"
  perf report -i "$data" --no-children --dso libvulkan_lvp.so --sort sym -g none 2>/dev/null \
    | grep -v '^#' | grep -v '^$' | head -4
  rm -f "$data"
  ;;
cpu)
  shift
  private_x
  server() { awk '{print $14 + $15}' "/proc/$XVFB/stat"; }
  run() {
    local before after
    before=$(server)
    /usr/bin/time -f "%U %S" -o /tmp/profile_viewer.time "$MARROW" view "$MODEL" \
      --size 1280x720 --present-mode immediate "$@" >/dev/null 2>&1
    after=$(server)
    echo "$(cat /tmp/profile_viewer.time) $((after - before))"
  }
  read -r u1 s1 x1 <<<"$(run --exit-after-frames 150 "$@")"
  read -r u2 s2 x2 <<<"$(run --exit-after-frames 750 "$@")"
  python3 -c "print('cpu_ms_per_frame=%.2f xvfb_ms_per_frame=%.2f' % (($u2 + $s2 - $u1 - $s1) / 600e-3, ($x2 - $x1) * 10 / 600))"
  ;;
side)
  rounds=${2:-3}
  peer=${3:-}
  for r in $(seq "$rounds"); do
    echo "round $r, load $(cut -d' ' -f1 /proc/loadavg)"
    for flags in --no-panel ""; do
      # shellcheck disable=SC2086
      echo "marrow ${flags:-panel open}: $(xvfb-run -a -s '-screen 0 1600x1000x24' \
        "$MARROW" view "$MODEL" $flags --size 1280x720 --present-mode immediate \
        --exit-after-frames 1200 2>&1 | tail -1)"
    done
    if [ -n "$peer" ]; then $peer | tail -1; fi
  done
  ;;
*)
  sed -n '2,14p' "$0"
  exit 2
  ;;
esac
