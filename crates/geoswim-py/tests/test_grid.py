"""connection_grid: layout, defaults, bit-for-bit agreement with point evaluations, threads."""

from __future__ import annotations

import _thread
import threading
import time
from typing import List

import numpy as np
import pytest

import geoswim


@pytest.fixture(scope="module")
def piecewise() -> geoswim.System:
    return geoswim.System.preset("piecewise", elongation="quadratic:0.05")


def test_layout_and_defaults() -> None:
    s = geoswim.System.preset("purcell")
    n = 9
    g = s.connection_grid(n)
    assert isinstance(g, geoswim.ConnectionGrid) and g.n == n
    assert g.alpha1.shape == g.alpha2.shape == (n, n)
    assert g.A.shape == (n, n, 3, 2)
    assert g.metric.shape == (n, n, 2, 2)
    assert g.ccf.shape == (n, n, 3)
    for arr in g.to_dict().values():
        assert arr.dtype == np.float64 and arr.flags.c_contiguous
    (lo1, hi1), (lo2, hi2) = s.default_range
    ref1, ref2 = np.meshgrid(np.linspace(lo1, hi1, n), np.linspace(lo2, hi2, n), indexing="ij")
    np.testing.assert_allclose(g.alpha1, ref1, rtol=0, atol=1e-14)
    np.testing.assert_allclose(g.alpha2, ref2, rtol=0, atol=1e-14)
    assert (g.alpha1[0, 0], g.alpha1[-1, 0], g.alpha2[0, -1]) == (lo1, hi1, hi2)


def test_ranges(piecewise: geoswim.System) -> None:
    g = piecewise.connection_grid(5, range=(-1.0, 3.0))
    assert np.array_equal(g.alpha1[:, 0], [-1.0, 0.0, 1.0, 2.0, 3.0])
    assert np.array_equal(g.alpha2[0, :], [-1.0, 0.0, 1.0, 2.0, 3.0])
    h = piecewise.connection_grid(3, range=[(0.0, 1.0), (-4.0, 4.0)])
    assert np.array_equal(h.alpha1[:, 0], [0.0, 0.5, 1.0])
    assert np.array_equal(h.alpha2[0, :], [-4.0, 0.0, 4.0])
    assert np.array_equal(piecewise.connection_grid(3, range=np.array([0, 1])).alpha1[:, 0], [0.0, 0.5, 1.0])


@pytest.mark.parametrize("name", geoswim.PRESETS)
def test_grid_equals_point_evaluations_bit_for_bit(name: str) -> None:
    s = geoswim.System.preset(name)
    g = s.connection_grid(6)
    for i in range(g.n):
        for j in range(g.n):
            alpha = [g.alpha1[i, j], g.alpha2[i, j]]
            assert np.array_equal(g.A[i, j], s.connection(alpha)), (i, j)
            assert np.array_equal(g.metric[i, j], s.metric(alpha)), (i, j)
            assert np.array_equal(g.ccf[i, j], s.ccf(alpha)), (i, j)


def test_large_grid_spans_several_chunks(piecewise: geoswim.System) -> None:
    """More points than one chunk (2048): chunking must not change the layout."""
    n = 51
    g = piecewise.connection_grid(n, range=(-2.0, 2.0))
    rng = np.random.default_rng(0)
    for i, j in rng.integers(0, n, size=(25, 2)):
        alpha = [g.alpha1[i, j], g.alpha2[i, j]]
        assert np.array_equal(g.A[i, j], piecewise.connection(alpha))
        assert np.array_equal(g.ccf[i, j], piecewise.ccf(alpha))
    assert np.array_equal(g.A[-1, -1], piecewise.connection([2.0, 2.0]))


def test_m_not_two_gives_the_m_dimensional_grid() -> None:
    # m = 3: the N^3 grid (test_ndim.py checks it against the CLI); the native 2-D call refuses
    links = geoswim.System.from_toml_string('version = 1\n[curvature]\ntype = "links"\nlengths = [1.0, 1.0, 1.0, 1.0]\n')
    g = links.connection_grid(5, range=(-1.0, 1.0))
    assert isinstance(g, geoswim.ConnectionGridNd) and g.ccf.shape == (5, 5, 5, 3, 3)
    assert np.array_equal(g.A[1, 2, 3], links.connection([-0.5, 0.0, 0.5]))
    with pytest.raises(ValueError, match="2 shape variables"):
        links._inner.connection_grid(5)  # the native 2-D check


def test_concurrent_grids_release_the_gil(piecewise: geoswim.System) -> None:
    """Two grids in threads agree with a serial one, and the main thread keeps running."""
    expected = piecewise.connection_grid(41)
    results: List[geoswim.ConnectionGrid] = []

    def work() -> None:
        results.append(piecewise.connection_grid(41))

    threads = [threading.Thread(target=work) for _ in range(2)]
    ticks = 0
    start = time.perf_counter()
    for t in threads:
        t.start()
    while any(t.is_alive() for t in threads):
        ticks += 1  # only advances while the workers do not hold the GIL
        time.sleep(0.001)
    elapsed = time.perf_counter() - start
    for t in threads:
        t.join()
    assert len(results) == 2
    for r in results:
        assert np.array_equal(r.A, expected.A) and np.array_equal(r.ccf, expected.ccf)
    if elapsed > 0.1:
        assert ticks >= 10, f"main thread starved for {elapsed:.2f} s: the GIL was held"


def test_ctrl_c_stops_a_long_grid(piecewise: geoswim.System) -> None:
    """KeyboardInterrupt stops the grid itself, not only the wait for it.

    Deterministic (no timer in the test): the first progress report (at most 50 ms into
    the grid, which takes seconds) raises SIGINT's flag (``_thread.interrupt_main``); the
    call must end with KeyboardInterrupt after that one report, with the grid unfinished."""
    n = 201  # 40401 points
    calls: list[tuple[int, int]] = []

    def interrupt_at_first_report(done: int, total: int) -> None:
        calls.append((done, total))
        if len(calls) == 1:
            _thread.interrupt_main()

    with pytest.raises(KeyboardInterrupt):
        piecewise.connection_grid(n, progress=interrupt_at_first_report)
    assert len(calls) == 1, calls
    done, total = calls[0]
    assert total == n * n and 0 < done < total, calls


def test_progress_counts_up_to_the_total_and_its_exception_ends_the_grid(
    piecewise: geoswim.System,
) -> None:
    n = 60
    calls: list[tuple[int, int]] = []
    g = piecewise.connection_grid(n, progress=lambda done, total: calls.append((done, total)))
    assert calls, "no progress report"
    assert calls[-1] == (n * n, n * n), calls
    assert all(t == n * n for _, t in calls), calls
    assert [d for d, _ in calls] == sorted({d for d, _ in calls}), calls
    np.testing.assert_array_equal(g.A, piecewise.connection_grid(n).A)

    def fail(done: int, total: int) -> None:
        raise RuntimeError(f"stop at {done}/{total}")

    with pytest.raises(RuntimeError, match=f"stop at [0-9]+/{n * n}"):
        piecewise.connection_grid(n, progress=fail)


def test_n_must_be_an_integer(piecewise: geoswim.System) -> None:
    with pytest.raises(TypeError):
        piecewise.connection_grid(5.5)  # type: ignore[arg-type]
    assert piecewise.connection_grid(np.int64(3)).n == 3
