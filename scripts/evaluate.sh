#!/bin/sh
# Regenerates the randomised evaluation set of issue 4 and scores the diagnosis on it.
#
#   scripts/evaluate.sh                  # dev set, 200 cases
#   scripts/evaluate.sh --count 100      # any option of examples/evaluate/main.rs
#   scripts/evaluate.sh --set heldout --count 400   # the held-out part: never tune on it
#
# The cases are drawn from fixed seeds (dev from 1000, held-out from 9 000 000), so the table
# is reproducible. Add `--write DIR` to keep every case as CSV with its ground-truth impacts.
set -eu
cd "$(dirname "$0")/.."
case " $* " in
*" --count "*) exec cargo run --release --quiet --example evaluate -- "$@" ;;
*) exec cargo run --release --quiet --example evaluate -- --count 200 "$@" ;;
esac
