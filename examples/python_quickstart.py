"""geoswim from Python, notebook style: a connection field, a circle gait, an optimal gait.

    python examples/python_quickstart.py [OUT_DIR]      (or GEOSWIM_EXAMPLE_OUT=OUT_DIR)

Saves ``quickstart.png`` in OUT_DIR (default: the current directory). Needs
matplotlib; uses the non-interactive Agg backend. Run end to end by
crates/geoswim-py/tests/test_examples.py.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import geoswim  # noqa: E402

# %% The Purcell swimmer and its local connection, xi = -A(alpha) alpha_dot
system = geoswim.System.preset("purcell")
grid = system.connection_grid(15, range=(-2.5, 2.5))
print("A at the straight shape:\n", system.connection([0.0, 0.0]))

# %% A circle gait, simulated: displacement, BVI, cost, efficiency
circle = geoswim.Gait.circle(radius=1.0)
sim = geoswim.simulate(system, circle, coords_nodes=15)
print("circle: displacement", sim.displacement, "cost", sim.cost, "efficiency", dict(sim.efficiency))

# %% The most efficient gait along x (minimum-perturbation coordinates)
best = geoswim.optimize(system, "efficiency", "x", order=2, coords=sim.coords)
print(f"optimal gait: {best.status} after {best.iterations} steps, efficiency x = {best.efficiency['x']:.5f}")
opt = geoswim.simulate(system, best.gait, coords=sim.coords)

# %% One figure: the x row of A as a quiver, DA_x with both gaits, the trajectories
fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
ax = axes[0]
# -A, as `geoswim connection` plots it: the arrow is the shape velocity that moves the body
# fastest along +x (xi_x = -A_x . alpha_dot)
ax.quiver(grid.alpha1, grid.alpha2, -grid.A[:, :, 0, 0], -grid.A[:, :, 0, 1])
ax.set_title("-A, x row: xi_x = -A_x . alpha_dot")
ax = axes[1]
ccf = sim.coords.grid(41, range=(-2.5, 2.5))
mesh = ax.pcolormesh(ccf.alpha1, ccf.alpha2, ccf.ccf[:, :, 0], shading="auto", cmap="RdBu_r")
fig.colorbar(mesh, ax=ax)
t = np.linspace(0.0, 1.0, 201)
for gait, label in ((circle, "circle"), (best.gait, "optimal")):
    a, _ = gait.sample(t)
    ax.plot(a[:, 0], a[:, 1], label=label)
ax.legend()
ax.set_title("DA_x in optimal coordinates, with the gaits")
ax = axes[2]
for r, label in ((sim, "circle"), (opt, "optimal")):
    ax.plot(r.trajectory_optimal[:, 1], r.trajectory_optimal[:, 2], label=label)
ax.set_aspect("equal", adjustable="datalim")
ax.legend()
ax.set_title("x-y over one period (optimal coordinates)")
for ax in axes[:2]:  # Purcell's shape variables are joint angles
    ax.set_xlabel("alpha_1 (rad)")
    ax.set_ylabel("alpha_2 (rad)")
fig.tight_layout()

out = Path(sys.argv[1] if len(sys.argv) > 1 else os.environ.get("GEOSWIM_EXAMPLE_OUT", "."))
out.mkdir(parents=True, exist_ok=True)
fig.savefig(out / "quickstart.png", dpi=80)
print("wrote", out / "quickstart.png")
