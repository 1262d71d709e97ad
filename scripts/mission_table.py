#!/usr/bin/env python3
"""The tables of docs/mission.md from scripts/mission_runs.sh's directory.

1. Every policy on the paper mission over 500 episodes (layouts 1,000,000..
   1,000,499, disjoint from training), over perfect links: each metric as
   `mean ±half-width` of its 95% interval, one row per seed and the baselines.
2. The D-GLIDE policies trained over perfect and over lossy links, each
   evaluated with report and broadcast drop rates 0, 10%, 30% and delays 0, 2.

Usage: scripts/mission_table.py [runs/mission]
"""
import json
import pathlib
import sys

runs = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "runs/mission")


def est(e, decimals, scale=1.0):
    lo, hi = e["ci95"]
    m = e["mean"] * scale
    half = max(m - lo * scale, hi * scale - m)
    return f"{m:.{decimals}f} ±{half:.{decimals}f}"


def mines(ev):
    # Evaluations written before the rename call them mines_destroyed.
    return ev.get("mines_triggered", ev.get("mines_destroyed"))


def row(name, ev):
    m = ev["mission"]
    return [name, est(m["mission_success_rate"], 3), est(m["mission_time_s"], 1),
            est(m["mission_success_time_s"], 1), est(ev["targets_destroyed"], 2),
            est(mines(ev), 2), est(m["uavs_home"], 2),
            est(m["uavs_depleted"], 2), est(m["energy_used_j"], 1, 1e-3),
            est(ev["return"], 1)]


def table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


header = ["policy", "mission success", "mission time (s)", "time of successes (s)",
          "targets", "mines triggered", "UAVs home", "UAVs out of energy",
          "energy (kJ)", "return"]
rows = []
for p in ["planner", "scripted", "random"]:
    f = runs / f"baseline-{p}.json"
    if f.is_file():
        rows.append(row(p, json.load(open(f))))
names = {"dglide": "D-GLIDE, exploration std 1", "dglide-quiet": "D-GLIDE",
         "cglide-quiet": "C-GLIDE", "dglide-lossy-quiet": "D-GLIDE, trained lossy"}
for a, label in names.items():
    for d in sorted(runs.glob(f"mission-{a}-s*")):
        if not d.name[len(f"mission-{a}-s"):].isdigit():
            continue
        f = d / "eval-drop0-delay0.json" if "lossy" in a else d / "eval.json"
        if f.is_file():
            rows.append(row(f"{label} s{d.name.rsplit('-s', 1)[1]}", json.load(open(f))))
print(table(header, rows))
print()

grid = [("0", "0"), ("0", "2"), ("0.1", "0"), ("0.1", "2"), ("0.3", "0"), ("0.3", "2")]
header = ["trained on", "seed"] + [f"drop {float(d):.0%}, delay {t}" for d, t in grid]
rows = []
for a, label in [("dglide-quiet", "perfect links"), ("dglide-lossy-quiet", "30% drops, delay 2")]:
    for d in sorted(runs.glob(f"mission-{a}-s*")):
        if not d.name[len(f"mission-{a}-s"):].isdigit():
            continue
        cells = []
        for drop, delay in grid:
            f = d / f"eval-drop{drop}-delay{delay}.json"
            if not f.is_file():
                cells.append("")
                continue
            ev = json.load(open(f))
            m = ev["mission"]
            cells.append(f"{est(m['mission_success_rate'], 3)}; "
                         f"{est(m['mission_time_s'], 1)} s; {est(mines(ev), 2)} mines")
        rows.append([label, d.name.rsplit("-s", 1)[1]] + cells)
print("Each cell: mission success; mission time; mines triggered.")
print()
print(table(header, rows))
