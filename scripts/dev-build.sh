#!/usr/bin/env bash
# Developer build: compile the native module in release mode and drop it beside the Python
# sources, so that `PYTHONPATH=python python -m pytest` tests this checkout without installing.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet -p rempc-py
cp target/release/lib_core.so python/rempc/_core.abi3.so
