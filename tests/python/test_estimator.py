"""PoseEstimator and Layout from Python: pose -> cable lengths -> pose, the
report's contents, options by keyword, and bad input (wrong shapes, NaN,
wrong dtypes) turned into exceptions or 'invalid' reports, never a crash."""
import math
import pickle

import numpy as np
import pytest

import wirepose
from conftest import NOMINAL


def readings_at(layout, x, y, heading_rad):
    """Exact readings of a pose from the layout's arrays (FORMATS.md: an
    attachment b at (x, y) + R b, distance = zero_length + scale * reading),
    computed here independently of the library's cable model."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    out = []
    for i in range(layout.num_transducers):
        a = layout.anchors[layout.transducer_anchor[i]]
        b = layout.attachments[layout.transducer_attachment[i]]
        p = np.array([x + c * b[0] - s * b[1], y + s * b[0] + c * b[1], b[2]])
        d = np.linalg.norm(a - p)
        out.append((d - layout.zero_length[i]) / layout.scale[i])
    return np.array(out)


def test_layout_arrays_are_the_file(nominal):
    assert nominal.units == "ft"
    assert nominal.anchor_ids == ["A1", "A2"]
    np.testing.assert_array_equal(nominal.anchors, [[0, -4, 4], [0, 4, 4]])
    np.testing.assert_array_equal(nominal.attachments, [[0, 4, 3.5], [0, -4, 3.5]])
    assert nominal.transducer_ids == ["T1", "T2", "T3", "T4"]
    np.testing.assert_array_equal(nominal.transducer_anchor, [0, 0, 1, 1])
    np.testing.assert_array_equal(nominal.transducer_attachment, [0, 1, 0, 1])
    np.testing.assert_array_equal(nominal.sigma, [0.0208] * 4)
    np.testing.assert_array_equal(nominal.calibration[0], [0.0346, 0.155364])


def test_pose_to_lengths_to_pose(nominal):
    est = wirepose.PoseEstimator(nominal)
    poses = [(14.0 + 0.05 * k, -0.02 * k, math.radians(0.3 * k)) for k in range(40)]
    for k, (x, y, h) in enumerate(poses):
        r = est.update(0.2 * k, readings_at(nominal, x, y, h))
        assert r.status == "ok", r.message
        np.testing.assert_allclose(r.pose, [x, y, h], atol=1e-7)
        np.testing.assert_allclose(r.residuals, 0.0, atol=1e-7)
        assert r.used.all() and r.reasons == [""] * 4 and r.excluded == []
        assert r.num_used == 4 and r.dof == 1
    cov = r.covariance
    assert cov.shape == (3, 3)
    np.testing.assert_allclose(cov, cov.T)
    assert np.all(np.linalg.eigvalsh(cov) > 0)
    np.testing.assert_allclose(r.sigmas, np.sqrt(np.diag(cov)))
    assert r.hpl > 0 and math.isfinite(r.hpl)
    assert r.heading_pl_deg == pytest.approx(math.degrees(r.heading_pl_rad))


def test_layout_built_in_code_estimates_like_the_file(nominal):
    layout = wirepose.Layout(name="ic9254-nominal", units="ft")
    for pid, xyz in zip(nominal.anchor_ids, nominal.anchors):
        layout.add_anchor(pid, xyz)
    for pid, xyz in zip(nominal.attachment_ids, nominal.attachments):
        layout.add_attachment(pid, xyz)
    for i, tid in enumerate(nominal.transducer_ids):
        layout.add_transducer(tid, nominal.anchor_ids[nominal.transducer_anchor[i]],
                              nominal.attachment_ids[nominal.transducer_attachment[i]],
                              range=62.5, sigma=0.0208,
                              calibration=tuple(nominal.calibration[i]))
    assert layout.footprint is None
    layout.footprint = nominal.footprint  # SCENARIO.md's body
    assert layout.footprint == ((0.0, 34.0), (-5.5, 5.5))
    bad = layout.copy()
    with pytest.raises(ValueError, match="footprint"):
        bad.footprint = ((0.0, 34.0),)
    bad.footprint = ((34.0, 0.0), (-5.5, 5.5))
    with pytest.raises(ValueError, match="footprint: x and y"):
        bad.validate()
    bad.footprint = ((0.0, math.inf), (-5.5, 5.5))
    with pytest.raises(ValueError, match="footprint"):
        bad.validate()
    layout.validate()
    assert layout == nominal and layout.to_json() == nominal.to_json()
    run = wirepose.simulate(nominal, "advance", 5.0, 2)
    a = wirepose.estimate(layout, run["t"], run["readings"])
    b = wirepose.estimate(nominal, run["t"], run["readings"])
    np.testing.assert_array_equal(a["x"], b["x"])


def test_layout_save_load_dict_pickle_round_trip(nominal, tmp_path):
    changed = nominal.copy()
    changed.anchors = changed.anchors + [[0.5, 0, 0], [0.25, 0, 0]]
    changed.sigma = [0.01, 0.02, 0.03, 0.04]
    changed.calibration = np.array([[np.nan, np.nan]] + [[0.1, 0.2]] * 3)
    assert nominal.anchors[0, 0] == 0.0  # a copy, not a view
    path = tmp_path / "l.json"
    changed.save(path)
    back = wirepose.load_layout(str(path))
    assert back == changed and back != nominal
    np.testing.assert_array_equal(back.sigma, [0.01, 0.02, 0.03, 0.04])
    assert np.isnan(back.calibration[0]).all()
    assert wirepose.Layout.from_dict(changed.to_dict()) == changed
    assert pickle.loads(pickle.dumps(changed)) == changed


def test_layout_errors_are_exceptions(nominal, tmp_path):
    with pytest.raises(FileNotFoundError, match="cannot open"):
        wirepose.load_layout(tmp_path / "none.json")
    d = nominal.to_dict()
    del d["transducers"][0]["sigma"]
    with pytest.raises(ValueError, match=r"<dict>: transducers\[0\]"):
        wirepose.Layout.from_dict(d)
    with pytest.raises(ValueError, match="anchors: expected shape \\(2, 3\\)"):
        nominal.anchors = np.zeros((3, 3))
    with pytest.raises(TypeError, match="dtype"):
        nominal.sigma = ["a", "b", "c", "d"]
    with pytest.raises(ValueError, match="units"):
        wirepose.Layout(units="yards")
    bad = nominal.copy()
    bad.sigma = [0.02, -1, 0.02, 0.02]
    with pytest.raises(ValueError, match="sigma"):
        bad.validate()
    with pytest.raises(ValueError, match="sigma"):
        wirepose.PoseEstimator(bad)
    with pytest.raises(ValueError, match="sigma"):
        bad.save(tmp_path / "bad.json")
    assert not (tmp_path / "bad.json").exists()
    empty = wirepose.Layout()
    with pytest.raises(ValueError, match="no anchor 'A9'"):
        empty.add_transducer("T1", "A9", "M1", range=1, sigma=1)


def test_options_by_keyword(nominal):
    est = wirepose.PoseEstimator(nominal, max_gap_s=2.5, check_rate=False, loss="cauchy",
                                 recovery_samples=np.int64(3), machine_side_local=(0.0, 1.0))
    o = est.options
    assert o["max_gap_s"] == 2.5 and o["check_rate"] is False and o["loss"] == "cauchy"
    assert o["recovery_samples"] == 3 and o["machine_side_local"] == (0.0, 1.0)
    table = wirepose.estimator_options()
    assert [row["name"] for row in table] == list(o.keys())
    defaults = wirepose.PoseEstimator(nominal).options
    assert {r["name"]: r["default"] for r in table} == defaults
    # Every option accepted back at its default value.
    assert wirepose.PoseEstimator(nominal, **defaults).options == defaults


@pytest.mark.parametrize("kwargs, exc, match", [
    ({"max_gp_s": 1.0}, ValueError, 'unknown \\(did you mean "max_gap_s"\\?\\)'),
    ({"max_gap_s": 0.0}, ValueError, "max_gap_s must be > 0"),
    ({"false_alarm_probability": 0.9}, ValueError, "false_alarm_probability must be in"),
    ({"recovery_samples": 2.5}, ValueError, "expected an integer"),
    ({"check_rate": 1}, ValueError, "expected true or false"),
    ({"loss": "l2"}, ValueError, "expected none, huber or cauchy"),
    ({"max_gap_s": float("nan")}, ValueError, "NaN is not a value"),
    ({"max_gap_s": None}, TypeError, "NoneType is not a number"),
    ({"machine_side_local": (1.0, 2.0, 3.0)}, TypeError, "tuple is not a number"),
])
def test_bad_options_are_refused_with_their_name(nominal, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        wirepose.PoseEstimator(nominal, **kwargs)
    with pytest.raises(exc, match=match):
        wirepose.estimate(nominal, [0.0], [[1.0, 2.0, 3.0, 4.0]], **kwargs)


def test_update_bad_input(nominal):
    est = wirepose.PoseEstimator(nominal)
    good = readings_at(nominal, 14.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="readings: 3 values for 4 transducers"):
        est.update(0.0, good[:3])
    with pytest.raises(ValueError, match="2-D"):
        est.update(0.0, good.reshape(2, 2))
    with pytest.raises(TypeError, match="dtype <U"):
        est.update(0.0, ["1", "2", "3", "4"])
    with pytest.raises(TypeError, match="dtype complex"):
        est.update(0.0, good.astype(complex))
    with pytest.raises(TypeError):
        est.update("now", good)
    # Accepted conversions: lists, float32, integers, strided views.
    assert est.update(0.0, list(good)).status == "ok"
    assert est.update(0.2, good.astype(np.float32)).status in ("ok", "excluded")
    assert est.update(0.4, np.repeat(good, 2)[::2]).status == "ok"
    # NaN readings are missing; too many missing: invalid, pose NaN.
    r = est.update(0.6, [good[0], np.nan, good[2], good[3]])
    assert r.reasons[1] == "missing" and r.status == "excluded" and r.excluded == ["T2"]
    r = est.update(0.8, [np.nan] * 4)
    assert r.status == "invalid" and np.isnan(r.pose).all() and np.isnan(r.covariance).all()
    # A NaN or backwards time: an invalid report, the state kept.
    assert est.update(float("nan"), good).status == "invalid"
    assert est.update(0.1, good).status == "invalid"
    assert est.update(1.0, good).status == "ok"
    est.reset()
    assert est.update(0.0, good).status == "ok"  # time may start again after reset


def test_estimate_bad_input(nominal):
    t = np.arange(5) * 0.2
    r = np.tile(readings_at(nominal, 14.0, 0.0, 0.0), (5, 1))
    with pytest.raises(ValueError, match=r"expected shape \(5, 4\)"):
        wirepose.estimate(nominal, t, r[:, :3])
    with pytest.raises(ValueError, match=r"expected shape \(4, 4\)"):
        wirepose.estimate(nominal, t[:4], r)
    with pytest.raises(ValueError, match="2-D"):
        wirepose.estimate(nominal, t, r[0])
    with pytest.raises(ValueError, match=r"t\[2\] = nan: time is not a finite number"):
        wirepose.estimate(nominal, [0, 0.2, np.nan, 0.6, 0.8], r)
    with pytest.raises(ValueError, match=r"t\[3\]: time goes backwards"):
        wirepose.estimate(nominal, [0, 0.2, 0.4, 0.3, 0.8], r)
    with pytest.raises(TypeError, match="dtype object"):
        wirepose.estimate(nominal, t, np.array([[None] * 4] * 5))
    with pytest.raises(ValueError, match="not an array of numbers"):
        wirepose.estimate(nominal, t, [[1, 2], [3]])
    no_cal = nominal.copy()
    no_cal.calibration = np.full((4, 2), np.nan)
    with pytest.raises(ValueError, match='transducer "T1" has no calibration'):
        wirepose.estimate(no_cal, t, r, volts=True)
    # NaN readings: missing, the rows still come back.
    r[2, :] = np.nan
    out = wirepose.estimate(nominal, t, r)
    assert list(out["status"]) == ["ok", "ok", "invalid", "ok", "ok"]
    assert np.isnan(out["x"][2]) and out["why_T1"][2] == "missing"


def test_help_is_readable():
    doc = wirepose.PoseEstimator.__doc__
    assert "update(t, readings)" in doc
    for row in wirepose.estimator_options():
        assert row["name"] + " (" + row["type"] in doc
    assert "dict of NumPy" in wirepose.estimate.__doc__
    import pydoc
    text = pydoc.render_doc(wirepose.PoseEstimator, renderer=pydoc.plaintext)
    assert "max_gap_s (double, default 1)" in text and "reset(" in text


def test_gil_is_released_during_estimate(nominal):
    # Two estimate calls in threads give the results of one call each.
    import threading
    run = wirepose.simulate(nominal, "crosscut", 5.0, 9)
    want = wirepose.estimate(nominal, run["t"], run["readings"])
    results = [None, None]

    def work(k):
        results[k] = wirepose.estimate(nominal, run["t"], run["readings"])

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for res in results:
        np.testing.assert_array_equal(res["x"], want["x"])


def test_type_stubs_name_everything_the_module_has():
    import ast
    import os
    stub_path = os.path.join(os.path.dirname(wirepose._wirepose.__file__), "_wirepose.pyi")
    with open(stub_path) as f:
        tree = ast.parse(f.read())
    stub_functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    stub_classes = {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}
    public = {n for n in dir(wirepose._wirepose) if not n.startswith("_")}
    assert stub_functions | set(stub_classes) == public
    for name, node in stub_classes.items():
        members = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
        members |= {n.target.id for n in node.body if isinstance(n, ast.AnnAssign)}
        cls = getattr(wirepose._wirepose, name)
        have = {m for m in vars(cls) if not m.startswith("_")}
        assert have - members == set(), (name, have - members)
        assert {m for m in members if not m.startswith("_")} - have == set(), name


def test_bearing_bias_pose_to_lengths_to_pose():
    """A tag's bearing bias (layout.h): set from NumPy, written to JSON and
    read back, and part of the estimator's model: readings computed here with
    the bias (c2 cos 2psi + s2 sin 2psi, psi the anchor's bearing in the
    machine frame) give the pose back; the same readings without it do not."""
    from conftest import UWB
    layout = wirepose.load_layout(UWB)
    np.testing.assert_array_equal(layout.bearing_biases, np.zeros((3, 2)))
    bias = np.array([[0.012, -0.032], [-0.013, 0.037], [0.027, -0.018]])
    layout.bearing_biases = bias
    np.testing.assert_array_equal(wirepose.Layout.from_json(layout.to_json()).bearing_biases, bias)
    with pytest.raises(ValueError, match="bearing_biases"):
        layout.bearing_biases = np.zeros((2, 2))
    x, y, h = 0.4, -0.7, math.radians(130)
    c, s = math.cos(h), math.sin(h)
    readings = []
    for i in range(layout.num_transducers):
        a = layout.anchors[layout.transducer_anchor[i]]
        k = layout.transducer_attachment[i]
        b = layout.attachments[k]
        p = np.array([x + c * b[0] - s * b[1], y + s * b[0] + c * b[1], b[2]])
        psi = math.atan2(a[1] - p[1], a[0] - p[0]) - h
        d = np.linalg.norm(a - p) + bias[k, 0] * math.cos(2 * psi) + bias[k, 1] * math.sin(2 * psi)
        readings.append((d - layout.zero_length[i]) / layout.scale[i])
    r = wirepose.PoseEstimator(layout).update(0.0, np.array(readings))
    assert r.status == "ok", r.message
    np.testing.assert_allclose(r.pose, [x, y, h], atol=1e-7)
    bare = wirepose.load_layout(UWB)
    r_bare = wirepose.PoseEstimator(bare).update(0.0, np.array(readings))
    # Without the bias the same readings have no exact pose: residuals of
    # centimetres (the biases are 2-4 cm) and a pose off the truth.
    assert np.abs(r_bare.residuals).max() > 0.01
    assert abs(r_bare.pose[2] - h) > 1e-4
