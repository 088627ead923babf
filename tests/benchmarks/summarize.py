#!/usr/bin/env python3
"""Tables (Markdown) from the JSON of formations_benchmarks.

    python3 tests/benchmarks/summarize.py bench.json [bench_float.json]

The optional second file is a run of formations_benchmarks_float (single-precision Bullet): its
BM_WorldStepLarge rows join the large-world table beside the first file's.

Takes each benchmark's median when the run had repetitions (else its only run) and prints CPU
time per item, the large-world table (BM_WorldStepLarge: ms and Hz per mode), the world-step ratios formation/bare (and teams/bare_teams) at each N, the interleaved
ratios (BM_WorldStepInterleaved: against the bare world and against one with the action's
leaves), and the machine the numbers came from. CPU time is this thread's, so it depends less on the machine's
load than wall time does (both are in the JSON).
"""
import json
import re
import sys


def load(path):
    with open(path) as f:
        data = json.load(f)
    runs, medians = {}, {}
    for b in data["benchmarks"]:
        if b.get("error_occurred"):
            runs.setdefault(b["run_name"], None)
            continue
        if b.get("run_type") == "aggregate":
            if b.get("aggregate_name") == "median":
                medians[b["run_name"]] = b
        else:
            runs.setdefault(b["run_name"], b)
    runs.update(medians)
    return data["context"], runs


def ns(seconds):
    return f"{seconds * 1e9:.0f}" if seconds is not None else "–"


def per_item(b, key):
    return b.get(key) if b else None


def ms(b):
    return b["cpu_time"] * {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b["time_unit"]]


def large_table(tables):
    """BM_WorldStepLarge/<mode>/N: CPU ms and Hz of a whole world step per mode, bare beside."""
    rows = []
    for precision, runs in tables:
        sizes = sorted({int(m.group(1)) for n in runs for m in [re.match(r"BM_WorldStepLarge/\w+/(\d+)$", n)] if m})
        for n in sizes:
            cells = [f"{n:,}".replace(",", " "), precision]
            b = runs.get(f"BM_WorldStepLarge/bare/{n}")
            for mode in ("bare", "all", "all_dw", "near"):
                r = runs.get(f"BM_WorldStepLarge/{mode}/{n}")
                cells += [f"{ms(r):.3g}", f"{r['Hz']:.1f}"] if r else ["–", "–"]
            a, near = runs.get(f"BM_WorldStepLarge/all/{n}"), runs.get(f"BM_WorldStepLarge/near/{n}")
            cells.append(f"{ms(b) / ms(a):.2f}" if a and b else "–")
            cells.append(f"{ms(b) / ms(near):.1f}" if near and b else "–")
            cells.append(f"{near['in_world']:.0f}" if near else "–")
            rows.append(cells)
    if not rows:
        return
    print("| N vehicles | Bullet | bare ms | bare Hz | all ms | all Hz | all, DynamicsWorld ms | all, DynamicsWorld Hz "
          "| near ms | near Hz | bare / all | bare / near | near: vehicles in the world |")
    print("| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for cells in rows:
        print("| " + " | ".join(cells) + " |")
    print()


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    context, runs = load(sys.argv[1])
    tables = [("double" if len(sys.argv) == 3 else "default", runs)]
    if len(sys.argv) == 3:
        tables.append(("float", load(sys.argv[2])[1]))
    print(f"Machine: {context.get('num_cpus')} CPUs at {context.get('mhz_per_cpu')} MHz, "
          f"load average {', '.join(f'{x:.1f}' for x in context.get('load_avg', []))} when the run started; "
          f"{context.get('date')}; Google Benchmark library built as {context.get('library_build_type')}.")
    print()

    def get(name):
        return runs.get(name)

    print("| follower updates (Team::step) | followers | CPU ns per follower | M updates/s | allocations per step |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for name, b in runs.items():
        m = re.match(r"BM_Follower(\w+)/(\d+)$", name)
        if m and b and "per_follower" in b:
            t = b["per_follower"]
            print(f"| {m.group(1).lower()} | {m.group(2)} | {ns(t)} | {1e-6 / t:.2f} | {b['allocs_per_step']:.2g} |")
    for name, b in runs.items():
        m = re.match(r"BM_Kernel_(\w+)(?:/(\d+))?$", name)
        if m and b:
            t = per_item(b, "per_follower") or 1.0 / b["items_per_second"]
            print(f"| kernel {m.group(1)} | {m.group(2) or ''} | {ns(t)} | {1e-6 / t:.2f} | |")
    print()

    large_table(tables)

    print("| world step, N vehicles | bare ns/vehicle | formation ns/vehicle | ratio | formation Hz "
          "| bare_teams | teams | ratio | teams Hz | interleaved ratio |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    sizes = sorted({int(m.group(1)) for n in runs for m in [re.match(r"BM_WorldStep/\w+/(\d+)$", n)] if m})
    for n in sizes:
        row = [str(n)]
        for bare, form in (("bare", "formation"), ("bare_teams", "teams")):
            b, f = get(f"BM_WorldStep/{bare}/{n}"), get(f"BM_WorldStep/{form}/{n}")
            tb, tf = per_item(b, "per_vehicle"), per_item(f, "per_vehicle")
            row += [ns(tb), ns(tf), f"{tf / tb:.2f}" if tb and tf else "–", f"{f['Hz']:.1f}" if f else "–"]
        i = get(f"BM_WorldStepInterleaved/{n}")
        row.append(f"{i['ratio']:.2f}" if i else "–")
        print("| " + " | ".join(row) + " |")
    print()

    interleaved = sorted((int(m.group(1)), b) for name, b in runs.items()
                         for m in [re.match(r"BM_WorldStepInterleaved/(\d+)$", name)] if m and b)
    if interleaved:
        def ratio(b, key):
            return f"{b[key]:.2f}" if key in b else "–"
        print("| interleaved world step, N | bare ns/vehicle | bare, action's leaves, ns/vehicle | formation ns/vehicle "
              "| formation, DynamicsWorld, ns/vehicle | formation / bare | formation / bare with the action's leaves "
              "| DynamicsWorld formation / bare | DynamicsWorld formation / bare with the action's leaves | formation Hz |")
        print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
        for n, b in interleaved:
            print(f"| {n} | {ns(b['bare_per_vehicle'])} | {ns(b.get('bare_fat_leaves_per_vehicle'))} "
                  f"| {ns(b['formation_per_vehicle'])} | {ns(b.get('formation_dw_per_vehicle'))} | {ratio(b, 'ratio')} "
                  f"| {ratio(b, 'ratio_fat_leaves')} | {ratio(b, 'ratio_dw')} | {ratio(b, 'ratio_dw_fat_leaves')} "
                  f"| {b['formation_Hz']:.0f} |")
        print()

    threaded = [(m, b) for name, b in runs.items()
                for m in [re.match(r"BM_FollowerStaticThreads/n:(\d+)/threads:(\d+)/real_time$", name)] if m and b]
    if threaded:
        print("| static followers, wall clock | followers | threads | wall ns per follower | M updates/s | speed-up over 1 thread |")
        print("| --- | ---: | ---: | ---: | ---: | ---: |")
        for m, b in threaded:
            one = get(f"BM_FollowerStaticThreads/n:{m.group(1)}/threads:1/real_time")
            t = b["per_follower"]
            up = f"{one['per_follower'] / t:.2f}" if one else "–"
            print(f"| static | {m.group(1)} | {m.group(2)} | {ns(t)} | {1e-6 / t:.2f} | {up} |")
        print()
    for name, b in runs.items():
        m = re.match(r"BM_(FollowerStatic|WorldStep)ThreadsInterleaved/(\d+)$", name)
        if m and b:
            if m.group(1) == "FollowerStatic":
                print(f"| static followers, 1 vs 2 threads interleaved | {m.group(2)} | wall ns per follower "
                      f"{ns(b['wall_per_follower_1'])} vs {ns(b['wall_per_follower_2'])} | speed-up {b['speedup']:.2f} |")
            else:
                print(f"| world step, 1 vs 2 threads interleaved | {m.group(2)} | wall Hz "
                      f"{b['wall_Hz_1']:.1f} vs {b['wall_Hz_2']:.1f} | speed-up {b['speedup']:.2f} |")
    print()
    wall = [n for n in sizes if get(f"BM_WorldStep/formation_threads2/{n}/real_time")]
    if wall:
        print("| world step, wall clock, N | bare ms | formation ms (1 thread) | formation ms (2 threads) | ratio 1 thread | ratio 2 threads | Hz 2 threads |")
        print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
        for n in wall:
            b, f1, f2 = get(f"BM_WorldStep/bare/{n}"), get(f"BM_WorldStep/formation/{n}"), get(f"BM_WorldStep/formation_threads2/{n}/real_time")
            def ms(x):
                return x["real_time"] * {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[x["time_unit"]] if x else None
            tb, t1, t2 = ms(b), ms(f1), ms(f2)
            cell = lambda v: f"{v:.3g}" if v is not None else "–"
            print(f"| {n} | {cell(tb)} | {cell(t1)} | {cell(t2)} | {cell(t1 / tb if tb and t1 else None)} | "
                  f"{cell(t2 / tb if tb and t2 else None)} | {cell(1e3 / t2 if t2 else None)} |")
        print()

    print("| world step with dbvt prediction 0.5, N | bare_predict ns/vehicle | formation_predict ns/vehicle | ratio | formation Hz |")
    print("| ---: | ---: | ---: | ---: | ---: |")
    for n in sizes:
        b, f = get(f"BM_WorldStep/bare_predict/{n}"), get(f"BM_WorldStep/formation_predict/{n}")
        if b or f:
            tb, tf = per_item(b, "per_vehicle"), per_item(f, "per_vehicle")
            print(f"| {n} | {ns(tb)} | {ns(tf)} | {f'{tf / tb:.2f}' if tb and tf else '–'} | {f['Hz']:.1f} |" if f else f"| {n} | {ns(tb)} | – | – | – |")
    print()

    variants = []
    for name in runs:
        m = re.match(r"BM_Broadphase/(\w+)/(\d+)$", name)
        if m and m.group(1) not in variants:
            variants.append(m.group(1))
    if variants:
        bsizes = sorted({int(m.group(1)) for n in runs for m in [re.match(r"BM_Broadphase/\w+/(\d+)$", n)] if m})
        print("| bare world, straight grid: broadphase | " + " | ".join(f"N = {n}: ns/vehicle (pairs)" for n in bsizes) + " |")
        print("| --- |" + " ---: |" * len(bsizes))
        for v in variants:
            cells = []
            for n in bsizes:
                b = get(f"BM_Broadphase/{v}/{n}")
                cells.append(f"{ns(b['per_vehicle'])} ({b['pairs']:.0f})" if b else "–")
            print(f"| {v} | " + " | ".join(cells) + " |")
        print()

    print("| other | value |")
    print("| --- | ---: |")
    for s in (60, 3600):
        b = get(f"BM_LeaderHistory/{s}")
        if b:
            print(f"| leader history after {s} s simulated | {b['history_bytes']:.0f} bytes, {b['history_segments']:.0f} segments |")
    for name, b in runs.items():
        if name.startswith("BM_ScenarioParse") and b:
            print(f"| parseScenario {name.split('/', 1)[1]} ({b['followers']:.0f} followers) | "
                  f"{b['cpu_time']:.4g} {b['time_unit']}, {b['bytes_per_second'] / 1e6:.1f} MB/s |")
    for name, b in runs.items():
        if name.startswith("BM_Telemetry") and b:
            print(f"| {name} | {b['items_per_second'] / 1e6:.2f} M rows/s ({ns(b['per_row'])} ns/row) |")
    for name, b in runs.items():
        if name.startswith("BM_AcquirePlan") and b and "plans" in b:
            check = (f", {b['per_check'] * 1e3:.3g} ms per check, {b['checks_per_plan']:.1f} checks per plan"
                     if b.get("per_check") else "")
            print(f"| {name} | {b['per_plan'] * 1e3:.3g} ms per committed plan ({b['plans']:.0f} plans in {b['steps']:.0f} steps, "
                  f"worst step {b['worst_step_ms']:.0f} ms wall{check}) |")

if __name__ == "__main__":
    main()
