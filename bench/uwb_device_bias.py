#!/usr/bin/python3
"""Exploratory (issue 11): a UWB range bias model per device, not per pair.

A two-way range's bias is the sum of both radios' antenna delays, and its
distance-dependent part is taken here as the sum of a term per radio too:
    range - distance = a_anchor + t_tag + (s_anchor + s_tag) * distance
(8 + 3 offsets and 8 + 3 scales, one gauge each left to least squares)
instead of a zero length and a scale per anchor-tag pair (24 + 24).

Two stages, offline: scripts/realdata's calibrated layout gives the geometry
(anchors, tags, the tags' height); this script fits the bias model on the
same calibration rows against the truth, chooses among the models by blocked
cross-validation over 5 time blocks of those rows only, and writes a layout
with each pair's zero_length and scale from the chosen model (no calibration
covariance: it belonged to the other parameters). Then estimate and score as
scripts/realdata does (docs/REAL_DATA.md, "A bias model per device").

  bench/uwb_device_bias.py CALIBRATED.json READINGS.csv TRUTH.csv CAL_SPEC OUT.json
CAL_SPEC as scripts/realdata's --calibrate_on: first30, first30,xgt:0.3, ...
READINGS / TRUTH: wirepose_uwb_convert's output for the whole run.
"""
import json
import sys

import numpy as np

MODELS = ("pair", "pair_scale", "device", "device_scale")


def cal_rows(truth, spec):
    n = len(truth)
    window = 30
    conds = []
    for item in spec.split(","):
        if item.startswith("first"):
            window = int(item[5:])
        else:
            conds.append(item)
    rows = np.arange(n * window // 100)
    keep = np.ones(len(rows), bool)
    for c in conds:
        kind, value = c.split(":")
        v = float(value)
        col = truth[rows, 1] if kind[0] == "x" else truth[rows, 2]
        keep &= (col > v) if kind[1:] == "gt" else (col < v)
    return rows[keep]


def distances(layout, truth, rows):
    anchors = {a["id"]: np.array(a["xyz"]) for a in layout["anchors"]}
    tags = {t["id"]: np.array(t["xyz"]) for t in layout["attachments"]}
    x, y, h = truth[rows, 1], truth[rows, 2], np.radians(truth[rows, 3])
    d = np.zeros((len(rows), len(layout["transducers"])))
    for j, t in enumerate(layout["transducers"]):
        a, b = anchors[t["anchor"]], tags[t["attachment"]]
        px = x + np.cos(h) * b[0] - np.sin(h) * b[1]
        py = y + np.sin(h) * b[0] + np.cos(h) * b[1]
        d[:, j] = np.sqrt((px - a[0]) ** 2 + (py - a[1]) ** 2 + (b[2] - a[2]) ** 2)
    return d


def columns(layout, model, d):
    """Design matrix blocks, one per pair: (rows, parameters)."""
    anchors = sorted({t["anchor"] for t in layout["transducers"]})
    tags = sorted({t["attachment"] for t in layout["transducers"]})
    na, nt, m = len(anchors), len(tags), len(layout["transducers"])
    blocks = []
    for j, t in enumerate(layout["transducers"]):
        i, k, dj = anchors.index(t["anchor"]), tags.index(t["attachment"]), d[:, j]
        n = len(dj)
        if model.startswith("pair"):
            off = np.zeros((n, m))
            off[:, j] = 1
        else:
            off = np.zeros((n, na + nt))
            off[:, i] = 1
            off[:, na + k] = 1
        parts = [off]
        if model == "pair_scale":
            sc = np.zeros((n, m))
            sc[:, j] = dj
            parts.append(sc)
        if model == "device_scale":
            sc = np.zeros((n, na + nt))
            sc[:, i] = dj
            sc[:, na + k] = dj
            parts.append(sc)
        blocks.append(np.hstack(parts))
    return blocks


def fit(layout, model, d, bias):
    blocks = columns(layout, model, d)
    xs, ys = [], []
    for j, b in enumerate(blocks):
        ok = np.isfinite(bias[:, j])
        xs.append(b[ok])
        ys.append(bias[ok, j])
    x, y = np.vstack(xs), np.concatenate(ys)
    keep = np.abs(y - np.median(y)) < 0.5  # the dataset's outliers (multipath) left out
    beta = np.linalg.lstsq(x[keep], y[keep], rcond=None)[0]
    return beta, np.std(y[keep] - x[keep] @ beta)


def predict(layout, model, beta, d):
    return np.stack([b @ beta for b in columns(layout, model, d)], axis=1)


def main():
    calibrated, readings_csv, truth_csv, spec, out = sys.argv[1:6]
    layout = json.load(open(calibrated))
    readings = np.genfromtxt(readings_csv, delimiter=",", skip_header=1)
    truth = np.genfromtxt(truth_csv, delimiter=",", skip_header=1)
    rows = cal_rows(truth, spec)
    d = distances(layout, truth, rows)
    bias = readings[rows, 1:] - d
    blocks = np.array_split(np.arange(len(rows)), 5)
    scores = {}
    for model in MODELS:
        rms = []
        for q in range(5):
            train = np.concatenate([blocks[p] for p in range(5) if p != q])
            beta, _ = fit(layout, model, d[train], bias[train])
            r = bias[blocks[q]] - predict(layout, model, beta, d[blocks[q]])
            r = r[np.isfinite(r)]
            r = r[np.abs(r) < 0.3]
            rms.append(np.sqrt(np.mean(r ** 2)))
        scores[model] = float(np.mean(rms))
        print(f"uwb_device_bias: {model:13s} held-out block RMS {scores[model]:.4f} m")
    chosen = min(scores, key=scores.get)
    beta, sigma = fit(layout, chosen, d, bias)
    print(f"uwb_device_bias: chosen {chosen} ({len(rows)} calibration rows, sigma {sigma:.4f} m)")
    blocks = columns(layout, chosen, np.ones((1, len(layout["transducers"]))))
    for j, t in enumerate(layout["transducers"]):
        # range - d = off + k d with reading = (d - zero_length) / scale:
        # scale = 1 / (1 + k), zero_length = -off * scale.
        if chosen.endswith("scale"):
            half = len(beta) // 2
            off = float(blocks[j][0, :half] @ beta[:half])
            k = float(blocks[j][0, half:] @ beta[half:])
        else:
            off, k = float(blocks[j][0] @ beta), 0.0
        t["scale"] = 1.0 / (1.0 + k)
        t["zero_length"] = -off * t["scale"]
        t["sigma"] = float(sigma)
    layout.pop("calibration_covariance", None)
    json.dump(layout, open(out, "w"), indent=1)


if __name__ == "__main__":
    main()
