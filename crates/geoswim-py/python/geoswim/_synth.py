"""``geoswim.synth``: a simulated robot filmed by a simulated recorder (``geoswim synth``)."""

from __future__ import annotations

import json
import operator
import os
from dataclasses import dataclass
from typing import Any, Dict, Optional

from . import _geoswim
from ._gait import Gait
from ._logs import IntArray, Markers, Rig, RigLike, _rig_dict
from ._system import FloatArray, StrPath, System

__all__ = ["SynthResult", "synth"]


@dataclass(frozen=True, eq=False)
class SynthResult:
    """What :func:`synth` recorded, and the truth behind it.

    The robot follows the model, ``xi = -A(alpha) alpha_dot`` with ``g_dot = g xi^``;
    markers are rendered from its backbone, then noise, dropouts and stamp
    jitter are drawn from the seeded generator.

    Attributes:
        markers: what the recorder gave (noise, NaN gaps, jittered stamps).
        rig: the marker rig (also written as ``geoswim.rig``).
        path: the log written, or None.
        stamps_ns: (n,) true frame instants, ns.
        pose: (n, 3) true pose (x, y [m], theta [rad]) of the base frame.
        body_velocity: (n, 3) true body velocity (v_x, v_y [m/s], omega [rad/s]).
        shape: (n, m) true shape alpha (rad per body length for curvatures).
        shape_velocity: (n, m) true alpha_dot per second.
        arc_length: (n, actuators) physical arc length of each actuator, metres.
        summary: the JSON of ``geoswim synth --json`` (``log``, ``system``, ``frames``,
            ``markers``, ``visible_fraction``, ``rate_hz``, ``seed``); ``log`` is None when
            nothing was written.
    """

    markers: Markers
    rig: Rig
    path: Optional[str]
    stamps_ns: IntArray
    pose: FloatArray
    body_velocity: FloatArray
    shape: FloatArray
    shape_velocity: FloatArray
    arc_length: FloatArray
    summary: Dict[str, Any]

    @property
    def times(self) -> FloatArray:
        """(n,) true times in seconds from the first frame."""
        t: FloatArray = (self.stamps_ns - self.stamps_ns[0]).astype("float64") * 1e-9
        return t


def synth(
    system: System,
    gait: Gait,
    rig: Optional[RigLike] = None,
    period: float = 1.0,
    periods: float = 4.0,
    rate: float = 120.0,
    noise_mm: float = 0.0,
    dropout_rate: float = 0.0,
    dropout_frames: float = 3.0,
    jitter_ms: float = 0.0,
    up: str = "z",
    seed: int = 1,
    out: Optional[StrPath] = None,
    *,
    body_length: float = 0.22,
) -> SynthResult:
    """Simulate ``system`` executing ``gait`` and record it as a mocap system would:
    ``geoswim synth`` with the same flags (``--period``, ``--periods``, ``--rate``,
    ``--noise-mm``, ``--dropout-rate``, ``--dropout-frames``, ``--jitter-ms``,
    ``--up``, ``--seed``, ``--rig``, ``--body-length``).

    Args:
        rig: the marker rig (default :meth:`Rig.piecewise_default` with
            ``body_length`` metres; its ``body_length_m`` scales the model).
        period: seconds per gait period; periods: periods recorded; rate: Hz.
        noise_mm: Gaussian marker noise (standard deviation per coordinate), mm.
        dropout_rate: probability per marker and frame that a dropout starts,
            in [0, 1); dropout_frames: mean dropout length (geometric), frames.
        jitter_ms: stamp jitter (standard deviation), ms.
        up: ``"z"`` (geoswim) or ``"y"`` (as Motive records).
        seed: the same seed gives the same recording.
        out: write the log here (byte for byte the CLI's file with ``--out``).

    Raises:
        ConfigError: a setting outside its domain. RigError: a bad rig.
    """
    p = None if out is None else os.fspath(out)
    d = _geoswim.synth(
        system._inner,
        gait._inner,
        rig=_rig_dict(rig),
        body_length=float(body_length),
        period=float(period),
        periods=float(periods),
        rate=float(rate),
        noise_mm=float(noise_mm),
        dropout_rate=float(dropout_rate),
        dropout_frames=float(dropout_frames),
        jitter_ms=float(jitter_ms),
        up=up,
        seed=operator.index(seed),
        out=p,
    )
    t = d["truth"]
    return SynthResult(
        markers=Markers._from_native(d["markers"]),
        rig=Rig._from_native(d["rig"]),
        path=p,
        stamps_ns=t["stamps_ns"],
        pose=t["pose"],
        body_velocity=t["body_velocity"],
        shape=t["shape"],
        shape_velocity=t["shape_velocity"],
        arc_length=t["arc_length"],
        summary=json.loads(d["summary"]),
    )
