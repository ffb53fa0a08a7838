"""``fish fit`` on a recording made through the ROS graph (issue 18, item 5).

A vehicle with two parameters changed by 30 % runs the depth-hold identification scenario
through ``fish run --ros`` (the simulator, both drivers on their sim transports with their
noise and quantisation, the gait generator, the depth controller and the recorder, each its
own process); ``fish fit`` from the base file, reading only the robot's own topics, recovers
both parameters within 5 % and 3 standard deviations.
"""

import json

import pytest

from graph_helpers import WORKSPACE

# A 20 s mission through the graph, then a fit (minutes on 2 cores).
pytestmark = pytest.mark.slow

SCENARIO = (WORKSPACE / "src" / "fish_bringup" / "scenarios" / "identification"
            / "depth_hold_w14.yaml")
TRUE = {"pectoral_fins.lift_slope_per_deg": 0.05, "body.buoyancy_center_height": 0.026}


def test_fit_recovers_the_vehicle_of_a_graph_recording(ros, tmp_path, capsys):
    from fish_bringup.cli import main
    from fish_bringup.fit.vehicle_keys import VehicleKeys
    from fish_bringup.graph_run import run_through_graph
    from fish_bringup.scenario import load_scenario

    truth = tmp_path / "true_vehicle.yaml"
    VehicleKeys("default", list(TRUE)).write(truth, list(TRUE.values()), [0.0, 0.0])
    scenario = load_scenario(SCENARIO, overrides=["duration=20.0", f"vehicle={truth}"])
    run = run_through_graph(scenario, tmp_path / "run")
    out = tmp_path / "fitted.yaml"
    status = main(["fit", str(run.bag), "--params", ",".join(TRUE), "-o", str(out), "--json"])
    assert status == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key, true in TRUE.items():
        entry = summary["params"][key]
        assert abs(entry["value"] - true) < 0.05 * true, (key, entry)
        assert abs(entry["value"] - true) < 3 * entry["std"], (key, entry)
    assert summary["residual_scale"] < 1.5
