"""The lockstep graph's speed: the depth-hold mission unpaced through its 7 processes.

Runs ``depth_hold.yaml`` for ``--duration`` simulated seconds (default 40, the mission) in
lockstep, unpaced, as ``fish run --ros`` does, and prints

- ``start-up``: wall seconds from starting the processes to releasing the simulator;
- ``mission``: wall seconds of the mission itself and its real-time factor (target: 40 s of
  mission in at most 13 s, >= 3x), with the servo commands lost (target: none);
- ``critical path``: per tick, where the wall time goes, from the DDS send times the
  recorder stores as each message's publish time (one clock, this machine's):
  ``simulator`` (servo command of tick k sent -> /clock of tick k+1 sent: integrating one
  tick), ``truth`` (/clock -> the truth of the same tick, published after it),
  ``driver`` (truth of tick k -> the pressure driver's progress for it), ``controller``
  (driver progress -> the depth controller's progress for the tick), ``gait generator``
  (the later of /clock and the controller's progress -> the next servo command) and
  ``tick`` (/clock of tick k -> /clock of tick k+1).

Usage: ``python bench/bench_lockstep.py [--duration S]``.
"""

import argparse
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "src/fish_bringup/scenarios/depth_hold.yaml"


def _stamp_ns(message):
    return message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec


def _publish_times(bag):
    """``{series: {stamp_ns: publish_ns}}`` of the messages on the tick's critical path."""
    from fish_bringup.bag import read_messages

    series = defaultdict(dict)
    wanted = ["/sim/pressure", "/clock", "/servo_command", "/lockstep/progress"]
    for item in read_messages(bag, topics=wanted):
        m = item.message
        if item.topic == "/clock":
            stamp = m.clock.sec * 1_000_000_000 + m.clock.nanosec
            series["clock"][stamp] = item.publish_time_ns
        elif item.topic == "/lockstep/progress":
            series[m.node].setdefault(_stamp_ns(m), item.publish_time_ns)
        else:
            series[item.topic].setdefault(_stamp_ns(m), item.publish_time_ns)
    return series


def _hop(name, start, end, offset_ns=0):
    """Median and p99 of ``end[stamp + offset] - start[stamp]`` over the common ticks, ms."""
    delays = [(end[s + offset_ns] - start[s]) * 1e-6 for s in start if s + offset_ns in end]
    if not delays:
        print(f"critical path {name}: no ticks")
        return
    values = np.asarray(delays)
    print(f"critical path {name}: p50 {np.percentile(values, 50):.2f} ms, "
          f"p99 {np.percentile(values, 99):.2f} ms (n={len(values)})")


def main(argv=None):
    """Run the mission and print its figures, one per line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=40.0)
    args = parser.parse_args(argv)

    from fish_bringup.graph_run import run_through_graph
    from fish_bringup.scenario import load_scenario

    scenario = load_scenario(SCENARIO, overrides=[f"duration={args.duration}"])
    with tempfile.TemporaryDirectory(prefix="bench_lockstep_") as run_dir:
        run = run_through_graph(scenario, run_dir)
        summary = run.summary
        print(f"start-up: {summary['startup_time']:.2f} s (processes started -> simulator "
              f"released)")
        print(f"mission: {args.duration:g} s simulated in {summary['wall_time']:.2f} s of wall "
              f"time, {summary['real_time_factor']:.2f}x real time (target >= 3x), "
              f"{summary['commands_lost']} servo commands lost (target 0)")
        series = _publish_times(run.bag)
    tick_ns = int(round(1e9 / scenario.sensors.command_rate))
    truth, command = series["/sim/pressure"], series["/servo_command"]
    driver, controller = series["pdcr4010_driver"], series["depth_controller"]
    clock = series["clock"]
    _hop("simulator (command k -> clock k+1)", command, clock, tick_ns)
    _hop("truth (clock -> truth of the tick)", clock, truth)
    _hop("driver (truth -> driver progress)", truth, driver)
    _hop("controller (driver progress -> controller progress)", driver, controller)
    ready = {s: max(clock.get(s + tick_ns, 0), controller[s]) for s in controller}
    _hop("gait generator (clock and controller progress -> next command)", ready, command,
         tick_ns)
    _hop("tick (clock k -> clock k+1)", clock, clock, tick_ns)
    return 0


if __name__ == "__main__":
    sys.exit(main())
