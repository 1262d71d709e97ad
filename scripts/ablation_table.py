#!/usr/bin/env python3
"""The ablation table of docs/training.md from runs/abl-<setting>-s<seed>/.

Per setting: the seeds that finished, the final training return (mean episode
return over the last 10 updates), and the evaluation metrics (500 episodes per
seed, layouts disjoint from training), each as the mean over seeds followed by
the seeds' own values. Usage: scripts/ablation_table.py [runs_dir]
"""
import csv
import json
import pathlib
import sys

runs = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "runs")
metrics = [("success_rate", "success", 2), ("targets_destroyed", "targets", 2),
           ("mines_triggered", "mines triggered", 2), ("live_uavs", "live UAVs", 2),
           ("task_time_s", "task time (s)", 1), ("return", "eval return", 1)]
settings = {}
for d in sorted(runs.glob("abl-*-s*")):
    if not (d / "eval.json").is_file():
        continue
    name, seed = d.name[4:].rsplit("-s", 1)
    with open(d / "metrics.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["mean_return"]]
    final = sum(float(r["mean_return"]) for r in rows[-10:]) / len(rows[-10:])
    ev = json.load(open(d / "eval.json"))
    # Evaluations written before the rename call them mines_destroyed.
    ev.setdefault("mines_triggered", ev.get("mines_destroyed"))
    settings.setdefault(name, []).append((int(seed), final, ev))


def cell(values, decimals):
    mean = sum(values) / len(values)
    each = ", ".join(f"{v:.{decimals}f}" for v in values)
    return f"{mean:.{decimals}f} ({each})"


print("| setting | seeds | final training return | " + " | ".join(m[1] for m in metrics) + " |")
print("|---" * (3 + len(metrics)) + "|")
for name, seeds in settings.items():
    seeds.sort()
    cols = [name, ", ".join(str(s[0]) for s in seeds), cell([s[1] for s in seeds], 1)]
    cols += [cell([s[2][key]["mean"] for s in seeds], dec) for key, _, dec in metrics]
    print("| " + " | ".join(cols) + " |")
