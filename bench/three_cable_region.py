#!/usr/bin/env python3
"""Where three cables fix the pose within IC 9254's budget: an independent check.

Issue 15's case: on the nominal layout's crosscut T3 is excluded at 15 s and
T1, T2, T4 carry the pose. This recomputes, with no wirepose code (plain
Python, the layout's JSON and the simulator's truth CSV), the Cramer-Rao bound
of those three cables at each true pose - the information J^T J / sigma^2 of
the 3-D cable lengths in (x, y, heading), the attachments and anchors at their
heights - and counts the rows where its 2-sigma position bound (2 sqrt of the
largest eigenvalue of the xy block) is at most 0.25 ft and its 2-sigma heading
at most 3 deg: the region where three cables can support a trusted pose.

    build/bin/wirepose_simulate --layout=data/layouts/ic9254_nominal.json \\
        --maneuver=crosscut --truth=/tmp/cc_truth.csv --readings=/tmp/cc.csv
    bench/three_cable_region.py data/layouts/ic9254_nominal.json /tmp/cc_truth.csv \\
        --cables=T1,T2,T4 --onset=15
"""
import argparse
import csv
import json
import math
import sys


def inverse3(m):
    (a, b, c), (d, e, f), (g, h, i) = m
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if abs(det) < 1e-300:
        return None
    return [[(e * i - f * h) / det, (c * h - b * i) / det, (b * f - c * e) / det],
            [(f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det],
            [(d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det]]


def bounds(layout, cables, x, y, heading):
    """2-sigma position (largest eigenvalue of the xy block) and heading (rad)."""
    anchors = {a["id"]: a["xyz"] for a in layout["anchors"]}
    attachments = {m["id"]: m["xyz"] for m in layout["attachments"]}
    c, s = math.cos(heading), math.sin(heading)
    info = [[0.0] * 3 for _ in range(3)]
    for t in cables:
        a, b = anchors[t["anchor"]], attachments[t["attachment"]]
        p = (x + c * b[0] - s * b[1], y + s * b[0] + c * b[1], b[2])
        d = [p[k] - a[k] for k in range(3)]
        length = math.sqrt(sum(v * v for v in d))
        u = [v / length for v in d]
        dp_dh = (-s * b[0] - c * b[1], c * b[0] - s * b[1])
        row = [u[0], u[1], u[0] * dp_dh[0] + u[1] * dp_dh[1]]
        w = 1.0 / (t["sigma"] ** 2)
        for i in range(3):
            for j in range(3):
                info[i][j] += w * row[i] * row[j]
    cov = inverse3(info)
    if cov is None:
        return math.inf, math.inf
    pxx, pxy, pyy = cov[0][0], cov[0][1], cov[1][1]
    lam = (pxx + pyy) / 2 + math.sqrt(((pxx - pyy) / 2) ** 2 + pxy * pxy)
    return 2 * math.sqrt(max(lam, 0.0)), 2 * math.sqrt(max(cov[2][2], 0.0))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("layout")
    ap.add_argument("truth", help="truth CSV (t,x,y,heading_deg,...)")
    ap.add_argument("--cables", default="T1,T2,T4", help="the cables left")
    ap.add_argument("--onset", type=float, default=15.0,
                    help="time (s) the others are lost; before it every row counts as supported")
    ap.add_argument("--position_ft", type=float, default=0.25)
    ap.add_argument("--heading_deg", type=float, default=3.0)
    args = ap.parse_args()
    layout = json.load(open(args.layout))
    if layout.get("units", "ft") != "ft":
        sys.exit("three_cable_region.py: the layout must be in ft")
    wanted = args.cables.split(",")
    cables = [t for t in layout["transducers"] if t["id"] in wanted]
    if len(cables) != len(wanted):
        sys.exit("three_cable_region.py: unknown cable in --cables")
    rows = list(csv.DictReader(open(args.truth)))
    region = 0
    last = None
    for r in rows:
        t = float(r["t"])
        if t < args.onset:
            region += 1
            continue
        p, h = bounds(layout, cables, float(r["x"]), float(r["y"]),
                      math.radians(float(r["heading_deg"])))
        if p <= args.position_ft and h <= math.radians(args.heading_deg):
            region += 1
            last = (t, float(r["heading_deg"]), p, math.degrees(h))
    print("rows=%d region=%d region_pct=%.1f" % (len(rows), region, 100.0 * region / len(rows)))
    if last:
        print("last row in the region: t %.1f s, heading %.1f deg, 2 sigma %.3f ft and %.2f deg"
              % last)


if __name__ == "__main__":
    main()
