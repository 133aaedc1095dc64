"""pma-experiment end to end (short): plan, the lockstep graph on the benchmark plant, a readable
bag, results.json of the issue's schema, report.md and figures; bad arguments fail early."""

import json
import os
import subprocess
import sys

import pytest

from test_graph import installed_graph, read_topics

SCHEMA = {"scenario", "controller", "plant", "duration_s", "bag", "joint_max_abs_error_deg",
          "joint_rms_error_deg", "end_error_range_mm", "end_max_abs_error_mm",
          "pressure_max_pa", "saturation_fraction"}
JOINTS = {"scapula_x", "scapula_y", "scapula_z", "humerus_x", "humerus_y", "humerus_z"}


def _run(args, env, timeout=300):
    return subprocess.run([sys.executable, "-m", "pma_bringup.experiment"] + args, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_short_experiment_writes_a_bag_results_and_a_report(tmp_path):
    _, env = installed_graph("sim.launch.yaml")
    out = tmp_path / "out"
    res = _run(["--scenario", "joint_sine", "--controller", "fuzzy", "--duration-s", "0.6",
                "--out", str(out), "--quiet"], env)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    results = json.loads((out / "results.json").read_text())
    (run,) = results["runs"]
    assert SCHEMA <= set(run)
    assert run["scenario"] == "joint_sine" and run["controller"] == "fuzzy"
    assert run["plant"] == "plant_benchmark.yaml"
    assert set(run["joint_max_abs_error_deg"]) == JOINTS
    assert set(run["end_error_range_mm"]) == {"x", "y", "z"}
    for lo, hi in run["end_error_range_mm"].values():
        assert lo <= hi
    assert 0.0 < run["pressure_max_pa"] <= 0.8e6
    assert 0.0 <= run["saturation_fraction"] <= 1.0
    # The lead-in (2 s) plus the 0.6 s steady part were simulated; errors are those of a
    # tracking arm, not of a fallen one.
    assert run["duration_s"] == pytest.approx(2.6, abs=0.05)
    assert max(run["joint_max_abs_error_deg"].values()) < 5.0
    topics = read_topics(out / run["bag"])          # the bag reads back with rosbags
    assert topics["/reference_trajectory"] and topics["/sim/ground_truth/end_point"]
    assert len(topics["/pma/pressure_command"]) >= 1300      # one command per 2 ms step
    assert (out / "report.md").read_text().count("joint_sine / fuzzy") >= 1
    assert (out / run["figure"]).stat().st_size > 10_000
    assert "at least as good" in res.stdout


def test_bad_arguments_fail_before_anything_runs(tmp_path):
    _, env = installed_graph("sim.launch.yaml")
    res = _run(["--plant", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o")], env)
    assert res.returncode == 2 and "plant file" in res.stderr and "missing.yaml" in res.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("mass_scale: 1.1\nwarp_drive: true\n")
    res = _run(["--plant", str(bad), "--out", str(tmp_path / "o")], env)
    assert res.returncode == 2 and "warp_drive" in res.stderr
    ro = tmp_path / "file"
    ro.write_text("")
    res = _run(["--out", str(ro / "sub")], env)
    assert res.returncode == 2 and "not writable" in res.stderr
    assert not os.path.exists(tmp_path / "o" / "results.json")


def test_a_re_timed_reference_is_seen_in_the_diagnostics():
    from pma_bringup.experiment import retimings
    assert retimings({}) == {"approaches": 0, "recoveries": 0}
    diag = {"pma_control/controller": {"approaches": "0", "recoveries": "2", "steps": "9"}}
    assert retimings(diag) == {"approaches": 0, "recoveries": 2}
