#!/usr/bin/env bash
# Render the report of `gnc run` (index.html) in a real browser (headless Debian chromium):
#   1. no script error and no console error (failed resource loads included),
#   2. every image loads (a checker script, added to a copy of the page in the same folder,
#      counts the <img> elements that completed with a non-zero natural width),
#   3. a screenshot is saved;
# and one replay page of the suite (every controller's run of case 1, with the selector and the
# telemetry strip) draws frames without errors. A copy of the report with a missing image must
# FAIL check 2 (the detector is tested too).
#
# Usage (from the workspace root): bash crates/gnc-cli/tests/report_browser.sh [OUT_DIR]
# Builds and runs `gnc run` in the dev profile (as `cargo test`); installs chromium if absent.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/../../.." && pwd)"
OUT="${1:-${CARGO_TARGET_DIR:-$ROOT/target}/report_browser}"
mkdir -p "$OUT"

# shellcheck source=../../../tools/headless-chromium.sh
source "$ROOT/tools/headless-chromium.sh"
ensure_chromium

echo "running the suite (gnc run)"
(cd "$ROOT" && cargo run -q -p gnc-cli --bin gnc -- run --quiet --out "$OUT/gnc-out")
INDEX="$OUT/gnc-out/index.html"
test -s "$INDEX"

CHECKER='<script>
window.addEventListener("load", function () {
  const imgs = Array.from(document.images);
  const bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); });
  const out = document.createElement("pre");
  out.id = "imgcheck";
  out.textContent = "images=" + imgs.length + " broken=" + bad.length + " " + bad.map(function (i) { return i.getAttribute("src"); }).join(" ");
  document.body.appendChild(out);
});
window.addEventListener("error", function (ev) {
  const e = document.getElementById("errors") || document.body.appendChild(Object.assign(document.createElement("pre"), { id: "errors" }));
  e.textContent += "error: " + ev.message;
}, true);
</script>'

# check_report PAGE LABEL: prints "images=N"; fails on errors or a broken image.
check_report() {
  local page="$1" label="$2" copy dom log line images broken
  copy="$(dirname "$page")/.check-$label.html"
  { sed -e 's|</body>||' -e 's|</html>||' "$page"; echo "$CHECKER"; echo '</body></html>'; } >"$copy"
  dom="$OUT/$label.dom.html"
  log="$OUT/$label.console.log"
  chrome --window-size=1400,1000 --virtual-time-budget=5000 --dump-dom "file://$copy" >"$dom" 2>"$log" || true
  rm -f "$copy"
  page_errors "$dom" "$log" "$label" || return 1
  line="$(grep -oE 'id="imgcheck">[^<]*' "$dom" | sed 's/.*>//' || true)"
  images="$(echo "$line" | grep -oE 'images=[0-9]+' | grep -oE '[0-9]+' || echo 0)"
  broken="$(echo "$line" | grep -oE 'broken=[0-9]+' | grep -oE '[0-9]+' || echo 1)"
  if [ -z "$line" ]; then echo "$label: the image check did not run"; return 1; fi
  if [ "$broken" -ne 0 ]; then echo "$label: images that did not load: $line"; return 1; fi
  if [ "$images" -lt 10 ]; then echo "$label: only $images images on the page"; return 1; fi
  echo "images=$images"
}

result="$(check_report "$INDEX" report)"
echo "report page: $result, all loaded, no console errors"

# Self-test of the detector: a copy with one missing figure must fail.
BROKEN="$OUT/gnc-out/.broken-index.html"
sed '0,/<img src="[^"]*"/s//<img src="report\/no-such-figure.svg"/' "$INDEX" >"$BROKEN"
if check_report "$BROKEN" broken >/dev/null; then
  rm -f "$BROKEN"; echo "FAIL: a report with a missing image passed the check"; exit 1
fi
rm -f "$BROKEN"
echo "detector self-test: a missing image is caught"

# One replay page of the suite: several runs, selector, telemetry strip.
REPLAY="$OUT/gnc-out/replays/case-01.html"
grep -q '<select id="run">' "$REPLAY"
dom="$OUT/replay.dom.html"; log="$OUT/replay.console.log"
chrome --window-size=1100,1400 --virtual-time-budget=3000 --dump-dom "file://$REPLAY" >"$dom" 2>"$log" || true
page_errors "$dom" "$log" replay
drawn="$(grep -oE 'id="drawn">[0-9]+<' "$dom" | grep -oE '[0-9]+' || echo 0)"
if [ "$drawn" -lt 30 ]; then echo "replay: only $drawn frames drawn"; exit 1; fi
echo "replay page with every controller's run of case 1: $drawn frames drawn, no errors"

chrome --window-size=1400,4000 --virtual-time-budget=3000 --hide-scrollbars --screenshot="$OUT/report.png" "file://$INDEX" >/dev/null 2>&1 || true
test -s "$OUT/report.png"
echo "screenshot: $OUT/report.png"
echo "report browser test: OK"
