"""The Python package against the paper, the shipped examples' expected values and the
command line."""

import json
import os
import signal
import subprocess
import threading
import time
import xml.etree.ElementTree as ET

import pytest

import opq
from conftest import EXAMPLES, ROOT

RUNNING = EXAMPLES / "running_example.opq"
POWER = EXAMPLES / "power_plant.opq"


def expected_values(example: str):
    """{(variant, threshold): (value, task probability)} of tests/expected/examples.txt."""
    out = {}
    for line in (ROOT / "tests/expected/examples.txt").read_text().splitlines():
        cols = line.split("\t")
        if len(cols) == 6 and cols[0] == f"examples/{example}":
            variant = None if cols[1] == "-" else cols[1]
            out[(variant, float(cols[3]))] = (float(cols[4]), float(cols[5]))
    assert out, f"no expected values of {example}"
    return out


def test_table_one_max_opacity():
    r = opq.compile(opq.load(RUNNING), thresholds=[0.4, 0.6, 0.8], objective="opacity")
    for v, p, want, eps in zip(r.values, r.task_probabilities, [0.7, 0.6, 0.4], [0.4, 0.6, 0.8]):
        assert abs(v - want) < 1e-6
        assert p >= eps - 1e-6


def test_table_two_max_transparency():
    r = opq.compile(str(RUNNING), thresholds=[0.4, 0.6, 0.8], objective="transparency")
    assert r.objective == "transparency"
    for v, p, want, eps in zip(r.values, r.task_probabilities, [172 / 175, 341 / 350, 169 / 175], [0.4, 0.6, 0.8]):
        assert abs(v - want) < 1e-6
        assert p >= eps - 1e-6


def test_power_plant_values_of_every_variant():
    plant = opq.load(POWER)
    want = expected_values("power_plant.opq")
    variants = [None] + plant.variants()
    assert {v for v, _ in want} == set(variants)
    for variant in variants:
        r = opq.compile(plant, variant=variant)
        assert r.scenario == ("power_plant" if variant is None else f"power_plant/{variant}")
        for t, v, p in zip(r.thresholds, r.values, r.task_probabilities):
            wv, wp = want[(variant, t)]
            # The expected file prints 10 decimals.
            assert abs(v - wv) <= 5e-11 and abs(p - wp) <= 5e-11, (variant, t, v, p)


def test_values_equal_the_cli_json_bit_for_bit(cli):
    for path, args in [(POWER, []), (RUNNING, ["--objective", "transparency"]), (POWER, ["--variant", "no_drone"])]:
        out = subprocess.run(
            [cli, "compile", str(path), "--format", "json", "--no-timings", *args],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        want = json.loads(out)
        kw = {}
        if "--objective" in args:
            kw["objective"] = args[args.index("--objective") + 1]
        if "--variant" in args:
            kw["variant"] = args[args.index("--variant") + 1]
        r = opq.compile(opq.load(path), **kw)
        assert r.values == [x["value"] for x in want["results"]]
        assert r.task_probabilities == [x["task_probability"] for x in want["results"]]
        assert r.thresholds == [x["threshold"] for x in want["results"]]
        # The same JSON, byte for byte, from the same serializer.
        assert r.to_json() == out
        for k, v in want["sizes"].items():
            assert r.sizes[k] == v, k


def test_a_diagnostic_has_its_code_and_place(cli, monkeypatch):
    monkeypatch.chdir(ROOT / "tests/diagnostics")
    name = "unknown-proposition.opq"
    s = opq.load(name)
    with pytest.raises(opq.OpqError) as e:
        s.check()
    err = e.value
    # The file also lacks an objective and thresholds, which `opq check` requires; the
    # first error is the first in the file.
    codes = [d["code"] for d in err.diagnostics]
    assert codes[0] == err.code and "opq::objective" in codes
    unknown = [d for d in err.diagnostics if d["code"] == "opq::unknown-proposition"]
    assert len(unknown) == 1 and (unknown[0]["line"], unknown[0]["column"]) == (12, 10)
    assert "bb" in unknown[0]["message"] and unknown[0]["help"] == "did you mean `b`?"
    assert err.file == name and err.line == 2
    # The report is the command line's, character for character.
    cli_run = subprocess.run([cli, "check", name], capture_output=True, text=True, env={**os.environ, "NO_COLOR": "1"})
    assert cli_run.returncode == 1
    assert err.report == cli_run.stderr
    # Compiling reports it too, as the same exception type.
    with pytest.raises(opq.OpqError) as e:
        opq.compile(s, thresholds=[0.5], objective="opacity")
    assert e.value.code == "opq::unknown-proposition"


def test_a_syntax_error_in_text_points_at_its_line_and_column():
    with pytest.raises(opq.OpqError) as e:
        opq.compile(opq.load("scenario x\nstates a b\n  ???\n", name="inline.opq"))
    assert e.value.code == "opq::syntax"
    assert (e.value.line, e.value.column) == (3, 3)
    assert "inline.opq:3:3" in e.value.report


def test_a_missing_file_is_an_io_error():
    with pytest.raises(opq.OpqError) as e:
        opq.load(ROOT / "no-such-file.opq")
    assert e.value.code == "opq::io"


def test_a_limit_is_an_opq_error_with_code_limit():
    with pytest.raises(opq.OpqError) as e:
        opq.compile(POWER, max_states=50)
    assert e.value.code == "opq::limit"
    assert e.value.line is not None and "--max-states" in e.value.report


COIN = """scenario coin
states a b c
actions go
initial a
transitions {
  a go -> b: 0.5, c: 0.5
  b go -> b
  c go -> c
}
observe { a | b | c }
task F b
secret F c
objective opacity
thresholds 0.7
"""


def test_an_infeasible_threshold_names_the_largest_probability():
    with pytest.raises(opq.OpqError) as e:
        opq.compile(COIN)
    assert e.value.code == "opq::infeasible"
    assert (e.value.line, e.value.column) == (14, 12)
    assert "0.500000" in e.value.message
    assert opq.compile(COIN, thresholds=[0.5]).max_task_probability == 0.5


def test_the_policy_rows_and_the_memory():
    r = opq.compile(POWER, thresholds=[0.4, 0.6])
    rows = r.policy(0.6)
    assert rows[0]["mdp_state"] == "start"
    for row in rows:
        assert abs(sum(row["actions"].values()) - 1) < 1e-6
    memory = r.policy(0.6, memory=True)
    assert len(memory) >= len(rows)
    # Summed over the memory, the occupancy is the table's.
    by_state = {}
    for m in memory:
        by_state[m["mdp_state"]] = by_state.get(m["mdp_state"], 0.0) + m["occupancy"]
    for row in rows:
        assert abs(by_state[row["mdp_state"]] - row["occupancy"]) < 1e-9
    assert any(row["memory_dependent"] for row in rows) == any(
        len({json.dumps(m["actions"], sort_keys=True) for m in memory if m["mdp_state"] == row["mdp_state"]}) > 1
        for row in rows
    )
    assert all(m["robot_in"] and m["observer_secret"] for m in memory)
    with pytest.raises(KeyError):
        r.policy(0.5)
    assert r.policy(index=1) == rows


def test_to_pandas_when_pandas_is_there():
    rows = opq.compile(RUNNING).policy(0.6)
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="pip install pandas"):
            rows.to_pandas()
    else:
        df = rows.to_pandas()
        assert list(df["mdp_state"]) == [r["mdp_state"] for r in rows]


def test_the_rendered_svg_parses():
    r = opq.compile(POWER, thresholds=[0.6])
    svg = r.render(0.6)
    assert svg._repr_svg_() == str(svg)
    root = ET.fromstring(svg)
    assert root.tag.endswith("svg")
    assert "0.6" in svg
    assert r._repr_svg_() == str(svg)
    png = r.render(format="png")
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    frontier = r.frontier()
    ET.fromstring(frontier["svg"])
    points = frontier["breakpoints"]
    assert abs(points[-1]["task_probability"] - r.max_task_probability) < 1e-9
    # The compiled threshold lies on the exact curve.
    assert abs(frontier["thresholds"][0]["value"] - r.values[0]) < 1e-6


def test_simulate_agrees_and_evaluate_reproduces_the_values():
    r = opq.compile(RUNNING)
    sims = r.simulate(runs=20000, seed=7)
    assert [s["threshold"] for s in sims] == r.thresholds
    for s, v in zip(sims, r.values):
        lo, hi = s["value_ci95"]
        assert s["computed_value"] == v and lo <= s["value"] <= hi and s["runs"] == 20000
    assert r.simulate(runs=20000, seed=7) == sims
    again = r.evaluate(r)
    for e, v, p in zip(again, r.values, r.task_probabilities):
        assert abs(e["opacity"] - v) < 1e-9 and abs(e["task_probability"] - p) < 1e-9
    uniform = r.evaluate("uniform")[0]
    assert 0 <= uniform["opacity"] <= r.values[0] + 1e-9
    with pytest.raises(opq.OpqError) as e:
        r.evaluate('{"results": [{"policy": [{"mdp_state": "nowhere"}]}]}')
    assert e.value.code == "opq::policy"


NOISY = EXAMPLES / "power_plant_noisy.opq"


def test_noise_lists_the_declared_rates(cli):
    # The rates examples/power_plant_noisy.opq declares.
    declared = [("sensor", "s1", 0.1), ("sensor", "s2", 0.1), ("sensor", "s3", 0.1), ("sensor", "s4", 0.1)]
    declared += [("sensor", "s5", 0.05), ("drone", "d1", 0.2)]
    r = opq.compile(NOISY, thresholds=[0.4])
    assert [(n["kind"], n["name"], n["miss"]) for n in r.noise] == declared
    assert all(n["false_alarm"] == 0.0 for n in r.noise)
    only = opq.compile(NOISY, thresholds=[0.4], variant="s3_only")
    assert only.noise == [{"kind": "sensor", "name": "s3", "miss": 0.1, "false_alarm": 0.0}]
    # The JSON's `noise`, from the package and from the command line.
    assert r.noise == json.loads(r.to_json())["noise"]
    out = subprocess.run(
        [cli, "compile", str(NOISY), "--threshold", "0.4", "--policy", "none", "--format", "json"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    assert r.noise == json.loads(out)["noise"]
    # Exact sensors: no noise, and no `noise` in the JSON.
    exact = opq.compile(POWER, thresholds=[0.4])
    assert exact.noise == [] and "noise" not in json.loads(exact.to_json())


def test_noise_of_an_explicit_state_is_its_row():
    src = COIN.replace("observe { a | b | c }", "observe { a | b | silent c }\nnoise { b -> c: 1/4, b }")
    assert src != COIN
    r = opq.compile(opq.load(src, name="coin.opq"), thresholds=[0.5])
    assert r.noise == [
        {
            "kind": "state",
            "name": "b",
            "emits": [
                {"class": "[b]", "states": ["b"], "silent": False, "probability": 0.75},
                {"class": "[c]", "states": ["c"], "silent": True, "probability": 0.25},
            ],
        }
    ]
    assert "noise: b: [b] 0.75, [c] 0.25" in r.table()


def test_progress_hears_the_stages():
    heard = []
    opq.compile(POWER, thresholds=[0.6], progress=heard.append)
    assert any("product MDP" in m for m in heard), heard
    assert any("occupancy LP" in m for m in heard), heard


def test_a_failing_progress_callback_stops_the_compile():
    def fail(_):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        opq.compile(POWER, progress=fail)


def test_export_writes_the_files(tmp_path):
    paths = opq.export(POWER, "prism", tmp_path / "out", thresholds=[0.6])
    names = sorted(os.path.basename(p) for p in paths)
    assert "product.props" in names and all(os.path.exists(p) for p in paths)
    with pytest.raises(ValueError):
        opq.export(POWER, "nonsense", tmp_path)
    # An LP export is for one threshold: the file's first when none is given, refused
    # when several are.
    lp = opq.export(POWER, "mps", tmp_path / "lp")
    assert [os.path.basename(p) for p in lp] == ["occupancy.mps"]
    with pytest.raises(opq.OpqError) as e:
        opq.export(POWER, "mps", tmp_path / "lp2", thresholds=[0.4, 0.6])
    assert e.value.code == "opq::export"


def test_help_is_useful():
    doc = opq.compile.__doc__
    for word in ["thresholds", "objective", "variant", "solver", "max_states", "progress", "KeyboardInterrupt"]:
        assert word in doc
    assert "opq::limit" in opq.codes()


# The transparency example takes several seconds to compile (about 10 s in a release
# build on a 2-core machine), most of it in a few long stages.
LONG = EXAMPLES / "power_plant_transparency.opq"


def test_ctrl_c_interrupts_a_long_compile_within_a_second(tmp_path):
    # Writing files first must not have taken Python's SIGINT handler away.
    opq.export(RUNNING, "dot", tmp_path)
    s = opq.load(LONG)
    delay = 1.0
    sent = []

    def interrupt():
        sent.append(time.monotonic())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(delay, interrupt)
    start = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            opq.compile(s)
    finally:
        timer.cancel()
    ended = time.monotonic()
    assert sent, "the compile ended before the signal was sent: the scenario is not long enough"
    assert ended - sent[0] < 1.0, f"KeyboardInterrupt {ended - sent[0]:.2f} s after SIGINT"
    assert ended - start >= delay
