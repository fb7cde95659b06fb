#!/usr/bin/env bash
# The whole test suite: installs the two independent MCAP checkers (once), then every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-checkers.sh
# On CI (a clean clone) incremental caches are never reused: writing them only costs compile time.
if [ "${CI:-}" = true ]; then export CARGO_INCREMENTAL="${CARGO_INCREMENTAL:-0}"; fi
cargo test --locked --no-fail-fast "$@"
