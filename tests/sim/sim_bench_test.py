#!/usr/bin/env python3
"""nae-sim --bench (issue 15's bench) and scripts/bench-table.py on one small case.

usage: sim_bench_test.py NAE_SIM BENCH_TABLE BENCHMARKS_MD

Checks the per-run and summary fields, that the re-scored yardstick is there when asked
for and absent with --bench-rescore-seeds 0, that its counts agree with the per-run gaps,
that the table script counts the same runs the bench printed (its miss reasons included),
and that the defaults docs/benchmarks.md quotes for the re-scoring are the bench's.
"""
import importlib.util
import json
import math
import os
import re
import subprocess
import sys

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what)


def bench(nae_sim, *extra):
    args = [nae_sim, "--bench", "2", "--bench-starts", "1", "--bench-issue-starts", "--width", "64",
            "--height", "48", "--frames", "60", "--bench-controllers", "ladder,mean", *extra]
    out = subprocess.run(args, capture_output=True, text=True, timeout=240)
    check(out.returncode == 0, f"nae-sim exit {out.returncode}: {out.stderr.strip()}")
    lines = [json.loads(l) for l in out.stdout.splitlines() if l.startswith("{")]
    return out.stdout, [d for d in lines if not d.get("bench")], [d for d in lines if d.get("bench")]


def finite_numbers(d):
    return all(math.isfinite(v) for v in d.values() if isinstance(v, (int, float)) and not isinstance(v, bool))


def main():
    nae_sim, table, benchmarks_md = sys.argv[1], sys.argv[2], sys.argv[3]
    text, runs, summaries = bench(nae_sim, "--bench-rescore-seeds", "4")
    # 2 procedural scenes x (4 issue starts + 1 random) x 2 controllers.
    check(len(runs) == 20, f"20 runs expected, got {len(runs)}")
    check([s["controller"] for s in summaries] == ["ladder", "mean"], "one summary per controller")
    for r in runs:
        check(finite_numbers(r), f"non-finite number in {r}")
        for key in ("gap_rescored", "gap_vs_median_rescored", "best_score_rescored", "score_rescored", "best_mean",
                    "best_neighbour_drop"):
            check(key in r, f"{key} missing from a run")
        # The held setting is scored again on the re-scoring seeds, not copied from the
        # sweep's 3 seeds.
        check(r.get("score_rescored") != r["score"], "held score re-scored on the same seeds")
        check(0.0 <= r.get("best_mean", -1) <= 255.0, f'best_mean {r.get("best_mean")} outside 0..255')
        check(r.get("best_neighbour_drop", -1) >= 0.0, f'best_neighbour_drop {r.get("best_neighbour_drop")} < 0')
    for s in summaries:
        rs = [r for r in runs if r["controller"] == s["controller"]]
        within = sum(1 for r in rs if r["gap_rescored"] <= 0.02 and r["gap_vs_median_rescored"] <= 0.10)
        check(s.get("within_both_gaps_rescored") == within,
              f'{s["controller"]}: within_both_gaps_rescored {s.get("within_both_gaps_rescored")} != {within}')
        check(s["rescore_seeds"] == 4, "rescore_seeds echoed")
        check(finite_numbers(s), f"non-finite number in {s}")

    # Defaults, as docs/benchmarks.md ("Issue-15 bench, session 8") quotes them.
    with open(benchmarks_md) as f:
        doc = " ".join(f.read().split())
    seeds = re.search(r"--bench-rescore-seeds N`, default (\d+)", doc)
    candidates = re.search(r"the sweep's (\d+) best valid points", doc)
    check(seeds is not None and candidates is not None, "benchmarks.md no longer quotes the re-scoring defaults")
    _, _, default_summaries = bench(nae_sim)
    for s in default_summaries:
        if seeds and candidates:
            check(s.get("rescore_seeds") == int(seeds.group(1)),
                  f'default rescore_seeds {s.get("rescore_seeds")}, docs {seeds.group(1)}')
            check(s.get("rescore_candidates") == int(candidates.group(1)),
                  f'default rescore_candidates {s.get("rescore_candidates")}, docs {candidates.group(1)}')

    _, plain_runs, plain_summaries = bench(nae_sim, "--bench-rescore-seeds", "0")
    check(plain_runs and all("gap_rescored" not in r for r in plain_runs), "re-scored fields without re-scoring")
    check(all("rescore_seeds" not in s for s in plain_summaries), "rescore_seeds in a plain summary")
    # Re-scoring only adds fields: the bench's own figures are unchanged.
    for a, b in zip(runs, plain_runs):
        check(a["gap"] == b["gap"] and a["exposure_us"] == b["exposure_us"], "re-scoring changed a run")

    path = "sim_bench_test.json"
    with open(path, "w") as f:
        f.write(text)
    out = subprocess.run([sys.executable, table, path, "--misses"], capture_output=True, text=True, timeout=60)
    check(out.returncode == 0, f"bench-table exit {out.returncode}: {out.stderr.strip()}")
    # The main table, then (after a blank line) the miss reasons, then the listed misses.
    blocks = out.stdout.split("\n\n")
    rows = [l for l in blocks[0].splitlines() if l.startswith("| 64x48 |")]
    check(len(rows) == 2, f"two table rows expected, got {len(rows)}")
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        rs = [r for r in runs if r["controller"] == cells[1]]
        check(cells[2] == str(len(rs)), f"{cells[1]}: runs cell {cells[2]} != {len(rs)}")
        within = sum(1 for r in rs if r["gap"] <= 0.02 and r["gap_vs_median"] <= 0.10)
        check(cells[6] == f"**{within}**", f"{cells[1]}: within-both-gaps cell {cells[6]} != {within}")
    # The miss reasons: one row per controller, counts that add up to its gap misses.
    reason_rows = [l for l in (blocks[1] if len(blocks) > 1 else "").splitlines() if l.startswith("| 64x48 |")]
    check(len(reason_rows) == 2, f"two miss-reason rows expected, got {len(reason_rows)}")
    for row in reason_rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        rs = [r for r in runs if r["controller"] == cells[1]]
        misses = sum(1 for r in rs if not (r["gap"] <= 0.02 and r["gap_vs_median"] <= 0.10))
        check(cells[2] == str(misses), f"{cells[1]}: gap misses cell {cells[2]} != {misses}")
        check(sum(int(c) for c in cells[3:]) == misses, f"{cells[1]}: miss reasons do not add up: {row}")
    # miss_reason's order on hand-made runs: white best, then cliff, then re-scored, then other.
    spec = importlib.util.spec_from_file_location("bench_table", table)
    bt = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bt)
    miss = {"gap": 0.05, "gap_vs_median": 0.2, "gap_rescored": 0.01, "gap_vs_median_rescored": 0.05}
    cases = [({"best_mean": 240.0, "best_neighbour_drop": 2.0}, bt.REASONS[0]),
             ({"best_mean": 235.0, "best_neighbour_drop": 1.0}, bt.REASONS[1]),
             ({"best_mean": 120.0, "best_neighbour_drop": 0.99}, bt.REASONS[2]),
             ({"best_mean": 120.0, "best_neighbour_drop": 0.5, "gap_rescored": 0.03}, bt.REASONS[3]),
             ({"best_mean": 120.0}, bt.REASONS[2])]
    for extra, want in cases:
        run = dict(miss, **extra)
        check(bt.miss_reason(run) == want, f"miss_reason({extra}) = {bt.miss_reason(run)}, want {want}")
    plain = {k: v for k, v in miss.items() if "rescored" not in k}
    check(bt.miss_reason(plain) == bt.REASONS[3], "a run without re-scored gaps is 'other'")
    # The white-frame threshold is the metric's tau_high.
    header = os.path.join(os.path.dirname(os.path.abspath(table)), "..", "src", "metric", "noise_estimator.hpp")
    with open(header) as f:
        tau_high = re.search(r"int tau_high = (\d+);", f.read())
    with open(table) as f:
        white = re.search(r"^WHITE_MEAN = (\d+)$", f.read(), re.M)
    check(tau_high is not None and white is not None and tau_high.group(1) == white.group(1),
          "bench-table.py's WHITE_MEAN is not NoiseParams::tau_high")
    empty = subprocess.run([sys.executable, table, "/dev/null"], capture_output=True, text=True, timeout=60)
    check(empty.returncode != 0 and "no runs" in empty.stderr, "empty input is an error")

    print(f"{'FAIL' if failures else 'PASS'}: {len(failures)} failure(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
