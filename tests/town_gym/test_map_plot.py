import pytest

from town_gym.towns import get_town
from town_gym.views.map_plot import plot_town_map


@pytest.mark.parametrize("name", ["Town05"])
def test_map_png_is_written(tmp_path, name):
    import matplotlib.pyplot as plt

    path = tmp_path / f"map_{name}.png"
    fig = plot_town_map(get_town(name), path, dpi=40)
    plt.close(fig)
    assert path.stat().st_size > 10_000
    ax = fig.axes[0]
    assert ax.get_ylim()[1] > ax.get_ylim()[0]  # north up
    labels = {t.get_text() for t in ax.texts}
    assert {"R0", "R1", "R2", "R3", "R4", "R5"} <= labels
