"""Type hints of losloc (see the docstrings in losloc/__init__.py)."""

import os
from typing import Any, Dict, Literal, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

Experiment = Union[None, str, os.PathLike[str], Dict[str, Any]]
"""None (the embedded default), a path, TOML text, or a dict with the TOML's structure."""
Shard = Union[None, str, Tuple[int, int]]
"""``"K/N"`` or ``(K, N)``: the K-th (from 0) of N chunk-aligned trial ranges."""
PoseLike = Union[Sequence[float], npt.NDArray[np.float64]]
"""x, y, z (mm), gamma, beta, alpha (deg)."""
PointsLike = Union[Sequence[Sequence[float]], npt.NDArray[np.float64]]
"""(N, 2) points (x, z) in mm on the PSD."""
Method = Literal["paper", "paper-lsq", "ml"]
Kind = Literal["3xPPRS", "6-UPS"]
"""The mechanism kinds: the paper's 3xPPRS and the 6-UPS Gough-Stewart hexapod."""
JointsLike = Union[Sequence[Sequence[float]], npt.NDArray[np.float64]]
"""(6, 3) datasheet points [x, y, z] (mm) of a hexapod's joints."""

class EstimationError(ArithmeticError):
    """The estimator found no pose from these readings (the message says why)."""

def run(
    experiment: Experiment = None,
    *,
    trials: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    shard: Shard = None,
    output: Union[None, str, os.PathLike[str]] = None,
) -> Dict[str, Any]:
    """The summary of ``losloc run`` (with its ``timing``); ValueError on a bad experiment,
    KeyboardInterrupt on Ctrl-C (nothing written)."""

def trials(
    experiment: Experiment = None,
    *,
    trials: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    shard: Shard = None,
) -> Dict[str, npt.NDArray[Any]]:
    """The columns of ``losloc run --trials-out``: index, start_*, desired_*, outcome,
    converged_at (NaN: none), measurements, final_* (NaN: none)."""

def resolve(experiment: Experiment = None) -> Dict[str, Any]:
    """The fully resolved experiment, as summaries echo it."""

def trial(
    start: Optional[PoseLike] = None,
    desired: Optional[PoseLike] = None,
    *,
    mechanism: Union[Kind, Mechanism] = "3xPPRS",
    eta: float = 0.02,
    sigma_um: float = 0.0333,
    seed: int = 1,
    max_iterations: int = 10,
    iterations: Optional[int] = None,
    start_mode: Literal["exact", "from-home"] = "exact",
    tolerance_mm: float = 0.00012,
    tolerance_deg: float = 0.00035,
    estimator: Method = "paper",
    targets: Union[None, str, PointsLike] = None,
    psd_noise_um: float = 0.0,
    psd_resolution_um: float = 0.0,
    pointing_noise_urad: float = 0.0,
    readings_per_ray: int = 1,
) -> Dict[str, Any]:
    """One trial, as ``losloc trial --json`` reports it."""

class Mechanism:
    """A mechanism of a kind and geometry: the keys of an experiment's ``[mechanism]``, checked as
    the experiment file's are (ValueError naming the key path and the value; a key of the other
    kind is an error naming it). Equal when kind and geometry are."""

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
        base_joints_mm: Optional[JointsLike] = None,
        platform_joints_mm: Optional[JointsLike] = None,
        home_height_mm: Optional[float] = None,
        source_distance_mm: Optional[float] = None,
        joint_limit_mm: Optional[float] = None,
    ) -> None: ...
    @property
    def kind(self) -> Kind: ...
    @property
    def geometry(self) -> Dict[str, Union[float, npt.NDArray[np.float64]]]:
        """The kind's keys, defaults filled in: ``Mechanism(m.kind, **m.geometry) == m``."""
    @property
    def home_pose(self) -> npt.NDArray[np.float64]: ...
    def ik(self, pose: PoseLike) -> npt.NDArray[np.float64]:
        """Joints (mm) of a pose (3xPPRS: s1 s2 s3 u1 u2 u3; 6-UPS: legs q1 .. q6); ValueError if
        it has none."""
    def fk(
        self,
        joints: Union[Sequence[float], npt.NDArray[np.float64]],
        guess: Optional[PoseLike] = None,
    ) -> npt.NDArray[np.float64]:
        """The pose of joints (mm), Newton from ``guess`` (default home); ValueError on failure."""
    def within_limits(self, joints: Union[Sequence[float], npt.NDArray[np.float64]]) -> bool:
        """Whether every joint is within +-joint_limit_mm."""
    def __eq__(self, other: object) -> bool: ...

class Aim:
    """Rays aimed at the targets of the PSD at a desired pose (from :func:`aim`)."""

    @property
    def directions(self) -> npt.NDArray[np.float64]:
        """(N, 3) unit directions in the world frame."""
    @property
    def lengths_mm(self) -> npt.NDArray[np.float64]:
        """(N,) source-to-target distances at the desired pose (mm)."""
    @property
    def targets(self) -> npt.NDArray[np.float64]:
        """(N, 2) targets on the PSD (mm)."""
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
) -> Aim:
    """Aim one ray at each target for the PSD at ``desired_pose``."""

def read(aim: Aim, pose: PoseLike) -> npt.NDArray[np.float64]:
    """Exact (N, 2) PSD readings (mm) with the platform at ``pose``."""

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
