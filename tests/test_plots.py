"""Tests of the plots section: the drawing shows the kinematics, not a lookalike."""

import math

import numpy as np
import pytest
from matplotlib.figure import Figure

import hexleg_utils as hu

# The drawing copies the numbers of hu.frames; 1e-9 mm only absorbs float storage in the artists.
TOL_MM = 1e-9

OTHER = hu.DHTable(a=(30.0, 80.0, 120.0), alpha=(-math.pi / 2, 0.0, 0.0), d=(20.0, 0.0, 0.0))


def _axes3d():
    return Figure().add_subplot(projection="3d")


@pytest.mark.parametrize("table", [hu.LEG, OTHER], ids=["LEG", "other"])
def test_draw_leg_links_pass_through_frame_origins_at_random_configurations(table, rng_seed):
    rng = np.random.default_rng(rng_seed)
    for q in rng.uniform(-np.pi, np.pi, size=(5, 3)):
        art = hu.draw_leg(_axes3d(), q, table=table)
        vertices = np.array(art["links"].get_data_3d()).T
        np.testing.assert_allclose(vertices, hu.frames(q, table)[:, :3, 3], atol=TOL_MM)


def test_draw_leg_triads_point_along_the_frame_axes(rng_seed):
    q = np.random.default_rng(rng_seed).uniform(-np.pi, np.pi, size=3)
    length = 40.0
    art = hu.draw_leg(_axes3d(), q, triad_mm=length)
    T = hu.frames(q)
    assert len(art["triads"]) == len(art["labels"]) == 4
    for i, triad in enumerate(art["triads"]):
        for k, line in enumerate(triad):      # k = 0, 1, 2: x_i, y_i, z_i
            start, end = np.array(line.get_data_3d()).T
            np.testing.assert_allclose(start, T[i, :3, 3], atol=TOL_MM)
            np.testing.assert_allclose(end - start, length * T[i, :3, k], atol=TOL_MM)
    assert [t.get_text() for t in art["labels"]] == ["0", "1", "2", "3"]


def test_draw_leg_without_frames_draws_only_the_links():
    ax = _axes3d()
    art = hu.draw_leg(ax, [0.1, 0.2, 0.3], frames=False)
    assert art["triads"] == [] and art["labels"] == []
    assert list(ax.lines) == [art["links"]] and len(ax.texts) == 0


@pytest.mark.parametrize("q, match", [
    (np.zeros((2, 3)), r"shape \(3,\)"),
    ([0.0, 0.0], r"shape \(3,\)"),
    ([0.0, np.nan, 0.0], "finite"),
])
def test_draw_leg_rejects_bad_q_with_a_clear_message(q, match):
    with pytest.raises(ValueError, match=match):
        hu.draw_leg(_axes3d(), q)


@pytest.mark.parametrize("triad_mm", [0.0, -5.0, float("nan"), "30"])
def test_draw_leg_rejects_a_bad_triad_length_before_drawing(triad_mm):
    ax = _axes3d()
    with pytest.raises(ValueError, match="triad_mm"):
        hu.draw_leg(ax, [0.0, 0.0, 0.0], triad_mm=triad_mm)
    assert len(ax.lines) == 0


def test_leg_axes_is_an_equal_cube_that_holds_every_configuration(rng_seed):
    ax = hu.leg_axes(_axes3d(), table=OTHER, title="t")
    half = sum(OTHER.a) + sum(abs(d) for d in OTHER.d)            # mm: the longest the chain can stretch
    for get in (ax.get_xlim, ax.get_ylim, ax.get_zlim):
        assert tuple(float(v) for v in get()) == (-half, half)
    np.testing.assert_allclose(ax.get_box_aspect() / ax.get_box_aspect()[0], 1.0)
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel(), ax.get_title()) == (
        "x0 (mm)", "y0 (mm)", "z0 (mm)", "t")
    q = np.random.default_rng(rng_seed).uniform(-np.pi, np.pi, size=(1000, 3))
    assert np.all(np.abs(hu.frames(q, OTHER)[..., :3, 3]) <= half)
