#!/usr/bin/env bash
# The whole test suite: installs the two independent MCAP checkers (once), then every test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-checkers.sh
cargo test --locked --no-fail-fast "$@"
