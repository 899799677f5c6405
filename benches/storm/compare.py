"""opq side by side with Storm (stormpy): the same product MDP, the same queries.

For every case and threshold ε this script
  - exports the product with `opq export FILE --to storm` (product.drn, product.props),
  - times `opq compile FILE --threshold ε --policy none --format json` (the whole compile from
    the scenario; release build), best of REPEAT, wall and CPU time (user + system of the child),
  - times Storm in a fresh Python process per run: parse the DRN, parse the query
    `multi(Pmax=? [ F "opaque" ], P>=ε [ F "task" ])` (transparency: the objective's label),
    check it with Storm's sparse multi-objective engine at its default settings; best of
    REPEAT, wall and CPU time of that process (interpreter start-up excluded: the child times
    its own work with process_time),
  - and, once per case, Storm's Pareto query `multi(Pmax=? [F "opaque"], Pmax=? [F "task"])`
    against `opq frontier`: the largest gap between Storm's Pareto points and opq's exact curve.
It prints a markdown table. Never part of CI: `bash benches/storm/compare.sh`.

Environment: OPQ (binary, default target/release/opq), CASES ("FILE[:VARIANT] ..."),
THRESHOLDS (default "0.4 0.6 0.8"), REPEAT (default 3), KEEP (keep exported files there),
STORM_TIMEOUT (seconds per Storm run, default 1200).
"""

import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OPQ = os.environ.get("OPQ", os.path.join(HERE, "target", "release", "opq"))
CASES = os.environ.get(
    "CASES",
    " ".join(
        os.path.join(HERE, "examples", f)
        for f in ["power_plant.opq", "power_plant_transparency.opq", "power_plant.opq:long_route"]
    ),
).split()
THRESHOLDS = os.environ.get("THRESHOLDS", "0.4 0.6 0.8").split()
REPEAT = int(os.environ.get("REPEAT", "3"))
STORM_TIMEOUT = float(os.environ.get("STORM_TIMEOUT", "1200"))

# Runs in a child process: one Storm check, timed from inside so that the interpreter's
# start-up and stormpy's import are not charged to Storm.
STORM_CHILD = r"""
import json, sys, time
import stormpy
drn, query, pareto = sys.argv[1], sys.argv[2], sys.argv[3] == "pareto"
w0, c0 = time.perf_counter(), time.process_time()
model = stormpy.build_model_from_drn(drn)
props = stormpy.parse_properties(query)
result = stormpy.model_checking(model, props[0], only_initial_states=True)
w1, c1 = time.perf_counter(), time.process_time()
out = {"wall": w1 - w0, "cpu": c1 - c0, "states": model.nr_states}
if pareto:
    # Storm's Pareto result: the vertices of its under-approximation of the achievable set
    # that no other vertex dominates (the others are corners of its downward closure).
    vs = [[float(x) for x in v] for v in result.get_under_approximation().vertices]
    out["points"] = [v for v in vs if not any(w != v and w[0] >= v[0] and w[1] >= v[1] for w in vs)]
else:
    out["value"] = float(result.get_value(model.initial_states[0]))
print(json.dumps(out))
"""


def run_timed(cmd, **kw):
    """Runs a command; returns (completed process, wall seconds, CPU seconds of the child)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, **kw)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return p, wall, cpu


def export(file, variant, eps, out):
    """`opq export` into a fresh folder (the command's `--out-dir`)."""
    shutil.rmtree(out, ignore_errors=True)
    cmd = [OPQ, "export", file, "--to", "storm", "--threshold", eps, "--out-dir", out]
    if variant:
        cmd += ["--variant", variant]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f"opq export failed: {p.stderr}")


def opq_compile(file, variant, eps):
    cmd = [OPQ, "compile", file, "--threshold", eps, "--policy", "none", "--format", "json"]
    if variant:
        cmd += ["--variant", variant]
    best = None
    for _ in range(REPEAT):
        p, wall, cpu = run_timed(cmd)
        if p.returncode != 0:
            sys.exit(f"opq compile failed: {p.stderr}")
        doc = json.loads(p.stdout)
        value = doc["results"][0]["value"]
        if best is None or cpu < best[2]:
            best = (value, wall, cpu, doc)
    return best


def storm(drn, query, pareto=False):
    best = None
    for _ in range(REPEAT):
        try:
            p = subprocess.run([sys.executable, "-c", STORM_CHILD, drn, query, "pareto" if pareto else "single"],
                               capture_output=True, text=True, timeout=STORM_TIMEOUT)
        except subprocess.TimeoutExpired:
            return {"error": f"timeout ({STORM_TIMEOUT:.0f} s)"}
        if p.returncode != 0:
            return {"error": (p.stderr.strip().splitlines() or ["failed"])[-1][:60]}
        r = json.loads(p.stdout.strip().splitlines()[-1])
        if best is None or r["cpu"] < best["cpu"]:
            best = r
        if pareto:
            break
    return best


def frontier_gap(file, variant, points):
    """How far Storm's Pareto points (value, task) lie above and below opq's exact curve."""
    cmd = [OPQ, "frontier", file, "--format", "json"]
    if variant:
        cmd += ["--variant", variant]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0 or not points:
        return None
    doc = json.loads(p.stdout)
    curve = sorted((pt["task_probability"], pt["value"]) for pt in doc["breakpoints"])

    def at(t):
        # The curve is flat below its first breakpoint (a smaller task bound binds nothing).
        if t <= curve[0][0]:
            return curve[0][1]
        for (t0, v0), (t1, v1) in zip(curve, curve[1:]):
            if t0 <= t <= t1:
                return v0 if t1 == t0 else v0 + (v1 - v0) * (t - t0) / (t1 - t0)
        return None

    diffs = [value - at(task) for value, task in points if at(task) is not None]
    if not diffs:
        return None
    # Above the exact curve would be an error of Storm's; below, the slack of its
    # approximation.
    return max(0.0, max(diffs)), max(0.0, -min(diffs))


def main():
    if not os.access(OPQ, os.X_OK):
        sys.exit(f"no opq at {OPQ} (cargo build --release, or set OPQ)")
    import stormpy  # noqa: F401  (fail early when the venv lacks it)

    work = os.environ.get("KEEP") or tempfile.mkdtemp()
    load = open("/proc/loadavg").read().split()[:3]
    print(f"stormpy {stormpy.__version__}; {subprocess.run([OPQ, '--version'], capture_output=True, text=True).stdout.strip()}")
    print(f"machine: {os.cpu_count()} cores, load {' '.join(load)} at start; best of {REPEAT} (CPU time)")
    print()
    print("| case | product states | ε | opq value | Storm value | opq wall s | opq CPU s | Storm wall s | Storm CPU s | Storm / opq (CPU) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    pareto_rows = []
    for case in CASES:
        file, _, variant = case.partition(":")
        name = os.path.basename(file)[:-4] + (f" --variant {variant}" if variant else "")
        for i, eps in enumerate(THRESHOLDS):
            out = os.path.join(work, f"{os.path.basename(file)[:-4]}_{variant or 'base'}_{eps}")
            export(file, variant, eps, out)
            drn = os.path.join(out, "product.drn")
            query = next(l for l in open(os.path.join(out, "product.props")) if l.startswith("multi")).strip()
            value, wall, cpu, doc = opq_compile(file, variant, eps)
            s = storm(drn, query)
            states = doc["sizes"]["product_states"]
            if "error" in s:
                print(f"| {name} | {states} | {eps} | {value:.6f} | {s['error']} | {wall:.2f} | {cpu:.2f} | — | — | — |")
                continue
            ratio = s["cpu"] / cpu if cpu > 0 else float("inf")
            print(f"| {name} | {states} | {eps} | {value:.6f} | {s['value']:.6f} | {wall:.2f} | {cpu:.2f} | "
                  f"{s['wall']:.2f} | {s['cpu']:.2f} | {ratio:.1f}× |")
            if i == 0:
                label = query.split('"')[1]
                pq = f'multi(Pmax=? [ F "{label}" ], Pmax=? [ F "task" ])'
                pr = storm(drn, pq, pareto=True)
                gap = frontier_gap(file, variant, pr.get("points")) if "error" not in pr else None
                pareto_rows.append((name, pr, gap))
    print()
    print("| case | Storm Pareto points | Storm Pareto CPU s | most above `opq frontier` | most below |")
    print("|---|---|---|---|---|")
    for name, pr, gap in pareto_rows:
        if "error" in pr:
            print(f"| {name} | {pr['error']} | — | — | — |")
        else:
            n = len(pr.get("points") or [])
            above, below = ("—", "—") if gap is None else (f"{gap[0]:.2e}", f"{gap[1]:.2e}")
            print(f"| {name} | {n} | {pr['cpu']:.2f} | {above} | {below} |")
    print()
    print(f"load at the end: {' '.join(open('/proc/loadavg').read().split()[:3])}")


if __name__ == "__main__":
    main()
