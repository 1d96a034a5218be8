# Type stubs of the wirepose extension module (python/module.cc, tools.cc).
import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Floats = Union[npt.ArrayLike, Sequence[float]]
_OptionValue = Union[float, int, bool, str, Tuple[float, float]]

class Layout:
    def __init__(self, *, name: str = "", units: str = "ft", time_offset_s: float = 0.0) -> None: ...
    @staticmethod
    def from_json(text: str, source: str = "<string>") -> Layout: ...
    @staticmethod
    def from_dict(d: Dict[str, Any]) -> Layout: ...
    def to_json(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def save(self, path: _Path) -> None: ...
    def validate(self) -> None: ...
    def add_anchor(self, id: str, xyz: _Floats) -> int: ...
    def add_attachment(self, id: str, xyz: _Floats) -> int: ...
    def add_transducer(
        self,
        id: str,
        anchor: str,
        attachment: str,
        *,
        range: float,
        sigma: float,
        zero_length: float = 0.0,
        scale: float = 1.0,
        calibration: Optional[Tuple[float, float]] = None,
    ) -> int: ...
    name: str
    units: str
    time_offset_s: float
    # ((x_min, x_max), (y_min, y_max)) in the machine frame, or None.
    footprint: Optional[Tuple[Tuple[float, float], Tuple[float, float]]]
    @property
    def anchor_ids(self) -> List[str]: ...
    @property
    def attachment_ids(self) -> List[str]: ...
    @property
    def transducer_ids(self) -> List[str]: ...
    anchors: npt.NDArray[np.float64]
    attachments: npt.NDArray[np.float64]
    bearing_biases: npt.NDArray[np.float64]
    @property
    def transducer_anchor(self) -> npt.NDArray[np.int32]: ...
    @property
    def transducer_attachment(self) -> npt.NDArray[np.int32]: ...
    range: npt.NDArray[np.float64]
    sigma: npt.NDArray[np.float64]
    zero_length: npt.NDArray[np.float64]
    scale: npt.NDArray[np.float64]
    calibration: npt.NDArray[np.float64]
    @property
    def num_transducers(self) -> int: ...
    def __len__(self) -> int: ...
    def copy(self) -> Layout: ...

def load_layout(path: _Path) -> Layout: ...

class PoseReport:
    @property
    def t(self) -> float: ...
    @property
    def status(self) -> str: ...
    @property
    def x(self) -> float: ...
    @property
    def y(self) -> float: ...
    @property
    def heading_rad(self) -> float: ...
    @property
    def heading_deg(self) -> float: ...
    @property
    def pose(self) -> npt.NDArray[np.float64]: ...
    @property
    def covariance(self) -> npt.NDArray[np.float64]: ...
    @property
    def sigmas(self) -> npt.NDArray[np.float64]: ...
    @property
    def hpl(self) -> float: ...
    @property
    def heading_pl_rad(self) -> float: ...
    @property
    def heading_pl_deg(self) -> float: ...
    @property
    def excluded(self) -> List[str]: ...
    @property
    def message(self) -> str: ...
    @property
    def transducer_ids(self) -> List[str]: ...
    @property
    def used(self) -> npt.NDArray[np.bool_]: ...
    @property
    def residuals(self) -> npt.NDArray[np.float64]: ...
    @property
    def normalized_residuals(self) -> npt.NDArray[np.float64]: ...
    @property
    def reasons(self) -> List[str]: ...
    @property
    def num_used(self) -> int: ...
    @property
    def chi2(self) -> float: ...
    @property
    def dof(self) -> int: ...
    @property
    def chi2_threshold(self) -> float: ...
    @property
    def prior_used(self) -> bool: ...
    @property
    def undetected_error_sigmas(self) -> float: ...
    @property
    def alarm_held(self) -> bool: ...
    @property
    def restarted(self) -> bool: ...

class PoseEstimator:
    def __init__(self, layout: Layout, **options: _OptionValue) -> None: ...
    def update(self, t: float, readings: _Floats) -> PoseReport: ...
    def reset(self) -> None: ...
    @property
    def layout(self) -> Layout: ...
    @property
    def options(self) -> Dict[str, _OptionValue]: ...

def estimator_options() -> List[Dict[str, Any]]: ...
def estimate(
    layout: Layout, t: _Floats, readings: npt.ArrayLike, *, volts: bool = False,
    **options: _OptionValue
) -> Dict[str, np.ndarray]: ...
def simulate(
    layout: Layout,
    maneuver: Union[str, _Path, Mapping[str, _Floats]] = "advance",
    rate_hz: float = 5.0,
    seed: int = 1,
    *,
    faults: Union[str, Sequence[str]] = "",
    errors: str = "paper",
    transducer: str = "",
    linearity_pct_fs: float = ...,
    transducer_noise_pct_fs: float = ...,
    adc: Optional[bool] = None,
    quantize: Optional[bool] = None,
    adc_noise_lsb: float = ...,
    adc_accuracy_pct_fsr: float = ...,
    sampling: str = "",
) -> Dict[str, np.ndarray]: ...
def calibrate_bench(
    bench: _Path,
    *,
    step_travel: Union[None, str, Mapping[int, float]] = None,
    volts_column: str = "output_v",
    use_ideal_for: Union[None, str, Sequence[str]] = None,
    merge_into: Optional[Layout] = None,
    map: Union[None, str, Mapping[str, str]] = None,
) -> Dict[str, Any]: ...
def apply_transducer_priors(
    elsewhere: Layout,
    layout: Layout,
    *,
    terms: str = "zero_length,scale",
) -> Dict[str, Any]: ...
def calibrate_geometry(
    layout: Layout,
    readings: Union[_Path, npt.ArrayLike],
    *,
    t: Optional[_Floats] = None,
    truth: Union[None, _Path, Mapping[str, _Floats]] = None,
    solve: str = "zero_length",
    max_rows: int = 0,
    huber_sigmas: float = 3.0,
    outlier_sigmas: float = 5.0,
    max_time_offset_s: float = 1.0,
    initial_pose: Optional[Tuple[float, float, float]] = None,
) -> Dict[str, Any]: ...
def design_layout(
    problem: Union[_Path, Dict[str, Any]],
    *,
    seed: int = 1,
    max_evals: int = 20000,
    global_algorithm: str = "crs2",
    search_poses: int = 40,
    dense_poses: int = 1000,
    verify: bool = True,
    mc_draws: int = 200,
    estimator_draws: int = 20,
    report: bool = False,
    base_dir: Optional[_Path] = None,
) -> Dict[str, Any]: ...
