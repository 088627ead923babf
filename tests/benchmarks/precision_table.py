#!/usr/bin/env python3
"""Float/double table of two Google Benchmark JSON files (the same benchmarks, one run of
formations_benchmarks_float and one of formations_benchmarks):

    precision_table.py float.json double.json

Prints a Markdown table: per benchmark, the median CPU time with each adapter and the ratio
float / double, then the same for the counters that say where the time goes (ns per vehicle
of the bare world and of the formation world, per check, per plan) and, as one value when both
agree, the counts that must not depend on the precision (plans, conflicts, swaps).
Aggregates (--benchmark_repetitions) are used when present: their medians."""
import json
import sys


TIMES = ["bare_per_vehicle", "formation_per_vehicle", "per_check", "per_plan"]
COUNTS = ["plans", "conflicts", "swaps", "samples_per_check"]


def medians(path):
    with open(path) as f:
        runs = json.load(f)["benchmarks"]
    out, plain = {}, {}
    for r in runs:
        name = r.get("run_name", r["name"])
        if r.get("run_type") == "aggregate":
            if r.get("aggregate_name") == "median":
                out[name] = r
        else:
            plain.setdefault(name, r)
    for name, v in plain.items():
        out.setdefault(name, v)
    return out


def seconds(v):
    return f"{v * 1e9:.0f} ns" if v < 1e-4 else f"{v * 1e3:.3g} ms"


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: precision_table.py float.json double.json")
    f, d = medians(sys.argv[1]), medians(sys.argv[2])
    print("| benchmark | float (Formations::bullet) | double (Formations::bullet_double) | float / double |")
    print("| --- | ---: | ---: | ---: |")
    for name in d:
        if name not in f:
            continue
        rf, rd = f[name], d[name]
        assert rf["time_unit"] == rd["time_unit"], name
        print(f"| `{name}` CPU | {rf['cpu_time']:.4g} {rf['time_unit']} | {rd['cpu_time']:.4g} {rd['time_unit']} "
              f"| {rf['cpu_time'] / rd['cpu_time']:.2f} |")
        for c in TIMES:
            if c in rf and c in rd and rd[c] > 0 and rf[c] < float("inf"):
                print(f"| `{name}` {c} | {seconds(rf[c])} | {seconds(rd[c])} | {rf[c] / rd[c]:.2f} |")
        same = [f"{c} {rd[c]:g}" for c in COUNTS if c in rf and c in rd and rf[c] == rd[c] and rd[c] > 0]
        differ = [f"{c} {rf[c]:g} vs {rd[c]:g}" for c in COUNTS if c in rf and c in rd and rf[c] != rd[c]]
        if same or differ:
            print(f"| `{name}` counts | {'; '.join(differ) or 'same'} | {', '.join(same)} | |")


if __name__ == "__main__":
    main()
