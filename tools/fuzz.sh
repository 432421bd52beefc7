#!/usr/bin/env bash
# Run the cargo-fuzz targets (fuzz/) for a given time each (not part of CI):
#   bash tools/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]      (default 600 s, both targets)
# Seeds: the built-in scenarios and the free-fall replay the rocket example writes. Corpora, artifacts and
# logs stay under fuzz/ (ignored by git). Needs cargo-fuzz (`cargo install cargo-fuzz`); on a
# stable toolchain RUSTC_BOOTSTRAP=1 lets it use the nightly-only sanitizer flags. Runs at
# nice 15. Exit status: non-zero when a target found a crash (see fuzz/artifacts/TARGET/).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
SECS="${1:-600}"
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -gt 0 ] || TARGETS=(scenario_toml replay_json)
export RUSTC_BOOTSTRAP=1
cd "$ROOT/fuzz"
command -v cargo-fuzz >/dev/null 2>&1 || { echo "cargo-fuzz missing: cargo install cargo-fuzz"; exit 2; }

# Seed corpora.
mkdir -p corpus/scenario_toml corpus/replay_json logs
cp "$ROOT"/scenarios/*.toml corpus/scenario_toml/
# The free-fall replay (about 60 kB) fits -max_len below; longer ones would be cut.
if [ ! -s corpus/replay_json/seed-freefall.json ]; then
  (cd "$ROOT" && cargo run -q --release -p gnc-rocket --example rocket_scenarios -- "$ROOT/fuzz/target/seed-scenarios")
  cp "$ROOT/fuzz/target/seed-scenarios/rocket-freefall/replay.json" corpus/replay_json/seed-freefall.json
fi

status=0
for t in "${TARGETS[@]}"; do
  echo "== $t for $SECS s"
  # -max_len: scenario files and replays are larger than libFuzzer's 4 kB default.
  if ! nice -n 15 cargo fuzz run "$t" "corpus/$t" -- -max_total_time="$SECS" -max_len=65536 \
      -print_final_stats=1 >"logs/$t.log" 2>&1; then
    echo "$t: FAILED (crash or build error), see fuzz/logs/$t.log and fuzz/artifacts/$t/"
    status=1
  fi
  grep -E '^stat::number_of_executed_units|^Done [0-9]+ runs' "logs/$t.log" || tail -5 "logs/$t.log"
done
exit $status
