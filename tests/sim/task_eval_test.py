#!/usr/bin/env python3
"""nae-task-eval smoke test: one small case in sweep and closed-loop mode, bad input."""
import subprocess
import sys

METHODS = ["noise-aware", "gradient", "gradient-entropy", "noise-aware-robust", "mean", "shim2014",
           "zhang2017", "kim2018"]


def run(exe, *args):
    return subprocess.run([exe, *args], capture_output=True, text=True, timeout=240)


def summary(out):
    rows, on = {}, False
    for line in out.splitlines():
        if line.startswith("## Summary"):
            on = True
        elif on and line and not line.startswith(("#", "method")):
            f = line.split()
            rows[f[0]] = f
    return rows


def main():
    exe = sys.argv[1]
    failures = []
    small = ["--case", "p,procedural,0.1,1", "--width", "96", "--height", "72", "--exposures", "4",
             "--gains", "3", "--pairs", "1"]
    r = run(exe, *small)
    if r.returncode != 0:
        failures.append(f"sweep mode exit {r.returncode}: {r.stderr}")
    rows = summary(r.stdout)
    for m in METHODS:
        if m not in rows:
            failures.append(f"no summary row for {m}")
            continue
        ratio = float(rows[m][3])
        if not 0.0 <= ratio <= 1.0:
            failures.append(f"{m}: N_correct/N_init {ratio} outside [0, 1]")
    r = run(exe, *small, "--closed-loop", "--starts", "1", "--frames", "40",
            "--controller", "nm:zhang2017,mean-ae,ga:zhang2017")
    if r.returncode != 0:
        failures.append(f"closed-loop exit {r.returncode}: {r.stderr}")
    rows = summary(r.stdout)
    for c in ("nm:zhang2017", "mean-ae", "ga:zhang2017"):
        if c not in rows:
            failures.append(f"no closed-loop row for {c}")
    for args in (["--metric", "bogus", "--procedural"], ["--controller", "nm:bogus", "--closed-loop", "--procedural"],
                 ["--case", "x,procedural"], ["--width", "8", "--procedural"], [],
                 ["--gamma", "-1", "--case", "p,procedural,0.1,1"],
                 ["--black-level", "64", "--black-residual", "100", "--case", "p,procedural,0.1,1"]):
        r = run(exe, *args)
        if r.returncode != 2 or "nae-task-eval:" not in r.stderr:
            failures.append(f"{args}: exit {r.returncode}, stderr {r.stderr!r}")
    r = run(exe, "--case", "x,/nonexistent.png,1,1")
    if r.returncode != 1 or "nae-task-eval:" not in r.stderr:
        failures.append(f"missing scene: exit {r.returncode}, stderr {r.stderr!r}")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
