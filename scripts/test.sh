#!/usr/bin/env bash
# Install rempc with its test extras and run every test: the Rust workspace (cargo) and pytest.
# This is the README's test command and the whole of CI (.ci/run).
set -euo pipefail
cd "$(dirname "$0")/.."

# cddlib and GMP let pycddlib/pypoman build, so that the cdd cross-checks run too.
# They are optional: without them those tests are skipped, never failed.
if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  if ! dpkg -s libcdd-dev libgmp-dev >/dev/null 2>&1; then
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libcdd-dev libgmp-dev >/dev/null) \
      || echo "test.sh: could not install libcdd-dev/libgmp-dev; cdd cross-checks will be skipped"
  fi
fi

python3 -m pip install -q --disable-pip-version-check -e ".[test]"
python3 -m pip install -q --disable-pip-version-check "pycddlib>=3" "pypoman>=1.1" \
  || echo "test.sh: pycddlib/pypoman did not install; cdd cross-checks will be skipped"

# The portable wheel: built with the README's command (reusing the editable install's release
# build from target/, so seconds), manylinux-tagged and agreed by `auditwheel show`.
python3 scripts/check_wheel.py

cargo test --quiet
python3 -m pytest -q "$@"
