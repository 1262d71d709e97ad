#!/usr/bin/env python3
"""The tables of docs/mission.md's teacher section, from scripts/teacher_runs.sh's
directory (every evaluation over 500 episodes on layouts 1,000,000..1,000,499,
disjoint from training; each cell `mean ±half-width` of its 95% interval).

1. The paper mission, perfect links: the baselines and each main run's seed.
2. The same over the failing link (30% drops, 2 steps of delay, both links).
3. The ablations: each row one change, seeds side by side.

Usage: scripts/teacher_table.py [runs/teacher]
"""
import json
import pathlib
import sys

runs = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "runs/teacher")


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


def seeds(prefix):
    for d in sorted(runs.glob(f"{prefix}-s*")):
        if d.is_dir() and d.name[len(prefix) + 2:].isdigit():
            yield d.name[len(prefix) + 2:], d


header = ["policy", "mission success", "mission time (s)", "time of successes (s)",
          "targets", "mines triggered", "UAVs home", "UAVs out of energy",
          "energy (kJ)", "return"]
for title, suffix, run_file in [("perfect links", "", "eval.json"),
                                ("30% drops, 2 steps of delay", "-drop0.3-delay2",
                                 "eval-drop0.3-delay2.json")]:
    rows = []
    for p in ["planner", "scripted", "random"]:
        f = runs / f"baseline-{p}{suffix}.json"
        if f.is_file():
            rows.append(row(p, json.load(open(f))))
    for seed, d in seeds("dglide-teacher"):
        f = d / run_file
        if f.is_file():
            rows.append(row(f"D-GLIDE + teacher s{seed}", json.load(open(f))))
    print(f"Paper mission, {title}:")
    print()
    print(table(header, rows))
    print()

rows = []
for f in sorted(pathlib.Path("configs/mission/teacher").glob("*.toml")):
    a = f.stem
    with open(f) as fh:
        what = fh.readline() and fh.readline().split("this row: ", 1)[-1].strip().rstrip(".")
    for seed, d in seeds(f"teacher-{a}"):
        e = d / "eval.json"
        if e.is_file():
            ev = json.load(open(e))
            m = ev["mission"]
            rows.append([a, what, seed, est(m["mission_success_rate"], 3),
                         est(m["mission_time_s"], 1), est(mines(ev), 2),
                         est(m["uavs_home"], 2), est(m["energy_used_j"], 1, 1e-3)])
print("Ablations, 1M steps each, perfect links:")
print()
print(table(["setting", "change", "seed", "mission success", "mission time (s)",
             "mines triggered", "UAVs home", "energy (kJ)"], rows))
