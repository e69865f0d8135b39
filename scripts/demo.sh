#!/usr/bin/env bash
# The main job end to end: make (or start) this user's archive, migrate it, archive the sample
# block, list the archive, queue a QC run of it, let a worker adjust it, and show its result.
set -euo pipefail
cd "$(dirname "$0")/.."
atqc=.venv/bin/atqc
$atqc db init
$atqc import examples/sample-block --skip-archived
$atqc blocks
run=$($atqc run sample-13000 | awk '{print $NF}')
$atqc worker --drain
$atqc status "$run"
