#!/usr/bin/env bash
# End-to-end throughput of `angle-diag diagnose` (CSV to verdict) and its peak memory.
#
# Usage: scripts/throughput.sh [SIZE_MB ...]   (default: 100 1000 3000)
#        RUNS=3 scripts/throughput.sh 100
#        BIN=/path/to/angle-diag scripts/throughput.sh 100   (another build, e.g. to compare)
#
# One cycle of the paper's profile (1 RPM, 144° strokes, 5 s dwells; 58 s) is synthesised at
# 50 kHz without a time column; the cycle ends where it starts, so its rows are repeated into
# a CSV of the asked size (hours of recording). Each size is diagnosed RUNS times with the
# default settings (automatic band on the selection prefix); the median wall time gives MB/s
# and samples/s, and /usr/bin/time -v the peak RSS ("Maximum resident set size"). The files
# live in a temporary directory that is deleted at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS=${RUNS:-3}
SIZES=("$@")
[ ${#SIZES[@]} -eq 0 ] && SIZES=(100 1000 3000)

if [ -z "${BIN:-}" ]; then
    cargo build --release --quiet
    BIN=./target/release/angle-diag
fi
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

"$BIN" synth --fault outer_race --profile paper --duration 58 --sample-rate 50000 \
    --resonance 4000 --snr 6 --seed 21 --no-time --out "$TMP/cycle.csv" >/dev/null 2>&1
tail -n +2 "$TMP/cycle.csv" > "$TMP/body.csv"
head -n 1 "$TMP/cycle.csv" > "$TMP/header.csv"
body_bytes=$(stat -c %s "$TMP/body.csv")

printf "%8s %10s %12s %10s %12s %12s\n" "size MB" "samples" "median s" "MB/s" "Msamples/s" "peak RSS MB"
for mb in "${SIZES[@]}"; do
    f="$TMP/rec_${mb}.csv"
    cp "$TMP/header.csv" "$f"
    target=$((mb * 1000000))
    while [ "$(stat -c %s "$f")" -lt "$target" ]; do cat "$TMP/body.csv" >> "$f"; done
    bytes=$(stat -c %s "$f")
    rows=$(( $(wc -l < "$f") - 1 ))
    times=(); rss=()
    for _ in $(seq "$RUNS"); do
        /usr/bin/time -v "$BIN" diagnose "$f" --bearing paper --sample-rate 50000 \
            --accel-col accel_y_m_s2 --angle-col shaft_angle_deg \
            >"$TMP/out.txt" 2>"$TMP/time.txt"
        times+=("$(grep "Elapsed (wall clock)" "$TMP/time.txt" | awk '{print $NF}' \
            | awk -F: '{ if (NF == 3) print $1*3600 + $2*60 + $3; else print $1*60 + $2 }')")
        rss+=("$(grep "Maximum resident set size" "$TMP/time.txt" | awk '{print $NF}')")
    done
    med=$(printf "%s\n" "${times[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
    rssmax=$(printf "%s\n" "${rss[@]}" | sort -g | tail -1)
    verdict=$(grep "^verdict:" "$TMP/out.txt" || true)
    awk -v mb="$((bytes / 1000000))" -v n="$rows" -v t="$med" -v r="$rssmax" -v b="$bytes" \
        'BEGIN { printf "%8d %10d %12.2f %10.0f %12.2f %12.0f\n", mb, n, t, b / 1e6 / t, n / 1e6 / t, r / 1024 }'
    echo "         ($verdict; runs: ${times[*]} s)"
    rm -f "$f"
done
