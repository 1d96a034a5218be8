"""wirepose: the pose of a machine from the lengths of cables tied to it.

The Python binding of the wirepose C++ library (docs/PYTHON.md):

    import wirepose
    layout = wirepose.load_layout("data/layouts/ic9254_nominal.json")
    run = wirepose.simulate(layout, "crosscut", rate_hz=5.0, seed=7)
    poses = wirepose.estimate(layout, run["t"], run["readings"])
    est = wirepose.PoseEstimator(layout, max_gap_s=2.0)
    report = est.update(run["t"][0], run["readings"][0])

Errors: a bad argument or bad input is a ValueError (its message is the
library's), a missing file FileNotFoundError, another I/O failure OSError, an
argument of the wrong type or dtype TypeError, anything else the library
refuses (e.g. a calibration the data cannot identify) RuntimeError.
"""

from ._wirepose import (
    Layout,
    PoseEstimator,
    PoseReport,
    apply_transducer_priors,
    calibrate_bench,
    calibrate_geometry,
    design_layout,
    estimate,
    estimator_options,
    load_layout,
    simulate,
)

__all__ = [
    "Layout",
    "PoseEstimator",
    "PoseReport",
    "apply_transducer_priors",
    "calibrate",
    "calibrate_bench",
    "calibrate_geometry",
    "design_layout",
    "estimate",
    "estimator_options",
    "load_layout",
    "simulate",
]

__version__ = "0.1.0"


def calibrate(*, bench=None, layout=None, **kwargs):
    """Calibration, as wirepose_calibrate: bench=PATH for the bench lines
    (calibrate_bench), layout=Layout with readings=... for the geometric one
    (calibrate_geometry). Other keywords go to the function chosen."""
    if (bench is None) == (layout is None):
        raise ValueError("calibrate: give either bench=PATH or layout=Layout (with readings=...)")
    if bench is not None:
        return calibrate_bench(bench, **kwargs)
    if "readings" not in kwargs:
        raise ValueError("calibrate: layout=... needs readings=PATH or readings=ARRAY with t=...")
    readings = kwargs.pop("readings")
    return calibrate_geometry(layout, readings, **kwargs)
