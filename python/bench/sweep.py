"""The Python route against the command line: N compiles of the power plant each way.

    python python/bench/sweep.py [--runs 100] [--opq target/release/opq]

Each way compiles examples/power_plant.opq with its five thresholds N times, one after
the other, and is timed from the first compile's start to the last one's end: from
Python a loop of `opq.compile(path)` (reading the file each time, as the CLI does),
from the shell N processes of `opq compile FILE --format json` whose output is read
(what a script driving the CLI does). Prints both totals, the time per compile and the
ratio.
"""

import argparse
import pathlib
import subprocess
import sys
import time

import opq

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--opq", default=str(ROOT / "target/release/opq"))
    ap.add_argument("--scenario", default=str(ROOT / "examples/power_plant.opq"))
    args = ap.parse_args()

    # One of each first, so that neither way pays for a cold file cache.
    values = opq.compile(args.scenario).values
    subprocess.run([args.opq, "compile", args.scenario, "--format", "json"], check=True, capture_output=True)

    t = time.perf_counter()
    for _ in range(args.runs):
        r = opq.compile(args.scenario)
        assert r.values == values
    python = time.perf_counter() - t

    t = time.perf_counter()
    for _ in range(args.runs):
        subprocess.run([args.opq, "compile", args.scenario, "--format", "json"], check=True, capture_output=True)
    cli = time.perf_counter() - t

    n = args.runs
    print(f"{n} compiles of {pathlib.Path(args.scenario).name}")
    print(f"python: {python:.3f} s ({1e3 * python / n:.2f} ms per compile)")
    print(f"cli:    {cli:.3f} s ({1e3 * cli / n:.2f} ms per compile)")
    print(f"python / cli: {python / cli:.3f}")
    return 0 if python <= cli else 1


if __name__ == "__main__":
    sys.exit(main())
