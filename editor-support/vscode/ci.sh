#!/usr/bin/env bash
# CI entry point for the VS Code extension: clean install from package-lock.json,
# type-check and compile the client, run the grammar tests, then the language
# server's features through the client library.
# Needs only Node (>= 20) and npm; nothing is installed globally.
set -euo pipefail
cd "$(dirname "$0")"

# No dependency needs its install script to compile or test (the only one, in
# @vscode/vsce-sign, sets up a signing binary that packaging does not use).
npm ci --ignore-scripts --no-audit --no-fund
npm run compile
npm run test:grammar
# The language server's editor features through the client library (needs the opq
# binary: .ci/run has built it with `cargo test`; OPQ_BIN overrides).
if [ -z "${OPQ_BIN:-}" ] && [ ! -x ../../target/debug/opq ]; then
  (cd ../.. && cargo build --quiet)
fi
npm run test:lsp
