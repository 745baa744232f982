"""Plot helpers (:mod:`travlib.plot`): what they draw when no robot is named."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402


def _poses(n: int = 20) -> pd.DataFrame:
    return pd.DataFrame({"x_m": np.linspace(0.0, 1.0, n), "y_m": np.zeros(n), "yaw_rad": np.zeros(n)})


def test_plot_run_defaults_to_the_default_robots_threshold():
    import matplotlib.pyplot as plt

    from travlib.plot import LABEL_COLOURS, plot_run
    from travlib.robot_spec import DEFAULT_ROBOT, ROBOTS

    d = ROBOTS[DEFAULT_ROBOT].scaled.threshold_m
    progress = np.full(20, d + 0.01)
    progress[:10] = d - 0.01
    ax = plot_run(_poses(), progress)
    colours = ax.collections[0].get_colors()
    assert matplotlib.colors.to_hex(colours[0]) == LABEL_COLOURS[False]
    assert matplotlib.colors.to_hex(colours[-1]) == LABEL_COLOURS[True]
    ax2 = plot_run(_poses(), progress, threshold_m=1.0)                 # a given threshold wins
    assert matplotlib.colors.to_hex(ax2.collections[0].get_colors()[-1]) == LABEL_COLOURS[False]
    plt.close("all")


@pytest.mark.parametrize("side_m", [None, 2.0])
def test_plot_patch_extent(side_m):
    import matplotlib.pyplot as plt

    from travlib.plot import plot_patch
    from travlib.robot_spec import DEFAULT_ROBOT, ROBOTS

    im = plot_patch(np.zeros((60, 60)), side_m=side_m)
    h = (side_m or ROBOTS[DEFAULT_ROBOT].scaled.patch_side_m) / 2
    assert tuple(im.get_extent()) == pytest.approx((-h, h, -h, h))
    plt.close("all")
