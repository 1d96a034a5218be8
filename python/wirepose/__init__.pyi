# Type stubs of the wirepose package (python/wirepose/__init__.py).
from typing import Any, Dict, Optional

from ._wirepose import (
    Layout as Layout,
    PoseEstimator as PoseEstimator,
    PoseReport as PoseReport,
    apply_transducer_priors as apply_transducer_priors,
    calibrate_bench as calibrate_bench,
    calibrate_geometry as calibrate_geometry,
    design_layout as design_layout,
    estimate as estimate,
    estimator_options as estimator_options,
    load_layout as load_layout,
    simulate as simulate,
)

__version__: str

def calibrate(*, bench: Optional[Any] = None, layout: Optional[Layout] = None, **kwargs: Any) -> Dict[str, Any]: ...
