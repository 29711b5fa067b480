"""A small sweep of the actuator error eta, and its convergence plotted with matplotlib.

    pip install "./python[plot]"
    python python/examples/sweep_convergence.py            # writes sweep_convergence.png

Left: the median absolute x offset after each measurement (log scale), one line per eta, with the
translation tolerance. Right: how many measurements the trials needed to converge. The sweep runs
in the engine (all cores, the GIL released); Ctrl-C stops it.
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

import losloc  # noqa: E402

EXPERIMENT = {
    "name": "example-eta-sweep",
    "seed": 20240601,
    "trials": 2000,
    "poses": {"source": "random"},
    "sweep": {"eta": [0.005, 0.01, 0.02, 0.05]},
}


def main(out: str) -> None:
    sweep = losloc.run(EXPERIMENT)
    tolerance_mm = sweep["experiment"]["loop"]["tolerance_mm"]
    fig, (offsets, iterations) = plt.subplots(1, 2, figsize=(11, 4.2))
    for point in sweep["points"]:
        eta, s = point["values"]["eta"], point["summary"]
        per = s["per_iteration"]
        k = [p["iteration"] for p in per]
        offsets.plot(k, [p["abs_offset"]["x_mm"]["p50"] for p in per], marker="o",
                     label=f"eta = {eta}")
        histogram = sorted((int(k), n) for k, n in s["iterations"]["histogram"].items())
        iterations.plot([k for k, _ in histogram], [n / s["trials"] for _, n in histogram],
                        marker="o", label=f"eta = {eta}")
    offsets.axhline(tolerance_mm, color="grey", linestyle="--", label="tolerance")
    offsets.set(yscale="log", xlabel="measurement", ylabel="median |x offset| (mm)",
                title="Convergence of the correction loop")
    iterations.set(xlabel="measurements to converge", ylabel="fraction of trials",
                   title=f"{EXPERIMENT['trials']} random pose pairs per eta")
    for ax in (offsets, iterations):
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    offsets.legend()
    iterations.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "sweep_convergence.png")
