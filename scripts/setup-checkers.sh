#!/usr/bin/env bash
# Installs the two independent MCAP checkers the tests run over our output:
#   .venv-check/         Python `mcap` + `mcap-protobuf-support` for ../shared/tools/check-mcap.py
#   target/node-mcap-check/  the TypeScript MCAP stack Foxglove is built on (../shared/tools/node-mcap-check)
# Idempotent: does nothing when both are already in place.
set -euo pipefail
cd "$(dirname "$0")/.."
shared=../shared/tools
if [ ! -x .venv-check/bin/python ] || ! .venv-check/bin/python -c 'import mcap, mcap_protobuf' 2>/dev/null; then
  python3 -m venv .venv-check
  .venv-check/bin/pip install --quiet --disable-pip-version-check mcap==1.6.0 mcap-protobuf-support==0.6.0
fi
if [ ! -d target/node-mcap-check/node_modules/@mcap/core ]; then
  mkdir -p target/node-mcap-check
  cp "$shared"/node-mcap-check/package.json "$shared"/node-mcap-check/check.mjs target/node-mcap-check/
  (cd target/node-mcap-check && npm install --silent --no-audit --no-fund >/dev/null)
fi
