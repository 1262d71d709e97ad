#!/usr/bin/env python3
"""Medians of scripts/speed_rounds.sh's rounds: `python3 scripts/speed_table.py LOG`.

Prints a Markdown table of env steps/s (each round's figure, then the median), glide's
ratio to each anchor paired within each round, the update's effective rate against the
probe of its round (the mean of the probes before and after), and the anchors' CPU
contention (the largest share of the machine that other processes used)."""
import json
import statistics
import sys
from collections import defaultdict

runs = defaultdict(dict)  # what -> round -> json
cpu = ""
for line in open(sys.argv[1]):
    if line.startswith("CPU:"):
        cpu = line.strip()
    if not line.startswith("RESULT "):
        continue
    _, rnd, what, payload = line.split(" ", 3)
    runs[what][int(rnd)] = json.loads(payload)
rounds = sorted(runs["glide-cglide"])


def sps(what):
    return [runs[what][r]["sps"] for r in rounds]


def cell(xs, fmt="{:,.0f}"):
    return ", ".join(fmt.format(x) for x in xs) + ": " + fmt.format(statistics.median(xs))


def ratios(a, b):
    return [x / y for x, y in zip(sps(a), sps(b))]


print(cpu)
print(f"{len(rounds)} rounds; env steps/s, each round's figure, then the median\n")
print("| | glide | RLtools | SB3 | glide / RLtools | glide / SB3 |")
print("|---|---|---|---|---|---|")
for label, g, rl, sb in [
    ("C-GLIDE", "glide-cglide", "rltools_C", "sb3_C"),
    ("D-GLIDE, an actor per UAV", "glide-dglide", "rltools_D", "sb3_D"),
    ("D-GLIDE, shared actor", "glide-dglide-shared", "rltools_D", "sb3_D"),
]:
    print(f"| {label} | {cell(sps(g))} | {cell(sps(rl))} | {cell(sps(sb))} "
          f"| {cell(ratios(g, rl), '{:.2f}')} | {cell(ratios(g, sb), '{:.2f}')} |")
probe = [(runs["probe-before"][r]["probe_gflops"] + runs["probe-after"][r]["probe_gflops"]) / 2
         for r in rounds]
upd = [runs["glide-cglide"][r]["update_gflops"] for r in rounds]
print(f"\nprobe (GFLOP/s, before/after): "
      + ", ".join(f"{runs['probe-before'][r]['probe_gflops']:.0f}/{runs['probe-after'][r]['probe_gflops']:.0f}"
                  for r in rounds))
print("C-GLIDE update, effective GFLOP/s: " + cell(upd))
print("C-GLIDE update / probe: " + cell([u / p for u, p in zip(upd, probe)], "{:.2f}"))
print("update s, C: glide " + cell([runs["glide-cglide"][r]["update_s"] for r in rounds], "{:.3f}")
      + "; RLtools " + cell([runs["rltools_C"][r]["train_ms_per_iter"] / 1000 for r in rounds], "{:.3f}")
      + "; SB3 " + cell([runs["sb3_C"][r]["train_ms_per_iter"] / 1000 for r in rounds], "{:.3f}"))
foreign = [runs[w][r].get("foreign_frac", 0) for w in runs for r in runs[w] if w.startswith(("rltools", "sb3"))]
print(f"largest foreign CPU share during an anchor run: {max(foreign):.3f}")
