#!/usr/bin/env bash
# The main job end to end: start the database, migrate, archive the sample block, list the archive.
set -euo pipefail
cd "$(dirname "$0")/.."
atqc=.venv/bin/atqc
$atqc db start
$atqc import examples/sample-block --skip-archived
$atqc blocks
