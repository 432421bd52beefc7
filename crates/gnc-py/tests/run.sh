#!/usr/bin/env bash
# The Python package's tests: a fresh venv under target/ with the pinned requirements, the wheel
# built in the dev profile (it reuses `cargo test`'s compiled dependencies), the `gnc` binary of
# the same profile, then pytest.
set -euo pipefail
cd "$(dirname "$0")/../../.."
venv=target/py-venv
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install -q --disable-pip-version-check -r crates/gnc-py/tests/requirements.txt
rm -rf target/py-wheels
"$venv/bin/maturin" build -q -m crates/gnc-py/Cargo.toml -i "$venv/bin/python" --out target/py-wheels
"$venv/bin/python" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps target/py-wheels/gnc-*.whl
cargo build -q -p gnc-cli
export GNC_BIN="$PWD/target/debug/gnc"
# Ray's workers must not spin up dashboards or usage reporting in CI.
export RAY_USAGE_STATS_ENABLED=0
cd crates/gnc-py/tests
"../../../$venv/bin/python" -m pytest -q -p no:cacheprovider .
