"""PNG of the largest differences between two bags (``scripts/compare_bags.py``,
``scripts/replay_bag.py --through``): per field, both runs over time and their difference."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from thor_wbc.ros.bag_compare import BagDiff, worst_fields


def plot_diff(diff: BagDiff, png: Path, labels: tuple[str, str] = ("A", "B"), n: int = 6) -> Path | None:
    """Write ``png`` with the ``n`` scalar fields that differ most; None when nothing differs."""
    rows = [(t, f) for t, f in worst_fields(diff, 4 * n) if f.series is not None][:n]
    if not rows:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(rows), 2, figsize=(12, 2.2 * len(rows) + 0.6), squeeze=False,
                             gridspec_kw={"width_ratios": (3, 2)})
    for (topic, f), (ax, ax_d) in zip(rows, axes):
        t, a, b = f.series
        ax.plot(t, a, lw=1.0, label=labels[0])
        ax.plot(t, b, lw=1.0, ls="--", label=labels[1])
        ax.set_title(f"{topic}  {f.name}", fontsize=9, loc="left")
        if f.first_stamp is not None:
            for axis in (ax, ax_d):
                axis.axvline(f.first_stamp, color="red", lw=0.8, alpha=0.6)
        d = np.abs(a - b)
        ax_d.semilogy(t, np.where(d > 0, d, np.nan), lw=0.8, color="black")
        ax_d.set_title(f"|{labels[0]} - {labels[1]}|: max {f.max_abs:.3g}, RMS {f.rms:.3g}", fontsize=9, loc="left")
        ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("sim time [s]")
    first = diff.first_stamp
    fig.suptitle(f"{labels[0]} vs {labels[1]}: first difference at t = {first:.4f} s (red line)"
                 if first is not None else f"{labels[0]} vs {labels[1]}", fontsize=10)
    fig.tight_layout()
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png
