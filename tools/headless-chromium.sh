# Shared by the browser tests (source it): Debian's chromium, installed when absent, started
# headless with its own empty profile and without background networking (the machine's
# network is closed; without these flags chromium retries connections at every start).
#
#   ensure_chromium                 install the chromium package if the command is missing
#   chrome ARGS... URL              run headless chromium once (120 s at most), stderr = its log
#   page_errors DOM LOG LABEL       fail (return 1) when the page's #errors box is not empty or
#                                   the console log has an error line; prints what it found

ensure_chromium() {
  if ! command -v chromium >/dev/null 2>&1; then
    echo "chromium not found: installing Debian's chromium package"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq chromium
  fi
}

chrome() {
  local profile status
  profile="$(mktemp -d)"
  status=0
  timeout 120 chromium --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
    --disable-background-networking --disable-component-update --disable-sync \
    --user-data-dir="$profile" --enable-logging=stderr --v=0 "$@" || status=$?
  rm -rf "$profile"
  return $status
}

page_errors() {
  local dom="$1" log="$2" label="$3" errors
  errors="$(sed -n 's/.*<pre id="errors">\([^<]*\)<\/pre>.*/\1/p' "$dom")"
  if [ -n "$errors" ]; then echo "$label: page reported errors: $errors"; return 1; fi
  if grep -E 'CONSOLE.*(Uncaught|[Ee]rror)|Uncaught |ERR_FILE_NOT_FOUND|Failed to load resource' "$log" >/dev/null; then
    echo "$label: console errors:"; grep -E 'CONSOLE|Uncaught|ERR_FILE|Failed to load' "$log"; return 1
  fi
  return 0
}
