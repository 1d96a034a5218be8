#!/usr/bin/env python3
"""How well the seam floor model's height follows a machine on IC 9254's rolls.

The truth is simulator/seam.h's: the machine-frame origin (the rear centre) at
the height c0 of the least-squares plane through the floor under its 34 x 11 ft
footprint (1 ft grid), pitch from the plane's slope cu along the advance. The
floor model (estimator/internal/seam_attitude.cc, no cable view of z, exact
inclinometer) starts from the anchors' foot (z = 0, 10 ft behind the origin)
with the footprint's plane carried back to it, then follows the plane from
each sample's reference. Two choices of the point carried:
  origin: the reference is the origin (what the estimator does);
  centre: the reference is the footprint's centre (17 ft ahead), whose height
          the plane follows along a roll (tried in session 9, not kept).
A roll h(s) = A (sin(2 pi s / L + phase) - sin(phase)) with a 5 deg largest
slope, along the 40 ft advance (x 10 -> 50 ft), over 16 phases: the RMS height
error over the advance, and the reported sigma to compare (the floor prior at
the start, docs/ESTIMATOR.md "Seam": 0.15 m and half a 5 deg rise over 10 ft).

The second table starts from the true height (a surveyed start,
PoseEstimatorOptions::surveyed_start_height_m, without its error): the
centre's drift against the estimator's bound for it (seam_attitude.cc,
CentreDriftBounds: 2 A d, d the least-squares slope's mismatch with the
footprint mean's, whose half is the reported 1-sigma).

  /usr/bin/python3 bench/floor_carry.py
"""
import numpy as np

U = np.tile(np.linspace(0.0, 34.0, 35), 12)  # footprint grid along the advance (ft)
M = np.c_[np.ones_like(U), U]


def plane(floor, s):
    c0, cu = np.linalg.lstsq(M, floor(s + U), rcond=None)[0]
    return c0, cu  # origin height, slope (-tan pitch)


def run(wavelength, phase, centre, x0=10.0, x1=50.0, step=0.1, surveyed=False):
    k = 2 * np.pi / wavelength
    amplitude = np.tan(np.radians(5.0)) / k
    floor = lambda x: amplitude * (np.sin(k * x + phase) - np.sin(phase))
    s = np.arange(x0, x1 + 1e-9, step)
    truth = np.array([plane(floor, v) for v in s])
    z = np.empty(len(s))
    # the plane carried from the anchors' foot, or the surveyed start
    z[0] = truth[0, 0] if surveyed else truth[0, 1] * x0
    for i in range(1, len(s)):
        ds = s[i] - s[i - 1]
        if centre:  # the centre's height on the last plane, then this plane back to the origin
            z[i] = z[i - 1] + truth[i - 1, 1] * 17.0 + truth[i, 1] * (ds - 17.0)
        else:
            z[i] = z[i - 1] + truth[i, 1] * ds
    return z - truth[:, 0]


def rms_worst(wavelength, centre, surveyed):
    e = np.concatenate([run(wavelength, p, centre, surveyed=surveyed)
                        for p in np.linspace(0, 2 * np.pi, 16, endpoint=False)])
    return "%.2f / %.2f" % (np.sqrt(np.mean(e * e)), np.max(np.abs(e)))


def main():
    sigma = np.hypot(0.15 / 0.3048, 0.5 * np.tan(np.radians(5.0)) * 10.0)
    print("| roll wavelength ft | origin carried: RMS / worst ft | centre carried: RMS / worst ft "
          "| floor prior sigma ft |")
    print("| --- | --- | --- | --- |")
    for wavelength in (20.0, 35.0, 50.0):
        print("| %g | %s | %s | %.2f |" % (wavelength, rms_worst(wavelength, False, False),
                                          rms_worst(wavelength, True, False), sigma))
    print()
    print("| roll wavelength ft | surveyed, origin carried: RMS / worst ft "
          "| surveyed, centre carried: RMS / worst ft | centre's drift bound 2 A d ft |")
    print("| --- | --- | --- | --- |")
    for wavelength in (20.0, 35.0, 50.0):
        x = np.pi * 34.0 / wavelength
        d = abs(3 * (np.sin(x) - x * np.cos(x)) / x**3 - np.sin(x) / x)
        bound = 2 * np.tan(np.radians(5.0)) * wavelength / (2 * np.pi) * d
        print("| %g | %s | %s | %.2f |" % (wavelength, rms_worst(wavelength, False, True),
                                          rms_worst(wavelength, True, True), bound))


if __name__ == "__main__":
    main()
