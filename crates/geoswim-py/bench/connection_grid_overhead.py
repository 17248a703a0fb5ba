"""Overhead of ``System.connection_grid`` called from Python over the same call in Rust.

Times ``geoswim.System.preset(P).connection_grid(N)`` (A, M and the CCF on the
preset's default N x N window, in parallel, without the GIL) against the Rust
example ``connection_grid_timing`` (``System::field`` on the same grid with the
same contents), median of R runs each after one warm-up, and prints the ratio.

    python crates/geoswim-py/bench/connection_grid_overhead.py [PRESET] [N] [REPEATS]

The Rust timing comes from ``$GEOSWIM_GRID_TIMING_BIN`` if set, else from
``cargo run --release -p geoswim-py --example connection_grid_timing``
(run from the repository root). Not a unit test: timings depend on the machine.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import geoswim


def rust_median(preset: str, n: int, repeats: int) -> float:
    args = [preset, str(n), str(repeats)]
    binary = os.environ.get("GEOSWIM_GRID_TIMING_BIN")
    if binary:
        cmd = [binary, *args]
    else:
        cmd = ["cargo", "run", "-q", "--release", "-p", "geoswim-py", "--example", "connection_grid_timing", "--", *args]
    root = Path(__file__).resolve().parents[3]
    out = subprocess.run(cmd, cwd=root, check=True, capture_output=True, text=True).stdout
    return float(json.loads(out.strip().splitlines()[-1])["median_s"])


def python_median(preset: str, n: int, repeats: int) -> float:
    system = geoswim.System.preset(preset)
    system.connection_grid(n)  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        system.connection_grid(n)
        times.append(time.perf_counter() - t)
    times.sort()
    return times[len(times) // 2]


def main() -> None:
    preset = sys.argv[1] if len(sys.argv) > 1 else "serpenoid"
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 101
    repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 7
    # alternate the two sides so that machine load affects both alike
    rust, py = [], []
    for _ in range(3):
        rust.append(rust_median(preset, n, repeats))
        py.append(python_median(preset, n, repeats))
    r, p = sorted(rust)[1], sorted(py)[1]
    print(f"{preset} {n}x{n} grid (A, M, CCF), median of {repeats} runs x 3 rounds:")
    print(f"  Rust   System::field           {r * 1e3:9.2f} ms")
    print(f"  Python System.connection_grid  {p * 1e3:9.2f} ms")
    print(f"  ratio Python / Rust = {p / r:.4f}  (overhead {100 * (p / r - 1):+.2f} %)")


if __name__ == "__main__":
    main()
