#!/usr/bin/env python3
"""Writes the fuzz seeds in fuzz/seeds/ from small slices of testdata/ (run from anywhere).

ingest_csv: one selector byte (see fuzz_targets/ingest_csv.rs) + the first 60 lines of a CSV.
pipeline:   4 setting bytes + 8192 samples (i16 acceleration in 1/100, i16 angle step in
            1/1000 degree), taken from the recordings with a step so that the shaft moves a
            good part of a stroke.
"""
import csv
import pathlib
import struct

root = pathlib.Path(__file__).resolve().parent
data = root.parent / "testdata"
out = root / "seeds"

# Selector bits: 0-1 time base (0 name time_s, 1 index 0, 2 sample rate, 3 missing),
# 2-3 columns (0 by name, 1 indices 1/2, 2 indices 0/1, 3 bad).
ingest = {
    "outer_race_paper.csv": [0, 1 | 4],
    "inner_race_oscillating.csv": [0],
    "outer_race_oneway_encoder.csv": [1 | 4, 16],
    "inner_race_pot_volts.csv": [2 | 8, 3],
    "outer_race_short_stroke.csv": [2 | 4, 12],
}
(out / "ingest_csv").mkdir(parents=True, exist_ok=True)
for name, selectors in ingest.items():
    head = "".join(open(data / name).readlines()[:60]).encode()
    for sel in selectors:
        (out / "ingest_csv" / f"{name[:-4]}-{sel}").write_bytes(bytes([sel]) + head)

# Settings bytes: sample rate index, band (0 auto, 1 default, else fixed from the bits),
# upper band edge, bin width/statistic/amplitude.
pipeline = {
    "outer_race_short_stroke.csv": (bytes([2, 1, 0, 1]), 2, "shaft_angle_deg"),
    "ball_oscillating.csv": (bytes([2, 0, 0, 1 | 8]), 4, "shaft_angle_deg"),
    "outer_race_oneway_encoder.csv": (bytes([2, 2 | (12 << 2), 160, 1 | 4]), 2, "encoder_deg"),
    "healthy_oscillating.csv": (bytes([1, 1, 0, 2 | 16]), 8, "shaft_angle_deg"),
}
(out / "pipeline").mkdir(parents=True, exist_ok=True)
for name, (head, step, angle_col) in pipeline.items():
    rows = list(csv.DictReader(open(data / name)))[::step][:8192]
    body = bytearray(head)
    prev = float(rows[0][angle_col])
    for r in rows:
        a = max(-32768, min(32767, round(float(r["accel_y_m_s2"]) * 100)))
        g = float(r[angle_col])
        d = g - prev
        d = (d + 180.0) % 360.0 - 180.0  # the encoder wraps
        prev = g
        body += struct.pack("<hh", a, max(-32768, min(32767, round(d * 1000))))
    (out / "pipeline" / name[:-4]).write_bytes(bytes(body))

# stream_ingest: selector, rows per chunk - 1, bytes per read (0 whole) + the first 60 lines.
stream_ingest = {
    "outer_race_paper.csv": [(0, 6, 7), (1 | 4, 0, 0)],
    "inner_race_pot_volts.csv": [(2 | 8, 15, 64)],
    "outer_race_oneway_encoder.csv": [(1 | 4 | 16, 255, 1)],
}
(out / "stream_ingest").mkdir(parents=True, exist_ok=True)
for name, heads in stream_ingest.items():
    head = "".join(open(data / name).readlines()[:60]).encode()
    for h in heads:
        tag = "-".join(map(str, h))
        (out / "stream_ingest" / f"{name[:-4]}-{tag}").write_bytes(bytes(h) + head)

# stream_pipeline: the pipeline seeds' settings + chunk (x16), selection (x32), push seed, and
# their first 2048 samples, so that a seed crosses a few chunks and the prefix.
(out / "stream_pipeline").mkdir(parents=True, exist_ok=True)
for (name, extra) in zip(pipeline, [(7, 15, 3), (3, 40, 9), (0, 3, 1), (20, 63, 200)]):
    seed = (out / "pipeline" / name[:-4]).read_bytes()
    (out / "stream_pipeline" / name[:-4]).write_bytes(seed[:4] + bytes(extra) + seed[4:4 + 4 * 2048])
