#!/usr/bin/env bash
# Render the rocket replay page in a real browser (headless Debian chromium) and check it:
#   1. no script error and no console.error (the page's #errors box stays empty; chromium's
#      console log has no "Uncaught"/error line),
#   2. frames advance (the page's #drawn counter after 3 s of virtual time),
#   3. a screenshot is saved.
# A deliberately broken copy of the page must FAIL check 1 (the detector is tested too).
#
# Usage (from the workspace root): bash crates/gnc-rocket/tests/replay_browser.sh [OUT_DIR]
# Installs Debian's chromium with apt-get when it is absent (needs root, as in CI containers);
# the browser start is tools/headless-chromium.sh, shared with the report's test.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/../../.." && pwd)"
OUT="${1:-${CARGO_TARGET_DIR:-$ROOT/target}/replay_browser}"
mkdir -p "$OUT"

# shellcheck source=../../../tools/headless-chromium.sh
source "$ROOT/tools/headless-chromium.sh"
ensure_chromium

echo "building the demo episodes"
(cd "$ROOT" && cargo run -q -p gnc-rocket --example rocket_scenarios -- "$OUT/scenarios")
PAGE="$OUT/scenarios/rocket-hover/replay.html"
test -s "$PAGE"

# check PAGE LABEL: prints the number of frames drawn; fails on any error.
check() {
  local page="$1" label="$2" dom log drawn errors
  dom="$OUT/$label.dom.html"
  log="$OUT/$label.console.log"
  chrome --window-size=1100,1000 --virtual-time-budget=3000 --dump-dom "file://$page" >"$dom" 2>"$log" || true
  drawn="$(grep -oE 'id="drawn">[0-9]+<' "$dom" | grep -oE '[0-9]+' || echo 0)"
  page_errors "$dom" "$log" "$label" || return 1
  if [ "$drawn" -lt 30 ]; then echo "$label: only $drawn frames drawn"; return 1; fi
  echo "$drawn"
}

drawn="$(check "$PAGE" hover)"
echo "replay page: $drawn frames drawn in 3 s of virtual time, no errors"

# Self-test of the detector: a page with a script error must fail.
BROKEN="$OUT/broken.html"
sed 's|<script>|<script>setTimeout(function () { undefinedFunction(); }, 100);</script><script>|' "$PAGE" >"$BROKEN"
if check "$BROKEN" broken >/dev/null; then
  echo "FAIL: the broken page passed the error check"; exit 1
fi
echo "detector self-test: broken page rejected"

chrome --window-size=1100,1000 --virtual-time-budget=2000 --screenshot="$OUT/replay.png" "file://$PAGE" >/dev/null 2>&1 || true
test -s "$OUT/replay.png"
echo "screenshot: $OUT/replay.png"
echo "replay browser test: OK"
