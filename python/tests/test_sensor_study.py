"""The sensor comparison of docs/sensor_study.ipynb (the paper's Table III question on
the power plant), run as a test: the code of the notebook, its numbers checked."""

import json

import opq
from opq.study import sensor_study
from conftest import EXAMPLES, ROOT

from test_opq import expected_values


def test_sensor_study_matches_the_examples_and_fewer_sensors_hide_more():
    rows = sensor_study(opq.load(EXAMPLES / "power_plant.opq"))
    want = expected_values("power_plant.opq")
    by = {(r["variant"], r["threshold"]): r for r in rows}
    assert len(rows) == 4 * 5
    # The variants the file declares have the values the examples' test expects.
    for variant in [None, "no_drone", "no_sensor3"]:
        for t in [0.4, 0.6, 0.7, 0.8, 0.95]:
            r = by[(variant, t)]
            assert abs(r["opacity"] - want[(variant, t)][0]) <= 5e-11
    # Taking a sensor away coarsens what the observer sees: every play opaque before
    # stays opaque, so the largest opacity cannot fall.
    for t in [0.4, 0.6, 0.7, 0.8, 0.95]:
        base = by[(None, t)]["opacity"]
        for v in ["no_drone", "no_sensor3"]:
            assert by[(v, t)]["opacity"] >= base - 1e-9
            assert by[("no_drone_no_sensor3", t)]["opacity"] >= by[(v, t)]["opacity"] - 1e-9
    # At 0.6 each of the drone and sensor 3 matters.
    assert by[("no_drone", 0.6)]["opacity"] > by[(None, 0.6)]["opacity"] + 1e-4
    assert by[("no_sensor3", 0.6)]["opacity"] > by[(None, 0.6)]["opacity"] + 1e-4


def test_the_notebook_runs(monkeypatch):
    nb = json.loads((ROOT / "docs/sensor_study.ipynb").read_text())
    cells = ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]
    assert cells and all(not c.get("outputs") for c in nb["cells"] if c["cell_type"] == "code")
    monkeypatch.chdir(ROOT / "docs")
    shown = []
    scope = {"display": shown.append}
    for cell in cells:
        exec(compile(cell, "sensor_study.ipynb", "exec"), scope)
    assert scope["rows"] == sensor_study(opq.load(EXAMPLES / "power_plant.opq"))
