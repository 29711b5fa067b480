# The types of losloc; the documentation is in each function's docstring (help(losloc.run)).

import os
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

Experiment = Union[None, str, os.PathLike[str], Dict[str, Any]]
Shard = Union[None, str, Tuple[int, int]]
# Inputs are numpy array-likes (np.asarray(x, dtype=float64)) of the shapes named:
PoseLike = npt.ArrayLike  # (6,): x, y, z (mm), gamma, beta, alpha (deg)
JointsLike = npt.ArrayLike  # (6,): joints (mm) in the order of Mechanism.joint_names
PointsLike = npt.ArrayLike  # (N, 2): points (x, z) in mm on the PSD
DatasheetLike = npt.ArrayLike  # (6, 3): a hexapod's joint centres [x, y, z] (mm)
Method = Literal["paper", "paper-lsq", "ml"]
Kind = Literal["3xPPRS", "6-UPS"]
StartMode = Literal["exact", "from-home"]

class EstimationError(ArithmeticError): ...

# The summary dict of `losloc run`; with a [map], summary["maps"][0]'s grids are 2-D numpy arrays
# (counts uint64, statistics float64 with NaN in empty bins) and its "edges" two float64 arrays.
def run(
    experiment: Experiment = None,
    *,
    trials: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    shard: Shard = None,
    output: Union[None, str, os.PathLike[str]] = None,
) -> Dict[str, Any]: ...

def trials(
    experiment: Experiment = None,
    *,
    trials: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    shard: Shard = None,
) -> Dict[str, npt.NDArray[Any]]: ...

def resolve(experiment: Experiment = None) -> Dict[str, Any]: ...

def design(
    experiment: Experiment = None,
    *,
    rays: Optional[int] = None,
    criterion: Literal["a", "e", "d", "reach"] = "a",
    poses: int = 128,
    seed: Optional[int] = None,
    starts: int = 6,
    max_iterations: int = 4000,
    targets: Union[None, str, PointsLike] = None,
    threads: Optional[int] = None,
) -> Dict[str, Any]: ...

def trial(
    start: Optional[PoseLike] = None,
    desired: Optional[PoseLike] = None,
    *,
    mechanism: Union[None, Kind, Mechanism] = None,
    eta: Optional[float] = None,
    sigma_um: Optional[float] = None,
    seed: Optional[int] = None,
    max_iterations: Optional[int] = None,
    iterations: Optional[int] = None,
    start_mode: Optional[StartMode] = None,
    tolerance_mm: Optional[float] = None,
    tolerance_deg: Optional[float] = None,
    estimator: Optional[Method] = None,
    targets: Union[None, str, PointsLike] = None,
    psd_noise_um: Optional[float] = None,
    psd_resolution_um: Optional[float] = None,
    pointing_noise_urad: Optional[float] = None,
    readings_per_ray: Optional[int] = None,
) -> Dict[str, Any]: ...

def trial_defaults() -> Dict[str, Any]: ...

class Mechanism:
    @overload
    def __init__(
        self,
        kind: Literal["3xPPRS"] = "3xPPRS",
        *,
        link_mm: Optional[float] = None,
        platform_radius_mm: Optional[float] = None,
        base_radius_mm: Optional[float] = None,
        source_distance_mm: Optional[float] = None,
        joint_limit_mm: Optional[float] = None,
    ) -> None: ...
    @overload
    def __init__(
        self,
        kind: Literal["6-UPS"],
        *,
        base_radius_mm: Optional[float] = None,
        platform_radius_mm: Optional[float] = None,
        base_half_angle_deg: Optional[float] = None,
        platform_half_angle_deg: Optional[float] = None,
        base_joints_mm: Optional[DatasheetLike] = None,
        platform_joints_mm: Optional[DatasheetLike] = None,
        home_height_mm: Optional[float] = None,
        source_distance_mm: Optional[float] = None,
        joint_limit_mm: Optional[float] = None,
    ) -> None: ...
    @property
    def kind(self) -> Kind: ...
    @property
    def joint_names(self) -> Tuple[str, str, str, str, str, str]: ...
    @property
    def geometry(self) -> Dict[str, Union[float, npt.NDArray[np.float64]]]: ...
    @property
    def home_pose(self) -> npt.NDArray[np.float64]: ...
    def ik(self, pose: PoseLike) -> npt.NDArray[np.float64]: ...
    def fk(self, joints: JointsLike, guess: Optional[PoseLike] = None) -> npt.NDArray[np.float64]: ...
    def within_limits(self, joints: JointsLike) -> bool: ...
    def __eq__(self, other: object) -> bool: ...

class Aim:
    @property
    def directions(self) -> npt.NDArray[np.float64]: ...
    @property
    def lengths_mm(self) -> npt.NDArray[np.float64]: ...
    @property
    def targets(self) -> npt.NDArray[np.float64]: ...
    @property
    def desired_pose(self) -> npt.NDArray[np.float64]: ...
    @property
    def mechanism(self) -> Mechanism: ...
    def __len__(self) -> int: ...

def aim(
    desired_pose: PoseLike,
    targets: Union[None, str, PointsLike] = None,
    *,
    mechanism: Optional[Mechanism] = None,
) -> Aim: ...

def read(aim: Aim, pose: PoseLike) -> npt.NDArray[np.float64]: ...

@overload
def estimate(
    readings: PointsLike,
    aim: Aim,
    method: Literal["paper", "paper-lsq"] = "paper",
    noise: Optional[Dict[str, float]] = None,
) -> npt.NDArray[np.float64]: ...
@overload
def estimate(
    readings: PointsLike,
    aim: Aim,
    method: Literal["ml"],
    noise: Optional[Dict[str, float]] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

# Calibration (docs/calibration.md). Readings: a readings file's path, a Campaign, or a dict of the
# file's columns (one array-like each, of one length; sigma_mm optional).
Readings = Union[str, os.PathLike[str], Campaign, Dict[str, npt.ArrayLike]]
Group = Literal[
    "joint-offsets", "geometry", "source", "steering", "psd-mounting", "psd-scale", "psd-distortion"
]

class Campaign:
    @property
    def pose(self) -> npt.NDArray[np.uint64]: ...
    @property
    def q1(self) -> npt.NDArray[np.float64]: ...
    @property
    def q2(self) -> npt.NDArray[np.float64]: ...
    @property
    def q3(self) -> npt.NDArray[np.float64]: ...
    @property
    def q4(self) -> npt.NDArray[np.float64]: ...
    @property
    def q5(self) -> npt.NDArray[np.float64]: ...
    @property
    def q6(self) -> npt.NDArray[np.float64]: ...
    @property
    def ax_rad(self) -> npt.NDArray[np.float64]: ...
    @property
    def az_rad(self) -> npt.NDArray[np.float64]: ...
    @property
    def x_mm(self) -> npt.NDArray[np.float64]: ...
    @property
    def z_mm(self) -> npt.NDArray[np.float64]: ...
    @property
    def sigma_mm(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def columns(self) -> Dict[str, npt.NDArray[Any]]: ...
    @property
    def truth(self) -> Dict[str, Any]: ...
    @property
    def redrawn(self) -> int: ...
    @property
    def index(self) -> int: ...
    @property
    def poses(self) -> int: ...
    @property
    def design(self) -> Literal["random", "d-optimal"]: ...
    def write(self, path: Union[str, os.PathLike[str]]) -> None: ...
    def __len__(self) -> int: ...

def campaign(
    experiment: Experiment,
    poses: int,
    *,
    index: int = 0,
    design: Literal["random", "d-optimal"] = "random",
) -> Campaign: ...

class Parameter:
    @property
    def name(self) -> str: ...
    @property
    def group(self) -> Group: ...
    @property
    def unit(self) -> str: ...
    @property
    def start(self) -> float: ...
    @property
    def value(self) -> float: ...
    @property
    def identified(self) -> bool: ...
    @property
    def std_error(self) -> Optional[float]: ...
    @property
    def prior_sigma(self) -> Optional[float]: ...
    def __eq__(self, other: object) -> bool: ...

class Calibration:
    @property
    def groups(self) -> List[Group]: ...
    @property
    def poses(self) -> int: ...
    @property
    def readings(self) -> int: ...
    @property
    def sigma(self) -> str: ...
    @property
    def iterations(self) -> int: ...
    @property
    def termination(self) -> str: ...
    @property
    def cost(self) -> Tuple[float, float]: ...
    @property
    def parameter_count(self) -> int: ...
    @property
    def rank(self) -> int: ...
    @property
    def rank_at_start(self) -> int: ...
    @property
    def rank_threshold(self) -> float: ...
    @property
    def relative_singular_values(self) -> npt.NDArray[np.float64]: ...
    # Each: {"relative_singular_value": float, "weights": [{"parameter": str, "weight": float}]}.
    @property
    def unidentifiable(self) -> List[Dict[str, Any]]: ...
    @property
    def parameters(self) -> List[Parameter]: ...
    # Each: {"a": str, "b": str, "rho": float}.
    @property
    def correlations(self) -> List[Dict[str, Any]]: ...
    @property
    def chi_square(self) -> float: ...
    @property
    def dof(self) -> int: ...
    @property
    def p_value(self) -> float: ...
    @property
    def rms_whitened(self) -> float: ...
    # {"poses": int, "rms_before_mm": float, "rms_after_mm": float}, or None without holdout.
    @property
    def holdout(self) -> Optional[Dict[str, Any]]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def to_json(self) -> str: ...
    def toml(self) -> str: ...

def calibrate(
    experiment: Experiment,
    readings: Readings,
    *,
    fit: Union[None, str, Sequence[Group]] = None,
    holdout: int = 0,
) -> Calibration: ...
