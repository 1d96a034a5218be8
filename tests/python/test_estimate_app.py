"""wirepose.estimate equals the wirepose_estimate app bit for bit: the same
readings (written as text that reads back to the same doubles, and fed to
Python as parsed from that text), the same options as flags, every field of
the app's poses CSV equal to the text the app's formatter makes of Python's
number. And estimate equals a loop of PoseEstimator.update exactly."""
import math
import os

import numpy as np
import pytest

import wirepose
from conftest import NOMINAL, UWB, csv_text, g, run_app, write_readings_csv

TEXT_COLUMNS = {"status", "excluded", "message"}


def compare_with_app(tmp_path, layout_path, t, values, flags, **options):
    layout = wirepose.load_layout(layout_path)
    readings_path = tmp_path / "readings.csv"
    poses_path = tmp_path / "poses.csv"
    t_text, values_text = write_readings_csv(readings_path, layout.transducer_ids, t, values)
    t_text, values_text = np.array(t_text), np.array(values_text)
    # The text round trip is exact (else the comparison below would test it).
    assert np.array_equal(t_text, np.asarray(t))
    assert np.array_equal(values_text, np.asarray(values), equal_nan=True)
    run_app("wirepose_estimate", f"--layout={layout_path}", f"--readings={readings_path}",
            f"--poses={poses_path}", *flags)
    result = wirepose.estimate(layout, t_text, values_text, **options)
    lines = poses_path.read_text().splitlines()
    header = lines[0].split(",")
    assert header == list(result.keys())
    assert len(lines) - 1 == len(t)
    for i, line in enumerate(lines[1:]):
        fields = line.split(",")
        assert len(fields) == len(header), line
        for name, field in zip(header, fields):
            v = result[name][i]
            if name in TEXT_COLUMNS or name.startswith("why_"):
                want = csv_text(str(v))
            else:
                want = g(float(v), 15 if name == "t" else 10)
            assert field == want, f"row {i} column {name}: app {field!r}, Python {want!r}"
    return result


def test_nominal_crosscut_with_faults_equals_the_app(tmp_path):
    layout = wirepose.load_layout(NOMINAL)
    run = wirepose.simulate(layout, "crosscut", 5.0, 11,
                            faults="jump:T2:20:0.4:40,dropout:T3:50:0:55,snapped:T1:70:0.02")
    result = compare_with_app(tmp_path, NOMINAL, run["t"], run["readings"], [])
    # The run exercised what it is meant to: faults seen, rows of every kind.
    statuses = set(result["status"])
    assert {"ok", "excluded"} <= statuses and len(statuses) >= 3, statuses
    assert "missing" in set(result["why_T3"])


def test_volts_and_options_equal_the_app_flags(tmp_path):
    layout = wirepose.load_layout(NOMINAL)
    run = wirepose.simulate(layout, "advance", 5.0, 3, faults="drift:T4:10:0.05")
    flags = ["--volts", "--check_rate=false", "--max_gap_s=0.5", "--loss=cauchy",
             "--reading_delay_s=0.1", "--reading_time_jitter_s=0.0577", "--recovery_samples=4",
             "--integrity_risk=1e-6"]
    compare_with_app(tmp_path, NOMINAL, run["t"], run["volts"], flags, volts=True,
                     check_rate=False, max_gap_s=0.5, loss="cauchy", reading_delay_s=0.1,
                     reading_time_jitter_s=0.0577, recovery_samples=4, integrity_risk=1e-6)


def test_24_cable_uwb_layout_with_the_realdata_flags_equals_the_app(tmp_path):
    # A slow loop inside the UWB room (anchors at +-3.5 m, +-3 m).
    tt = np.arange(0.0, 40.0, 0.2)
    maneuver = {"t": tt, "x": 1.5 * np.cos(tt / 8), "y": 1.2 * np.sin(tt / 8),
                "heading_deg": np.degrees(tt / 8) + 90}
    layout = wirepose.load_layout(UWB)
    run = wirepose.simulate(layout, maneuver, 10.0, 5, errors="none",
                            faults="obstructed:a3t1:5:0.5:12")
    noise = np.random.default_rng(2).normal(0.0, 0.05, run["readings"].shape)
    values = run["readings"] + noise
    values[100:110, 7] = np.nan
    flags = ["--check_rate=false", "--report_fused", "--accel_sigma_m_per_s2=1.0",
             "--angular_accel_sigma_deg_per_s2=30"]
    result = compare_with_app(tmp_path, UWB, run["t"], values, flags, check_rate=False,
                              report_fused=True, accel_sigma_m_per_s2=1.0,
                              angular_accel_sigma_deg_per_s2=30)
    assert "isolated" in set(result["why_a3t1"])


def test_estimate_equals_the_update_loop_exactly(nominal):
    run = wirepose.simulate(nominal, "crosscut", 5.0, 4, faults="stuck:T1:30:0.2")
    result = wirepose.estimate(nominal, run["t"], run["readings"], max_gap_s=2.0)
    est = wirepose.PoseEstimator(nominal, max_gap_s=2.0)
    ids = nominal.transducer_ids
    for i, (t, row) in enumerate(zip(run["t"], run["readings"])):
        r = est.update(t, row)
        assert r.status == result["status"][i]
        got = [r.t, r.x, r.y, r.heading_deg, r.sigmas[0], r.sigmas[1],
               math.degrees(r.sigmas[2]), r.hpl, r.heading_pl_deg]
        want = [result[k][i] for k in ("t", "x", "y", "heading_deg", "sigma_x", "sigma_y",
                                        "sigma_heading_deg", "hpl", "heading_pl_deg")]
        np.testing.assert_array_equal(np.array(got), np.array(want))
        np.testing.assert_array_equal(r.residuals, [result["res_" + k][i] for k in ids])
        np.testing.assert_array_equal(r.normalized_residuals,
                                      [result["nres_" + k][i] for k in ids])
        assert r.reasons == [result["why_" + k][i] for k in ids]
        assert ";".join(r.excluded) == result["excluded"][i]
        assert r.message == result["message"][i]


def test_empty_run_gives_empty_columns(nominal):
    result = wirepose.estimate(nominal, np.zeros(0), np.zeros((0, 4)))
    assert all(len(v) == 0 for v in result.values())
    assert result["status"].dtype.kind == "U"
