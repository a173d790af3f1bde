#!/usr/bin/env bash
# Re-record the full reproduction committed under docs/reproduction/ and the verdicts that
# quick runs compare themselves with (python/rempc/experiments/data/full_run_verdicts.json).
# Run on an installed checkout (pip install -e .); takes a few minutes on two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
rempc reproduce --full --out docs/reproduction "$@"
python3 -c "
import subprocess
from rempc.experiments.report import record_verdicts
commit = subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], capture_output=True,
                        text=True).stdout.strip() or None
print(record_verdicts('docs/reproduction/results.json', commit=commit))
"
