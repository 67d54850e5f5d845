#!/usr/bin/env python3
"""Markdown table of `nae-sim --bench` output (one JSON object per line).

    build/src/tools/nae-sim --bench ... > runs.json
    scripts/bench-table.py runs.json [more.json ...] [--misses] [--controller NAME]

One row per (size, controller): runs, frames to converge (median / worst), the gap as a
fraction of the sweep's range and of (sweep best - sweep median), runs within both gap
bounds of issue 15 (2 % and 10 %), the same against the re-scored best (fields *_rescored,
nae-sim --bench-rescore-seeds), runs inside the [0.6, 1.6] brightness band after frame 10,
the extreme mean ratios, runs that moved after converging and stale frames.  --misses also
lists the runs outside a bound and sorts the gap misses by what the sweep says of its best
point (miss_reason below), one more row per (size, controller).  The figures in
docs/benchmarks.md's issue-15 tables come from this script.
"""
import json
import statistics
import sys

GAP_RANGE, GAP_MEDIAN = 0.02, 0.10
BAND = (0.6, 1.6)
# A sweep best whose frame mean is above the metric's tau_high (NoiseParams::tau_high in
# src/metric/noise_estimator.hpp) is a mostly clipped frame.
WHITE_MEAN = 235
# nae-sim's best_neighbour_drop at or above 1: a grid neighbour of the best scores no better
# than the sweep's median (a spike, or a cliff next to the best).
CLIFF_DROP = 1.0
REASONS = ("white best", "best at a cliff", "within when re-scored", "other")


def miss_reason(run):
    """Why a run outside the gap bounds may be: the first that applies of REASONS."""
    if run.get("best_mean", 0.0) > WHITE_MEAN:
        return REASONS[0]
    if run.get("best_neighbour_drop", 0.0) >= CLIFF_DROP:
        return REASONS[1]
    if "gap_rescored" in run and within(run, "_rescored"):
        return REASONS[2]
    return REASONS[3]


def within(run, suffix=""):
    return run["gap" + suffix] <= GAP_RANGE and run["gap_vs_median" + suffix] <= GAP_MEDIAN


def in_band(run):
    return run["mean_ratio_min"] >= BAND[0] and run["mean_ratio_max"] <= BAND[1]


def pct(v):
    return f"{100.0 * v:.2f} %"


def median(v):
    m = statistics.median(v)
    return f"{m:g}"


def load(paths):
    runs = []
    for path in paths:
        pending = []
        with open(path) as f:
            for line in f:
                line = line.strip()
                if not line.startswith("{"):
                    continue
                d = json.loads(line)
                if d.get("bench"):
                    # The summary line carries the frame size of the runs before it.
                    for r in pending:
                        if r["controller"] == d["controller"]:
                            r["size"] = f'{d["width"]}x{d["height"]}'
                elif "frames_to_converge" in d:
                    pending.append(d)
        runs.extend(r for r in pending if "size" in r)
    return runs


def row(size, controller, rs):
    frames = [r["frames_to_converge"] for r in rs if r["converged"]]
    rescored = all("gap_rescored" in r for r in rs)
    cells = [
        size,
        controller,
        str(len(rs)),
        f"{median(frames)} / {max(frames)}" if frames else "-",
        f'{pct(statistics.median(r["gap"] for r in rs))} / {pct(max(r["gap"] for r in rs))}',
        f'{pct(statistics.median(r["gap_vs_median"] for r in rs))} / {pct(max(r["gap_vs_median"] for r in rs))}',
        f"**{sum(within(r) for r in rs)}**",
        f'**{sum(within(r, "_rescored") for r in rs)}**' if rescored else "-",
        f'{pct(max(r["gap_rescored"] for r in rs))} / {pct(max(r["gap_vs_median_rescored"] for r in rs))}'
        if rescored else "-",
        f"**{sum(in_band(r) for r in rs)}**",
        f'{min(r["mean_ratio_min"] for r in rs):.2f}..{max(r["mean_ratio_max"] for r in rs):.2f}',
        str(sum(1 for r in rs if r["restarts"] or r["commands_after_converged"])),
        str(sum(r["stale_frames_used"] for r in rs)),
    ]
    return "| " + " | ".join(cells) + " |"


def scene_name(path):
    parts = [p for p in path.split("/") if p]
    # Plasma wallpapers are <name>/contents/images/<size>.<ext>.
    return parts[-4] if len(parts) >= 4 and parts[-3] == "contents" else parts[-1]


def main(argv):
    only = None
    if "--controller" in argv:
        i = argv.index("--controller")
        only = argv[i + 1] if i + 1 < len(argv) else ""
        argv = argv[:i] + argv[i + 2:]
    paths = [a for a in argv if not a.startswith("--")]
    if not paths:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    runs = [r for r in load(paths) if only is None or r["controller"] == only]
    if not runs:
        print("bench-table: no runs with a summary line in the input", file=sys.stderr)
        return 1
    print("| size | controller | runs | frames median / worst | gap/range median / worst "
          "| gap/(best-median) median / worst | within both gaps | within both gaps, re-scored "
          "| re-scored gaps worst | within [0.6, 1.6] after frame 10 | mean ratio min..max "
          "| moved after converging | stale |")
    print("|" + "---|" * 13)
    keys = sorted({(r["size"], r["controller"]) for r in runs}, key=lambda k: (int(k[0].split("x")[0]), k[1]))
    for size, controller in keys:
        print(row(size, controller, [r for r in runs if (r["size"], r["controller"]) == (size, controller)]))
    if "--misses" in argv:
        print()
        print("| size | controller | gap misses | " + " | ".join(REASONS) + " |")
        print("|" + "---|" * (3 + len(REASONS)))
        for size, controller in keys:
            misses = [miss_reason(r) for r in runs
                      if (r["size"], r["controller"]) == (size, controller) and not within(r)]
            print(f"| {size} | {controller} | {len(misses)} | "
                  + " | ".join(str(misses.count(reason)) for reason in REASONS) + " |")
        print()
        for r in runs:
            rescored = "gap_rescored" in r
            bad = [name for name, ok in (("gaps", within(r)), ("re-scored gaps", not rescored or within(r, "_rescored")),
                                        ("band", in_band(r))) if not ok]
            if bad:
                print(f'- {r["size"]} {r["controller"]} {scene_name(r["scene"])} from {r["start_exposure_us"]:.0f} us / '
                      f'{r["start_gain_db"]:.1f} dB: held {r["exposure_us"]:.0f} us / {r["gain_db"]:.1f} dB, '
                      f'gaps {pct(r["gap"])} / {pct(r["gap_vs_median"])}'
                      + (f', re-scored {pct(r["gap_rescored"])} / {pct(r["gap_vs_median_rescored"])}' if rescored else "")
                      + f', mean ratio {r["mean_ratio_min"]:.2f}..{r["mean_ratio_max"]:.2f}; outside: {", ".join(bad)}'
                      + ("" if within(r) else f" ({miss_reason(r)})"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
