"""simulate, calibrate_bench, calibrate_geometry and design_layout give the
apps' results on the same inputs: the files the apps write are compared with
the text the apps' own formats make of Python's numbers (or with the JSON
text Python returns), and bad arguments are refused like the apps refuse
them."""
import json
import math
import os

import numpy as np
import pytest

import wirepose
from conftest import NOMINAL, SOURCE_DIR, UWB, run_app

APPENDIX_A = os.path.join(SOURCE_DIR, "data", "calibration", "ic9254_appendix_a.csv")
PROBLEM = os.path.join(SOURCE_DIR, "data", "layout_problems", "ic9254_reference.json")


def readings_text(layout, run, key, sampling=None):
    """io/readings_csv.cc ReadingsRow: t %.6f, values %.10g, NaN empty; held
    readings end in the sampling columns reading_delay_s, reading_time_jitter_s
    (simulator.h: a hold of 1/rate is 1/(2 rate) and 1/(rate sqrt 12), a latency
    1/rate and 0; %.6g), `sampling` = (mode, rate_hz) or None for none."""
    header = "t," + ",".join(layout.transducer_ids)
    tail = ""
    if sampling is not None:
        mode, rate = sampling
        delay, jitter = (0.5 / rate, 1 / (rate * math.sqrt(12))) if mode == "hold" else (1 / rate, 0)
        header += ",reading_delay_s,reading_time_jitter_s"
        tail = ",%.6g,%.6g" % (delay, jitter)
    lines = [header]
    for t, row in zip(run["t"], run[key]):
        lines.append("%.6f," % t + ",".join("" if math.isnan(v) else "%.10g" % v for v in row) +
                     tail)
    return "\n".join(lines) + "\n"


def truth_text(run):
    """simulator.cc SimulatedTruthCsv: t %.6f, pose %.12g, the fault ids."""
    lines = ["t,x,y,heading_deg,fault"]
    for t, x, y, h, f in zip(run["t"], run["x"], run["y"], run["heading_deg"], run["fault"]):
        lines.append("%.6f,%.12g,%.12g,%.12g,%s" % (t, x, y, h, f))
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("args, kwargs, sampling", [
    (["--maneuver=crosscut", "--seed=7", "--fault=jump:T2:20:0.5,dropout:T4:30:0:35"],
     dict(maneuver="crosscut", seed=7, faults=["jump:T2:20:0.5", "dropout:T4:30:0:35"]),
     ("hold", 5.0)),
    (["--maneuver=advance", "--seed=3", "--rate_hz=10", "--transducer=appendix",
      "--adc=on", "--adc_noise_lsb=0.5", "--sampling=latency"],
     dict(maneuver="advance", seed=3, rate_hz=10.0, transducer="appendix", adc=True,
          adc_noise_lsb=0.5, sampling="latency"), ("latency", 10.0)),
    (["--maneuver=advance", "--errors=none", "--transducer_noise_pct_fs=0.03", "--seed=9"],
     dict(maneuver="advance", errors="none", transducer_noise_pct_fs=0.03, seed=9), None),
])
def test_simulate_equals_the_app(tmp_path, nominal, args, kwargs, sampling):
    r, t = tmp_path / "r.csv", tmp_path / "t.csv"
    v = tmp_path / "v.csv"
    run_app("wirepose_simulate", f"--layout={NOMINAL}", f"--readings={r}", f"--truth={t}",
            *args)
    run_app("wirepose_simulate", f"--layout={NOMINAL}", f"--readings={v}",
            f"--truth={tmp_path / 't2.csv'}", "--volts", *args)
    run = wirepose.simulate(nominal, **kwargs)
    assert readings_text(nominal, run, "readings", sampling) == r.read_text()
    assert readings_text(nominal, run, "volts", sampling) == v.read_text()
    assert truth_text(run) == t.read_text()


def test_simulate_a_poses_maneuver_as_path_and_dict(tmp_path, nominal):
    poses = tmp_path / "poses.csv"
    poses.write_text("t,x,y,heading_deg\n0,12,0,0\n10,14,1,10\n20,15,-1,20\n")
    from_path = wirepose.simulate(nominal, str(poses), 2.0, 5)
    from_dict = wirepose.simulate(nominal, {"t": [0, 10, 20], "x": [12, 14, 15],
                                            "y": [0, 1, -1], "heading_deg": [0, 10, 20]}, 2.0, 5)
    r = tmp_path / "r.csv"
    run_app("wirepose_simulate", f"--layout={NOMINAL}", f"--maneuver={poses}", "--rate_hz=2",
            "--seed=5", f"--readings={r}", f"--truth={tmp_path / 't.csv'}")
    assert readings_text(nominal, from_path, "readings", ("hold", 2.0)) == r.read_text()
    np.testing.assert_array_equal(from_path["readings"], from_dict["readings"])
    np.testing.assert_array_equal(from_path["t"], np.arange(0, 20.5, 0.5))


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(rate_hz=0.0), ValueError, r"rate_hz must be a number in \(0, 1e6\]"),
    (dict(rate_hz=float("nan")), ValueError, "rate_hz"),
    (dict(errors="some"), ValueError, "expected 'paper' or 'none'"),
    (dict(faults="melt:T1:1:1"), ValueError, "faults: "),
    (dict(faults="jump:T9:1:1"), ValueError, "T9"),
    (dict(faults=[3]), TypeError, "faults"),
    (dict(maneuver="sideways"), FileNotFoundError, "not advance or crosscut"),
    (dict(maneuver={"t": [0, 1], "x": [1, 2], "y": [0, 0]}), ValueError, "heading_deg"),
    (dict(maneuver={"t": [0, 0], "x": [1, 2], "y": [0, 0], "heading_deg": [0, 0]}),
     ValueError, "increase"),
    (dict(maneuver=3), TypeError, "maneuver"),
    (dict(adc=False, adc_noise_lsb=0.3), ValueError, "A/D arguments given with the A/D off"),
    (dict(linearity_pct_fs=200), ValueError, "linearity_pct_fs"),
    (dict(rate_hz=1e6, maneuver="crosscut"), ValueError, "at most 1e7"),
])
def test_simulate_bad_arguments(nominal, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        wirepose.simulate(nominal, **kwargs)


def test_calibrate_bench_equals_the_app(tmp_path, nominal):
    out = tmp_path / "bench.json"
    merged = tmp_path / "merged.json"
    nominal.save(tmp_path / "layout.json")
    p = run_app("wirepose_calibrate", f"--bench={APPENDIX_A}", f"--out={out}",
                "--bench_step_travel=3:375", f"--merge_into={tmp_path / 'layout.json'}",
                f"--merged_out={merged}", "--map=1:T1,2:T2,3:T3,4:T4")
    cal = wirepose.calibrate_bench(APPENDIX_A, step_travel={3: 375.0}, merge_into=nominal,
                                   map={"1": "T1", "2": "T2", "3": "T3", "4": "T4"})
    assert cal["json"] == out.read_text()
    assert p.stdout.startswith(cal["table"])
    assert cal["layout"].to_json() == merged.read_text()
    assert json.loads(cal["json"])["pooled"]["slope_v_per_unit"] == cal["pooled"]["slope_v_per_unit"]
    assert [line["id"] for line in cal["transducers"]] == ["1", "2", "3", "4", "5"]
    # The same through the dispatcher, with the text forms of the arguments.
    again = wirepose.calibrate(bench=APPENDIX_A, step_travel="3:375")
    assert again["json"] == cal["json"]
    # Without the override appendix A's misprint shows as a warning and a hint.
    plain = wirepose.calibrate_bench(APPENDIX_A)
    assert plain["warnings"] and plain["implied_step_travel"] == {3: 375.0}


def test_calibrate_bench_bad_arguments(tmp_path, nominal):
    with pytest.raises(FileNotFoundError):
        wirepose.calibrate_bench(tmp_path / "none.csv")
    with pytest.raises(ValueError, match="step_travel"):
        wirepose.calibrate_bench(APPENDIX_A, step_travel="3-375")
    with pytest.raises(ValueError, match="map needs merge_into"):
        wirepose.calibrate_bench(APPENDIX_A, map="1:T1")
    with pytest.raises(ValueError, match="calibrate: give either"):
        wirepose.calibrate()


@pytest.fixture
def crosscut_run(tmp_path, nominal):
    r, t = tmp_path / "r.csv", tmp_path / "t.csv"
    run_app("wirepose_simulate", f"--layout={NOMINAL}", "--maneuver=crosscut", "--seed=4",
            "--errors=none", "--transducer_noise_pct_fs=0.03", f"--readings={r}", f"--truth={t}")
    initial = nominal.copy()
    initial.zero_length = [0.3] * 4
    initial.save(tmp_path / "init.json")
    return r, t, initial


def test_apply_transducer_priors_equals_the_app(tmp_path, crosscut_run):
    r, t, initial = crosscut_run
    # Elsewhere: the zero lengths calibrated on the whole crosscut.
    run_app("wirepose_calibrate", f"--layout={tmp_path / 'init.json'}", f"--readings={r}",
            f"--truth={t}", "--solve=zero_length", f"--out={tmp_path / 'cal.json'}")
    elsewhere = wirepose.Layout.from_json((tmp_path / "cal.json").read_text())
    res = wirepose.apply_transducer_priors(elsewhere, initial)
    assert (res["zero_length_priors"], res["scale_priors"], res["values_only"]) == (4, 0, 4)
    # The std devs: the covariance diagonal's square roots times the inflation,
    # sqrt of the largest eigenvalue of the zero lengths' correlation matrix.
    cal = json.loads((tmp_path / "cal.json").read_text())
    names = cal["calibration_covariance"]["parameters"]
    cov = np.array(cal["calibration_covariance"]["matrix"])
    rows = [names.index("transducers[%s].zero_length" % i) for i in initial.transducer_ids]
    block = cov[np.ix_(rows, rows)]
    sd = np.sqrt(np.diag(block))
    inflation = math.sqrt(np.linalg.eigvalsh(block / np.outer(sd, sd)).max())
    assert res["inflation"] == pytest.approx(inflation, rel=1e-9)
    got = json.loads(res["layout"].to_json())["transducers"]
    for k, tr in enumerate(got):
        assert tr["zero_length"] == cal["transducers"][k]["zero_length"]
        assert tr["zero_length_sigma"] == pytest.approx(inflation * sd[k], rel=1e-9)
    assert list(initial.zero_length) == [0.3] * 4  # the layout given is not changed
    # Calibrating from it gives what the app gives with --transducer_priors.
    out = run_app("wirepose_calibrate", f"--layout={tmp_path / 'init.json'}", f"--readings={r}",
                  f"--truth={t}", f"--transducer_priors={tmp_path / 'cal.json'}",
                  "--solve=zero_length", f"--out={tmp_path / 'cal2.json'}")
    assert res["summary"] in out.stdout
    py_cal = wirepose.calibrate_geometry(res["layout"], str(r), truth=str(t), solve="zero_length")
    assert py_cal["layout"].to_json() == (tmp_path / "cal2.json").read_text()
    assert wirepose.apply_transducer_priors(elsewhere, initial, terms="scale")["summary"] == (
        "0 zero lengths and 0 scales with priors (std devs x 1.000 for their correlation), "
        "4 values without")
    with pytest.raises(ValueError, match="transducer prior terms: 'anchors'"):
        wirepose.apply_transducer_priors(elsewhere, initial, terms="anchors")
    uwb = wirepose.load_layout(UWB)
    with pytest.raises(ValueError, match="units m, the layout's are ft"):
        wirepose.apply_transducer_priors(uwb, initial)


def test_calibrate_geometry_with_truth_equals_the_app(tmp_path, crosscut_run):
    r, t, initial = crosscut_run
    # The crosscut hardly tells an anchor's x from the zero lengths: their std
    # devs are beyond the default limit (3 reading sigmas), both refuse it...
    with pytest.raises(RuntimeError, match="not_identifiable.*standard deviations above"):
        wirepose.calibrate_geometry(initial, str(r), truth=str(t), solve="zero_length,anchors")
    # ... and with the limit lifted both give the same numbers.
    run_app("wirepose_calibrate", f"--layout={tmp_path / 'init.json'}", f"--readings={r}",
            f"--truth={t}", "--solve=zero_length,anchors", f"--out={tmp_path / 'cal.json'}",
            f"--report_json={tmp_path / 'rep.json'}", "--max_std_dev_sigmas=1000")
    res = wirepose.calibrate_geometry(initial, str(r), truth=str(t), solve="zero_length,anchors",
                                      max_std_dev_sigmas=1000)
    assert res["layout"].to_json() == (tmp_path / "cal.json").read_text()
    assert res["json"] == (tmp_path / "rep.json").read_text()
    # The zero lengths come back to the truth (0) from 0.3 ft off (within 3 sigma;
    # solved with the anchors, their sigma is ~0.08 ft here).
    zl = {p["name"]: p for p in res["parameters"] if p["name"].endswith("zero_length")}
    assert len(zl) == 4
    for p in zl.values():
        assert abs(p["value"]) < 3 * p["std_dev"] and 0 < p["std_dev"] < 0.3
    # Arrays instead of files: the same numbers.
    rows = np.genfromtxt(r, delimiter=",", names=True)
    truth = np.genfromtxt(t, delimiter=",", names=True, dtype=None, encoding="utf-8")
    values = np.column_stack([rows[k] for k in initial.transducer_ids])
    res2 = wirepose.calibrate_geometry(
        initial, values, t=rows["t"], solve="zero_length,anchors", max_std_dev_sigmas=1000,
        truth={k: truth[k] for k in ("t", "x", "y", "heading_deg")})
    assert res2["layout"].to_json() == res["layout"].to_json()


def test_self_calibration_equals_the_app_and_refusal_raises(tmp_path, crosscut_run):
    r, t, initial = crosscut_run
    run_app("wirepose_calibrate", f"--layout={tmp_path / 'init.json'}", f"--readings={r}",
            "--solve=zero_length", "--initial_pose=14,0,0", f"--out={tmp_path / 'cal.json'}",
            f"--poses_out={tmp_path / 'poses.csv'}", "--max_std_dev_sigmas=1000")
    res = wirepose.calibrate(layout=initial, readings=str(r), solve="zero_length",
                             initial_pose=(14, 0, 0), max_std_dev_sigmas=1000)
    assert res["layout"].to_json() == (tmp_path / "cal.json").read_text()
    poses = np.genfromtxt(tmp_path / "poses.csv", delimiter=",", names=True)
    np.testing.assert_allclose(poses["x"], res["poses"][:, 0], rtol=1e-9)
    np.testing.assert_allclose(res["pose_times"], poses["t"], rtol=1e-9)
    # Every row at one pose cannot identify anchors and attachments.
    rows = np.genfromtxt(r, delimiter=",", names=True)
    first = np.array([rows[k][0] for k in initial.transducer_ids])
    with pytest.raises(RuntimeError, match="not_identifiable.*A2"):
        wirepose.calibrate_geometry(initial, np.tile(first, (60, 1)), t=np.arange(60.0),
                                    solve="anchors,attachments")
    with pytest.raises(ValueError, match="unknown parameter group 'wheels'"):
        wirepose.calibrate_geometry(initial, str(r), solve="wheels")
    with pytest.raises(ValueError, match="t: required"):
        wirepose.calibrate_geometry(initial, np.tile(first, (3, 1)))
    with pytest.raises(ValueError, match=r"expected shape \(3, 4\)"):
        wirepose.calibrate_geometry(initial, np.zeros((3, 2)), t=[0, 1, 2])


def test_design_layout_equals_the_app(tmp_path):
    out = tmp_path / "L.json"
    args = ["--seed=3", "--max_evals=300", "--search_poses=8", "--dense_poses=60",
            "--mc_draws=5", "--estimator_draws=0"]
    # 300 evaluations miss the targets: exit status 2, the layout still written.
    p = run_app("wirepose_layout", f"--problem={PROBLEM}", f"--out={out}", "--progress=false",
                *args, check=False)
    assert p.returncode in (0, 2), p.stderr
    assert (p.returncode == 2) == ("target missed" in p.stderr), p.stderr
    res = wirepose.design_layout(PROBLEM, seed=3, max_evals=300, search_poses=8,
                                 dense_poses=60, mc_draws=5, estimator_draws=0, report=True)
    assert res["layout"].to_json() == out.read_text()
    assert res["units"] == "ft"
    last = "worst_position_ft=%.4f worst_heading_deg=%.4f" % (res["worst_position"],
                                                               res["worst_heading_deg"])
    assert p.stdout.splitlines()[-1] == last
    mc = p.stdout.splitlines()[-2]
    assert "measured_position_ft=%.4f" % res["verify"]["gauss_newton"]["mc_position_2sigma"] in mc
    assert res["svg"].startswith("<svg") or "<svg" in res["svg"][:200]
    # A dict problem (the file's JSON) gives the same layout.
    with open(PROBLEM) as f:
        problem = json.load(f)
    res2 = wirepose.design_layout(problem, seed=3, max_evals=300, search_poses=8,
                                  dense_poses=60, verify=False,
                                  base_dir=os.path.dirname(PROBLEM))
    assert res2["layout"].to_json() == res["layout"].to_json() and res2["verify"] is None


def test_design_layout_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="max_evals must be >= 10"):
        wirepose.design_layout(PROBLEM, max_evals=5)
    with pytest.raises(ValueError, match="<dict>"):
        wirepose.design_layout({"name": "x"})
    with pytest.raises(FileNotFoundError):
        wirepose.design_layout(tmp_path / "none.json")
    with pytest.raises(TypeError, match="problem"):
        wirepose.design_layout(3)
