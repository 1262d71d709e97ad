#!/usr/bin/env python3
"""Training metrics of runs at equal steps, from their metrics.csv: for each
step point, the mean of a column over the updates within +-0.5M environment
steps of it (updates without a finished episode left out). The 25M-step
tables of docs/training.md. Usage:
  scripts/curve_table.py --at 5e6,10e6,25e6 [--columns live_uavs,mines_triggered,entropy] RUN_DIR...
"""
import argparse
import csv
import math
import pathlib
import sys

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("--at", required=True, help="step points, comma-separated (5e6,10e6)")
parser.add_argument("--columns", default="live_uavs,mines_triggered,entropy")
parser.add_argument("--half-width", type=float, default=5e5, help="window half-width, steps")
parser.add_argument("runs", nargs="+", type=pathlib.Path)
args = parser.parse_args()
points = [float(p) for p in args.at.split(",")]
columns = args.columns.split(",")

table = {}
for run in args.runs:
    path = run / "metrics.csv"
    if not path.is_file():
        sys.exit(f"{path}: no such file")
    with open(path) as f:
        rows = list(csv.DictReader(f))
    # Files of earlier versions name some columns by their former names.
    former = {"mines_destroyed": "mines_triggered", "mines_found": "mines_discovered"}
    rows = [{former.get(k, k): v for k, v in r.items()} for r in rows]
    for c in columns:
        if rows and c not in rows[0]:
            sys.exit(f"{path}: no column {c} (columns: {', '.join(rows[0])})")
    for c in columns:
        cells = []
        for p in points:
            window = [float(r[c]) for r in rows
                      if abs(float(r["env_steps"]) - p) <= args.half_width
                      and r[c] and r["mean_return"] and math.isfinite(float(r[c]))]
            cells.append(f"{sum(window) / len(window):.2f}" if window else "-")
        table[(c, run.name)] = cells

print("| column, run | " + " | ".join(f"{p / 1e6:g}M" for p in points) + " |")
print("|---|" + "---|" * len(points))
for c in columns:
    for run in args.runs:
        print(f"| {c}, {run.name} | " + " | ".join(table[(c, run.name)]) + " |")
