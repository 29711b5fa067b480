"""losloc: Monte Carlo studies of line-of-sight (LOS) localization of a parallel kinematic
mechanism carrying a position-sensitive detector (PSD), from Python: the paper's 3xPPRS or a
6-UPS Gough-Stewart hexapod (``Mechanism("6-UPS", ...)``, ``[mechanism] kind = "6-UPS"``).

The engine is the Rust crate of this repository; this package calls it directly (no CLI, no
JSON files). Units are those of the CLI and the experiment files everywhere: poses are
``(x, y, z, gamma, beta, alpha)`` in mm and degrees, joints in mm (``(s1, s2, s3, u1, u2, u3)``
for the 3xPPRS, the six legs' length changes ``(q1, ..., q6)`` for the hexapod), PSD readings
``(x, z)`` in mm on the PSD.

Batches: :func:`run` (the summary of ``losloc run``), :func:`trials` (the per-trial rows of
``losloc run --trials-out`` as numpy columns), :func:`trial` (``losloc trial --json``).
Hardware pieces: :class:`Mechanism` (``ik``, ``fk``), :func:`aim`, :func:`read`, :func:`estimate`.

Bad input raises ``ValueError`` with the CLI's message (the key path and the value); Ctrl-C
during :func:`run` or :func:`trials` stops the batch at its next wave and raises
``KeyboardInterrupt``.
"""

from __future__ import annotations

import os
from typing import Any, Dict, Optional, Tuple, Union

import numpy as np

from . import _losloc
from ._losloc import Aim, EstimationError, Mechanism, __version__

__all__ = [
    "Aim",
    "EstimationError",
    "Mechanism",
    "__version__",
    "aim",
    "estimate",
    "read",
    "resolve",
    "run",
    "trial",
    "trials",
]

Experiment = Union[None, str, "os.PathLike[str]", Dict[str, Any]]
Shard = Union[None, str, Tuple[int, int]]


def _experiment(experiment: Experiment) -> Any:
    # The engine reads it: an os.PathLike is a path, a str a path or TOML text (see run).
    return experiment


def run(
    experiment: Experiment = None,
    *,
    trials: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    shard: Shard = None,
    output: Union[None, str, "os.PathLike[str]"] = None,
) -> Dict[str, Any]:
    """Run an experiment and return its summary, the same as ``losloc run``'s JSON.

    ``experiment`` is ``None`` (the embedded default, ``experiments/default.toml``), a path, TOML
    text, or a dict with the TOML's structure (``{"name": "x", "poses": {"start_half_width_mm":
    3.0}}``). A ``pathlib.Path`` (any ``os.PathLike``) is a path; a ``str`` is a path when it names
    an existing file, TOML text when it holds a newline or does not end in ``.toml``, and a missing
    file (``FileNotFoundError``) when it ends in ``.toml``: ``"runs/eta=0.02.toml"`` is a path.
    ``trials`` and ``seed`` override the file's (as ``--trials``/``--seed``); ``threads`` defaults
    to every core; ``shard`` is ``"K/N"`` or ``(K, N)`` (the Slurm variables are not read).
    An experiment with a ``[sweep]`` returns the sweep's summary (one per point).

    Everything but the ``timing`` block is deterministic: the same at any ``threads`` and equal to
    the CLI's summary for the same experiment. ``output``, if given, also receives the JSON text
    (written to a temporary file beside it, then renamed: an interrupted run leaves no file).
    The GIL is released while the batch runs. Ctrl-C stops it at the next wave of chunks and
    raises ``KeyboardInterrupt``. A bad experiment raises ``ValueError`` with the CLI's message
    (for a dict, naming the key path and the value given); a missing file ``FileNotFoundError``.
    """
    out = None if output is None else os.fspath(output)
    return _losloc.run(
        _experiment(experiment), trials=trials, seed=seed, threads=threads, shard=shard, output=out
    )


def trials(
    experiment: Experiment = None,
    *,
    trials: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
    shard: Shard = None,
) -> Dict[str, np.ndarray]:
    """Run an experiment and return its per-trial rows as columns (``pandas.DataFrame(...)``-ready).

    The columns are those of ``losloc run --trials-out`` in the same order: ``index`` (uint64),
    the start and desired poses (``start_x_mm`` ... ``desired_alpha_deg``, float64), ``outcome``
    (str), ``converged_at`` (float64, NaN where the trial did not converge), ``measurements``
    (uint64) and the final offset (``final_x_mm`` ... ``final_alpha_deg``, float64, NaN where the
    trial has none). The values are those of the CSV (the same decimal text parses to them);
    memory is proportional to the trials run. Arguments as in :func:`run` (no sweeps).
    """
    cols = _losloc.trials(
        _experiment(experiment), trials=trials, seed=seed, threads=threads, shard=shard
    )
    cols["outcome"] = np.array(cols["outcome"], dtype=str)
    return cols


def resolve(experiment: Experiment = None) -> Dict[str, Any]:
    """The fully resolved experiment (every default filled in), as the summaries echo it."""
    return _losloc.resolve(_experiment(experiment))


def trial(
    start: Any = None,
    desired: Any = None,
    *,
    mechanism: Union[str, Mechanism] = "3xPPRS",
    eta: float = 0.02,
    sigma_um: float = 0.0333,
    seed: int = 1,
    max_iterations: int = 10,
    iterations: Optional[int] = None,
    start_mode: str = "exact",
    tolerance_mm: float = 0.00012,
    tolerance_deg: float = 0.00035,
    estimator: str = "paper",
    targets: Any = None,
    psd_noise_um: float = 0.0,
    psd_resolution_um: float = 0.0,
    pointing_noise_urad: float = 0.0,
    readings_per_ray: int = 1,
) -> Dict[str, Any]:
    """Run one localization trial; the result is the same as ``losloc trial --json``.

    ``start`` (default: the mechanism's home) and ``desired`` are poses (6 numbers, mm and
    degrees). ``mechanism`` is a kind, ``"3xPPRS"`` or ``"6-UPS"`` (its default geometry, as
    ``--mechanism``), or a :class:`Mechanism` of any geometry. The other keywords are the CLI's
    flags (``--sigma-um`` is ``sigma_um``, ``--estimator`` is ``estimator``, ...):
    ``iterations`` runs exactly that many measurements; ``start_mode`` is ``"exact"`` or
    ``"from-home"``; ``targets`` is a pattern (``"square:4"``, ``"ring:8:4"``, ``"list:..."``) or
    an ``(N, 2)`` array of points (mm). The noise streams are those of trial 0 of an experiment
    with master seed ``seed``. Bad input raises ``ValueError`` naming the argument.
    """
    return _losloc.trial(
        start,
        desired,
        mechanism=mechanism,
        eta=eta,
        sigma_um=sigma_um,
        seed=seed,
        max_iterations=max_iterations,
        iterations=iterations,
        start_mode=start_mode,
        tolerance_mm=tolerance_mm,
        tolerance_deg=tolerance_deg,
        estimator=estimator,
        targets=targets,
        psd_noise_um=psd_noise_um,
        psd_resolution_um=psd_resolution_um,
        pointing_noise_urad=pointing_noise_urad,
        readings_per_ray=readings_per_ray,
    )


def aim(desired_pose: Any, targets: Any = None, *, mechanism: Optional[Mechanism] = None) -> Aim:
    """Aim one ray at each target for the PSD at ``desired_pose`` (the paper's aiming step).

    ``targets``: ``None`` (the paper's four, ``square:4``), a pattern, or an ``(N, 2)`` array of
    points (mm, 4 to 64). ``mechanism`` (any kind) carries the PSD: its mounting on the platform
    places the targets; it defaults to the paper's ``Mechanism("3xPPRS")``.
    """
    return _losloc.aim(desired_pose, targets, mechanism=mechanism)


def read(aim: Aim, pose: Any) -> np.ndarray:
    """Exact PSD readings ``(x, z)`` (mm, shape ``(N, 2)``) of ``aim``'s rays with the platform at
    ``pose``: what a noise-free PSD reports. ``ValueError`` if a ray misses the PSD."""
    return _losloc.read(aim, pose)


def estimate(
    readings: Any,
    aim: Aim,
    method: str = "paper",
    noise: Optional[Dict[str, float]] = None,
) -> Union[np.ndarray, Tuple[np.ndarray, np.ndarray]]:
    """Estimate the platform pose from PSD readings of ``aim``'s rays.

    ``readings``: ``(N, 2)`` (mm), one per ray in ``aim``'s order. ``method``: ``"paper"`` (the
    paper's cosine-law systems and Eq. 9), ``"paper-lsq"`` (Eq. 9 by least squares over every
    hit) or ``"ml"`` (maximum likelihood weighted by the sensor model). ``noise``: the sensor model
    the readings carry, as the ``[sensing]`` keys of an experiment (``psd_noise_um``,
    ``psd_resolution_um``, ``pointing_noise_urad``, ``readings_per_ray``); it widens the paper
    estimator's consistency tests and weights ``ml``, which needs one.

    Returns the pose (shape ``(6,)``, mm and degrees); for ``"ml"`` a pair ``(pose, covariance)``
    with the ``(6, 6)`` Cramér-Rao covariance (inverse Fisher information) at the estimate. Raises
    :class:`EstimationError` when the estimator finds no pose.
    """
    return _losloc.estimate(readings, aim, method, noise)
