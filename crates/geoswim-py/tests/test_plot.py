"""geoswim.plot: the figures show the result's own numbers, and write the CLI's file names."""

from __future__ import annotations

import json
import pathlib
import subprocess

import numpy as np
import pytest

import geoswim
import geoswim.plot as gplot


@pytest.fixture(scope="module")
def grid() -> geoswim.ConnectionGrid:
    return geoswim.System.preset("purcell").connection_grid(13)


def test_connection_arrows_are_minus_a_rows_on_the_subgrid(grid: geoswim.ConnectionGrid) -> None:
    fig = gplot.connection(grid, arrows=5)
    assert len(fig.axes) == 3
    pick = np.array([0, 3, 6, 9, 12])  # 5 of 13 nodes per axis, ends included
    sub = np.ix_(pick, pick)
    for r, ax in enumerate(fig.axes):
        q = ax.collections[0]
        np.testing.assert_array_equal(np.asarray(q.U).ravel(), -grid.A[..., r, 0][sub].ravel())
        np.testing.assert_array_equal(np.asarray(q.V).ravel(), -grid.A[..., r, 1][sub].ravel())
        np.testing.assert_array_equal(q.XY[:, 0], grid.alpha1[sub].ravel())
        np.testing.assert_array_equal(q.XY[:, 1], grid.alpha2[sub].ravel())
    one = gplot.connection(grid, "theta")
    assert len(one.axes) == 1
    np.testing.assert_array_equal(
        np.asarray(one.axes[0].collections[0].U).ravel(), -grid.A[..., 2, 0].ravel()
    )


def test_ccf_colours_are_the_ccf_on_a_symmetric_scale(grid: geoswim.ConnectionGrid) -> None:
    fig = gplot.ccf(grid)
    panels = [ax for ax in fig.axes if ax.collections]
    limit = float(np.abs(grid.ccf).max())
    for r, ax in enumerate(panels[:3]):
        mesh = ax.collections[0]
        np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(13, 13), grid.ccf[..., r])
        assert mesh.get_clim() == (-limit, limit)
    with pytest.raises(ValueError, match="limit"):
        gplot.ccf(grid, limit=0.0)


def test_metric_ellipses_are_level_sets_of_the_metric(grid: geoswim.ConnectionGrid) -> None:
    fig = gplot.metric(grid, ellipses=4)
    patches = fig.axes[0].patches
    assert len(patches) == 16
    levels = []
    for p in patches:
        cx, cy = p.center
        i = int(np.argmin(np.abs(grid.alpha1[:, 0] - cx)))
        j = int(np.argmin(np.abs(grid.alpha2[0, :] - cy)))
        m = grid.metric[i, j]
        phi = np.radians(p.angle)
        a, b = p.width / 2, p.height / 2
        for s in np.linspace(0.0, 2 * np.pi, 7):
            d = np.array(
                [a * np.cos(s) * np.cos(phi) - b * np.sin(s) * np.sin(phi),
                 a * np.cos(s) * np.sin(phi) + b * np.sin(s) * np.cos(phi)]
            )
            levels.append(d @ m @ d)
    # every boundary point of every ellipse has the same cost d^T M d
    assert np.ptp(levels) < 1e-9 * max(levels), (min(levels), max(levels))


def test_gait_path_and_trajectory_are_the_results_samples(grid: geoswim.ConnectionGrid) -> None:
    system = geoswim.System.preset("purcell")
    g = geoswim.Gait.circle(radius=0.8)
    fig = gplot.gait(g, over=grid, samples=50)
    line = fig.axes[0].lines[0]
    alpha, _ = g.sample(np.linspace(0.0, 1.0, 50))
    np.testing.assert_array_equal(line.get_xdata(), alpha[:, 0])
    np.testing.assert_array_equal(line.get_ydata(), alpha[:, 1])
    r = geoswim.simulate(system, g)
    fig = gplot.trajectory(r)
    base, optimal = fig.axes[0].lines[:2]
    np.testing.assert_array_equal(base.get_xdata(), r.trajectory[:, 1])
    np.testing.assert_array_equal(base.get_ydata(), r.trajectory[:, 2])
    np.testing.assert_array_equal(optimal.get_xdata(), r.trajectory_optimal[:, 1])


def test_two_shape_variables_only_with_a_clear_error() -> None:
    chain = geoswim.System.preset("purcell")
    nd = geoswim.Gait.fourier([0.0, 0.0, 0.0], [[0.3], [0.2], [0.1]], [[0.0], [0.1], [0.2]])
    with pytest.raises(ValueError, match="two shape variables"):
        gplot.gait(nd)
    with pytest.raises(ValueError, match="row must be one of"):
        gplot.connection(chain.connection_grid(5), "z")


def test_writes_the_clis_connection_figures_by_its_names(
    grid: geoswim.ConnectionGrid, cli_binary: str, tmp_path: pathlib.Path
) -> None:
    names = gplot.write_connection_figures(grid, tmp_path / "py")
    for name in names:
        data = (tmp_path / "py" / name).read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 2000, name
    assert not list((tmp_path / "py").glob(".*tmp"))
    done = subprocess.run(
        [cli_binary, "connection", "--system", "purcell", "--grid", "13", "--out",
         str(tmp_path / "cli"), "--json"],
        capture_output=True, text=True, timeout=600, check=True,
    )
    cli_figures = sorted(
        p.name for p in (tmp_path / "cli").iterdir() if p.suffix == ".png"
    )
    assert sorted(names) == cli_figures, (names, cli_figures, json.loads(done.stdout).keys())


def test_the_datas_connection_and_ccf_draw_with_the_models_arrows_and_scale(
    tmp_path: pathlib.Path,
) -> None:
    system = geoswim.System.preset("piecewise")
    log = tmp_path / "lawnmower.mcap"
    geoswim.synth(
        system, geoswim.Gait.lawnmower((-3.0, -3.0), (3.0, 3.0), 9),
        period=20.0, periods=1.0, rate=120.0, noise_mm=0.1, seed=2, out=log,
    )
    fit = geoswim.empirical([log], grid=9)
    assert (~fit.supported).any() and fit.supported.any()
    fig = gplot.connection(fit, "x", model=system)
    data, model = fig.axes[0].collections[:2]
    # NaN (unsupported) nodes are masked arrows
    shown_u = np.where(np.ma.getmaskarray(np.ma.array(data.U, mask=data.Umask)), np.nan, data.U)
    np.testing.assert_array_equal(shown_u.ravel(), -fit.A[..., 0, 0].ravel())
    # the model's arrows: its own A at the data's nodes, on the data's arrow scale
    a1, a2 = np.meshgrid(fit.alpha1, fit.alpha2, indexing="ij")
    expected = np.array([-system.connection([p, q])[0, 0] for p, q in zip(a1.ravel(), a2.ravel())])
    np.testing.assert_allclose(np.asarray(model.U).ravel(), expected, rtol=0, atol=0)
    assert data.scale == model.scale
    # the data's CCF on the model's colour scale, unsupported nodes masked
    g = system.connection_grid(9, range=(-3.0, 3.0))
    limit = float(np.abs(g.ccf).max())
    with pytest.raises(ValueError, match="has none"):
        gplot.metric(fit)
    fig = gplot.ccf(fit, "x", limit=limit)
    quad = fig.axes[0].collections[0]
    assert quad.get_clim() == (-limit, limit)
    shown = np.ma.getmaskarray(quad.get_array()).reshape(fit.supported.shape)
    np.testing.assert_array_equal(shown, ~np.isfinite(fit.ccf[..., 0]))
