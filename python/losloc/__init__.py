"""losloc: Monte Carlo studies of line-of-sight (LOS) localization of a parallel kinematic
mechanism carrying a position-sensitive detector (PSD), from Python: the paper's 3xPPRS or a
6-UPS Gough-Stewart hexapod (``Mechanism("6-UPS", ...)``, ``[mechanism] kind = "6-UPS"``).

The engine is the Rust crate of this repository; this package calls it directly (no CLI, no
JSON files). Units are those of the CLI and the experiment files everywhere: poses are
``(x, y, z, gamma, beta, alpha)`` in mm and degrees, joints in mm in the order and with the
names of ``Mechanism.joint_names`` (``s1 s2 s3 u1 u2 u3`` for the 3xPPRS, the six legs'
length changes ``l1 .. l6`` for the hexapod), PSD readings ``(x, z)`` in mm on the PSD. Numbers
go in as numpy array-likes (lists, tuples, arrays) and come out as numpy arrays.

Batches: :func:`run` (the summary of ``losloc run``; an experiment's ``[map]`` comes as numpy
grids under ``summary["maps"]``), :func:`trials` (the per-trial rows of
``losloc run --trials-out`` as numpy columns), :func:`trial` (``losloc trial --json``; its
defaults: :func:`trial_defaults`), :func:`resolve` (an experiment with its defaults filled in),
:func:`design` (the target layout of ``losloc design``, with numpy arrays).
Calibration (docs/calibration.md): :func:`campaign` (a simulated campaign of ``losloc campaign``,
its readings as numpy columns, its drawn truth, ``write`` for the readings file) and
:func:`calibrate` (``losloc calibrate``: the as-built values fitted to readings, the report as a
:class:`Calibration` with ``to_dict``, ``to_json`` and ``toml``).
Hardware pieces: :class:`Mechanism` (``ik``, ``fk``), :func:`aim`, :func:`read`, :func:`estimate`.

Bad input raises ``ValueError`` with the CLI's message (the key path and the value), a missing
experiment file ``FileNotFoundError``; Ctrl-C during :func:`run` or :func:`trials` stops the
batch at its next wave and raises ``KeyboardInterrupt``. Each function's docstring
(``help(losloc.run)``) says more; ``losloc/__init__.pyi`` gives the types.
"""

from ._losloc import (
    Aim,
    Calibration,
    Campaign,
    EstimationError,
    Mechanism,
    Parameter,
    __version__,
    aim,
    calibrate,
    campaign,
    design,
    estimate,
    read,
    resolve,
    run,
    trial,
    trial_defaults,
    trials,
)

__all__ = [
    "Aim",
    "Calibration",
    "Campaign",
    "EstimationError",
    "Mechanism",
    "Parameter",
    "__version__",
    "aim",
    "calibrate",
    "campaign",
    "design",
    "estimate",
    "read",
    "resolve",
    "run",
    "trial",
    "trial_defaults",
    "trials",
]
