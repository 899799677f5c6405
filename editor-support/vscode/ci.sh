#!/usr/bin/env bash
# CI entry point for the VS Code extension: clean install from package-lock.json,
# type-check and compile the client, then run the grammar tests.
# Needs only Node (>= 20) and npm; nothing is installed globally.
set -euo pipefail
cd "$(dirname "$0")"

# No dependency needs its install script to compile or test (the only one, in
# @vscode/vsce-sign, sets up a signing binary that packaging does not use).
npm ci --ignore-scripts --no-audit --no-fund
npm run compile
npm run test:grammar
