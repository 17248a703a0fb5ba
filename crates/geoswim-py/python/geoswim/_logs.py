"""Motion-capture logs (docs/interfaces.md section 5): :class:`Markers`, :class:`Rig`,
:class:`Log`, and :func:`read_log`, :func:`read_recording`, :func:`write_log`,
:func:`convert`.

A geoswim log is an MCAP file (ROS 2 profile) with one ``/mocap/markers``
message (``mocap4r2_msgs/msg/Markers``) per capture frame listing the visible
markers, and the metadata record ``geoswim.rig``. Positions are in metres,
world z up, the swimming plane x-y. The numbers come from the Rust crate
geoswim-datadriven, the same code as the CLI's ``geoswim convert``.

Units and layout: ``positions`` is (n frames, m markers, 3) float64 metres,
NaN where a marker was not seen (gaps are never zero-filled); stamps are
int64 nanoseconds; ``times`` is seconds from the first frame.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _geoswim
from ._system import FloatArray, StrPath

__all__ = [
    "Actuator",
    "Log",
    "Markers",
    "PoseTrack",
    "Rig",
    "States",
    "convert",
    "read_log",
    "read_recording",
    "write_log",
]

IntArray = npt.NDArray[np.int64]
UIntArray = npt.NDArray[np.uint64]
BoolArray = npt.NDArray[np.bool_]
U8Array = npt.NDArray[np.uint8]


# ------------------------------------------------------------------------------- rig


@dataclass(frozen=True)
class Actuator:
    """One actuator (a constant-curvature segment, or a link) and its markers.

    Attributes:
        name: e.g. ``"a1"``.
        markers: marker labels on this actuator, tail first.
        marker_s: reference arc-length position of each marker on the backbone,
            in body lengths, s in [-1/2, 1/2], increasing tail to head.
    """

    name: str
    markers: Tuple[str, ...]
    marker_s: Tuple[float, ...]

    def to_dict(self) -> Dict[str, Any]:
        """``{"name", "markers", "marker_s"}`` (the JSON object of the record)."""
        return {"name": self.name, "markers": list(self.markers), "marker_s": list(self.marker_s)}


@dataclass(frozen=True)
class Rig:
    """The marker rig of a recording: which markers sit on which actuator, and where
    (the ``geoswim.rig`` record, docs/interfaces.md section 5).

    Constructing one validates it (version ``"1"``, positive length, >= 1 actuator,
    >= 3 markers each for ``piecewise-circle-fit`` or 2 for ``link-angles``,
    ``marker_s`` increasing inside [-1/2, 1/2], unique marker names); a bad rig
    raises :class:`RigError` naming the field. Rigs are immutable, compare by
    value and pickle.

    Attributes:
        version: ``"1"``.
        shape_model: ``"piecewise-circle-fit"`` (one circle per actuator; shape =
            curvatures) or ``"link-angles"`` (one link per actuator; shape = joint angles).
        body_length_m: reference body length in metres.
        actuators: tail first.
    """

    version: str
    shape_model: str
    body_length_m: float
    actuators: Tuple[Actuator, ...]

    def __post_init__(self) -> None:
        _geoswim.rig_validate(self.to_dict())

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Rig:
        """A rig from the dict of its fields (as :meth:`to_dict`); unknown keys are
        :class:`RigError`."""
        return cls._from_native(_geoswim.rig_validate(dict(d)))

    @classmethod
    def _from_native(cls, d: Mapping[str, Any]) -> Rig:
        return cls(
            version=str(d["version"]),
            shape_model=str(d["shape_model"]),
            body_length_m=float(d["body_length_m"]),
            actuators=tuple(
                Actuator(
                    name=str(a["name"]),
                    markers=tuple(str(m) for m in a["markers"]),
                    marker_s=tuple(float(s) for s in a["marker_s"]),
                )
                for a in d["actuators"]
            ),
        )

    @classmethod
    def from_toml(cls, path: StrPath) -> Rig:
        """A rig file (TOML with the fields of the record; unknown keys are errors).

        Raises:
            FileNotFoundError, PermissionError, OSError: the file cannot be read.
            RigError: it does not parse or the rig is inconsistent.
        """
        return cls._from_native(_geoswim.rig_from_toml(os.fspath(path)))

    @classmethod
    def piecewise_default(cls, n: int, body_length_m: float) -> Rig:
        """The rig ``geoswim synth`` uses for an n-actuator piecewise snake: equal
        actuators tail to head, markers ``a{i}:0..2`` at 1/10, 1/2 and 9/10 of each."""
        return cls._from_native(_geoswim.rig_piecewise_default(n, float(body_length_m)))

    def to_dict(self) -> Dict[str, Any]:
        """``{"version", "shape_model", "body_length_m", "actuators": [...]}``."""
        return {
            "version": self.version,
            "shape_model": self.shape_model,
            "body_length_m": self.body_length_m,
            "actuators": [a.to_dict() for a in self.actuators],
        }

    def to_metadata(self) -> Dict[str, str]:
        """The ``geoswim.rig`` metadata record (all values strings, ``actuators`` JSON)."""
        return _geoswim.rig_metadata(self.to_dict())

    @property
    def marker_labels(self) -> Tuple[str, ...]:
        """All marker labels, actuator by actuator."""
        return tuple(m for a in self.actuators for m in a.markers)

    @property
    def n_shape(self) -> int:
        """Shape variables measured: one per actuator (circle fits), or actuators - 1 (links)."""
        n = len(self.actuators)
        return n if self.shape_model == "piecewise-circle-fit" else max(n - 1, 0)


RigLike = Union[Rig, StrPath, Mapping[str, Any]]
"""A :class:`Rig`, the path of a rig TOML file, or the dict of a rig."""


def _rig_dict(rig: Optional[RigLike]) -> Optional[Dict[str, Any]]:
    if rig is None:
        return None
    if isinstance(rig, Rig):
        return rig.to_dict()
    if isinstance(rig, Mapping):
        return Rig.from_dict(rig).to_dict()
    return Rig.from_toml(rig).to_dict()


# --------------------------------------------------------------------------- markers


@dataclass(frozen=True, eq=False)
class Markers:
    """Marker trajectories: a table of n frames x m markers.

    Attributes:
        labels: the m marker names (unique).
        stamps_ns: (n,) int64 capture time of each frame, nanoseconds.
        frame_numbers: (n,) uint64 source frame numbers.
        positions: (n, m, 3) float64 metres (world z up after conversion); NaN
            in all three coordinates where the marker was not seen.
        labels_stable: whether a label names the same physical marker in every frame.
        rate_hz: nominal frame rate stated by the source, or None.
        provenance: ``source_format``, ``source_file``, ``source_units``,
            ``up_axis`` and ``details`` (a dict of strings).
    """

    labels: Tuple[str, ...]
    stamps_ns: IntArray
    frame_numbers: UIntArray
    positions: FloatArray
    labels_stable: bool = True
    rate_hz: Optional[float] = None
    provenance: Dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_arrays(
        cls,
        labels: Sequence[str],
        stamps_ns: npt.ArrayLike,
        positions: npt.ArrayLike,
        *,
        frame_numbers: Optional[npt.ArrayLike] = None,
        labels_stable: bool = True,
        rate_hz: Optional[float] = None,
        provenance: Optional[Mapping[str, Any]] = None,
    ) -> Markers:
        """Markers from array-likes (copied): ``positions`` (n, m, 3) metres, NaN =
        not seen; ``frame_numbers`` default 0..n-1."""
        stamps = np.array(stamps_ns, dtype=np.int64).reshape(-1)
        pos = np.array(positions, dtype=np.float64)
        frames = (
            np.arange(stamps.shape[0], dtype=np.uint64)
            if frame_numbers is None
            else np.array(frame_numbers, dtype=np.uint64).reshape(-1)
        )
        prov: Dict[str, Any] = {
            "source_format": "python",
            "source_file": "",
            "source_units": "m",
            "up_axis": "z",
            "details": {},
        }
        if provenance is not None:
            prov.update(provenance)
        return cls(tuple(labels), stamps, frames, pos, bool(labels_stable), rate_hz, prov)

    @classmethod
    def _from_native(cls, d: Mapping[str, Any]) -> Markers:
        return cls(
            labels=tuple(d["labels"]),
            stamps_ns=d["stamps_ns"],
            frame_numbers=d["frame_numbers"],
            positions=d["positions"],
            labels_stable=bool(d["labels_stable"]),
            rate_hz=d["rate_hz"],
            provenance=dict(d["provenance"]),
        )

    def _to_native(self) -> Dict[str, Any]:
        prov: Dict[str, Any] = {
            "source_format": "",
            "source_file": "",
            "source_units": "",
            "up_axis": "",
            "details": {},
        }
        prov.update(self.provenance)
        details: Mapping[str, Any] = prov["details"]
        prov["details"] = {str(k): str(v) for k, v in details.items()}
        return {
            "labels": list(self.labels),
            "stamps_ns": np.ascontiguousarray(self.stamps_ns, dtype=np.int64),
            "frame_numbers": np.ascontiguousarray(self.frame_numbers, dtype=np.uint64),
            "positions": np.ascontiguousarray(self.positions, dtype=np.float64),
            "labels_stable": bool(self.labels_stable),
            "rate_hz": None if self.rate_hz is None else float(self.rate_hz),
            "provenance": prov,
        }

    @property
    def n_frames(self) -> int:
        """Number of frames n."""
        return int(self.stamps_ns.shape[0])

    @property
    def n_markers(self) -> int:
        """Number of markers m."""
        return len(self.labels)

    @property
    def times(self) -> FloatArray:
        """(n,) seconds from the first frame, ``(stamps_ns - stamps_ns[0]) * 1e-9``."""
        if self.n_frames == 0:
            return np.zeros(0, dtype=np.float64)
        t: FloatArray = (self.stamps_ns - self.stamps_ns[0]).astype(np.float64) * 1e-9
        return t

    @property
    def visible(self) -> BoolArray:
        """(n, m) whether each marker was seen in each frame (all coordinates finite)."""
        seen: BoolArray = np.all(np.isfinite(self.positions), axis=-1)
        return seen

    def marker(self, label: str) -> FloatArray:
        """(n, 3) trajectory of one marker (KeyError if unknown)."""
        try:
            j = self.labels.index(label)
        except ValueError:
            raise KeyError(label) from None
        return np.array(self.positions[:, j, :])

    def __repr__(self) -> str:
        return (
            f"<geoswim.Markers {self.n_frames} frames x {self.n_markers} markers"
            f" ({self.provenance.get('source_format', '?')})>"
        )


@dataclass(frozen=True, eq=False)
class States:
    """``/geoswim/state`` messages (per-frame swimmer states) as arrays, frame-major.

    Attributes: ``stamps_ns`` (n,) int64; ``frame_numbers`` (n,) uint64; ``pose``
    (n, 3) (x, y [m], theta [rad]); ``body_velocity`` (n, 3) (v_x, v_y [m/s],
    omega [rad/s]); ``shape``, ``shape_velocity`` (n, m); ``arc_length`` (n, a)
    metres; ``gait_phase`` (n,); ``gait_id`` (n,) uint16; ``quality`` (n,) uint8 bits.
    """

    stamps_ns: IntArray
    frame_numbers: UIntArray
    pose: FloatArray
    body_velocity: FloatArray
    shape: FloatArray
    shape_velocity: FloatArray
    arc_length: FloatArray
    gait_phase: FloatArray
    gait_id: npt.NDArray[np.uint16]
    quality: U8Array

    def __len__(self) -> int:
        return int(self.stamps_ns.shape[0])


@dataclass(frozen=True, eq=False)
class PoseTrack:
    """A rigid-body pose track (``RigidBodies``, ``PoseStamped`` or TF channels):
    ``stamps_ns`` (n,), ``positions`` (n, 3) metres, ``orientations_xyzw`` (n, 4)."""

    name: str
    stamps_ns: IntArray
    positions: FloatArray
    orientations_xyzw: FloatArray


@dataclass(frozen=True, eq=False)
class Log:
    """An MCAP log as read by :func:`read_log`.

    Attributes:
        path: the file read.
        markers: the marker channel, or None if the log has none.
        rig: the ``geoswim.rig`` record, or None.
        states: the ``/geoswim/state`` messages (possibly empty).
        poses: rigid-body pose tracks.
        metadata: every metadata record, ``{name: {key: value}}``.
        channels: one dict per channel: ``topic``, ``schema_name``,
            ``schema_encoding``, ``message_encoding``, ``message_count``.
    """

    path: Optional[str]
    markers: Optional[Markers]
    rig: Optional[Rig]
    states: States
    poses: List[PoseTrack]
    metadata: Dict[str, Dict[str, str]]
    channels: List[Dict[str, Any]]

    def _source(self) -> Dict[str, Any]:
        return {
            "path": self.path,
            "markers": None if self.markers is None else self.markers._to_native(),
            "rig": None if self.rig is None else self.rig.to_dict(),
        }

    def __repr__(self) -> str:
        what = repr(self.markers) if self.markers is not None else "no markers"
        return f"<geoswim.Log {self.path!r}: {what}, {len(self.states)} states>"


# ------------------------------------------------------------------------- functions


def read_log(path: StrPath) -> Log:
    """Read an MCAP log: the geoswim layout, or what real recorders write
    (older ``Marker`` layouts, ``RigidBodies``, ``PointCloud2``, ``PoseStamped``, TF).

    Raises:
        FileNotFoundError, PermissionError, OSError: the file cannot be read.
        LogError: not MCAP, truncated or corrupt (naming the byte offset), or a
            schema that cannot be decoded (naming the channel and field).
        RigError: a ``geoswim.rig`` record that is incomplete or inconsistent.
    """
    p = os.fspath(path)
    d = _geoswim.read_log(p)
    s = d["states"]
    return Log(
        path=p,
        markers=None if d["markers"] is None else Markers._from_native(d["markers"]),
        rig=None if d["rig"] is None else Rig._from_native(d["rig"]),
        states=States(
            stamps_ns=s["stamps_ns"],
            frame_numbers=s["frame_numbers"],
            pose=s["pose"],
            body_velocity=s["body_velocity"],
            shape=s["shape"],
            shape_velocity=s["shape_velocity"],
            arc_length=s["arc_length"],
            gait_phase=s["gait_phase"],
            gait_id=s["gait_id"],
            quality=s["quality"],
        ),
        poses=[
            PoseTrack(p["name"], p["stamps_ns"], p["positions"], p["orientations_xyzw"])
            for p in d["poses"]
        ],
        metadata={k: dict(v) for k, v in d["metadata"].items()},
        channels=[dict(c) for c in d["channels"]],
    )


def read_recording(
    path: StrPath,
    format: Optional[str] = None,
    units: Optional[str] = None,
    *,
    lenient: bool = False,
) -> Markers:
    """Read a Motive CSV, Vicon CSV, C3D or tidy CSV recording (as recorded: not cleaned,
    axes as in the file; positions converted to metres).

    Args:
        format: ``"motive-csv"``, ``"vicon-csv"``, ``"c3d"`` or ``"tidy-csv"``
            (default: detected from the content).
        units: length unit of the file (``m``, ``cm``, ``mm``, ``in``), overriding
            what it declares.
        lenient: accept known, harmless deviations (a Motive CSV whose time column
            disagrees with frame / rate: the frame numbers decide, with a warning).

    Raises:
        FileNotFoundError, PermissionError, OSError; LogError (naming the line or
        byte); ConfigError (unknown format or unit).
    """
    return Markers._from_native(
        _geoswim.read_recording(os.fspath(path), format, units, lenient)
    )


def write_log(
    path: StrPath,
    markers: Markers,
    rig: Optional[RigLike] = None,
    compression: str = "zstd",
    *,
    metadata: Optional[Mapping[str, str]] = None,
) -> None:
    """Write a geoswim log (atomically): one ``/mocap/markers`` message per frame
    listing the visible markers, the ``geoswim`` metadata record (provenance,
    plus ``metadata``) and, if given, the ``geoswim.rig`` record.

    Args:
        compression: ``"zstd"``, ``"lz4"`` or ``"none"``.

    Raises:
        DataError: inconsistent markers (a point partly NaN, duplicate labels).
        RigError, ConfigError, OSError.
    """
    _geoswim.write_log(
        os.fspath(path),
        markers._to_native(),
        _rig_dict(rig),
        compression,
        None if metadata is None else {str(k): str(v) for k, v in metadata.items()},
    )


def convert(
    input: StrPath,
    output: StrPath,
    format: Optional[str] = None,
    units: Optional[str] = None,
    up: str = "auto",
    rig: Optional[RigLike] = None,
    *,
    compression: str = "zstd",
    lenient: bool = False,
) -> Dict[str, Any]:
    """``geoswim convert IN OUT.mcap``: any supported recording (Motive CSV, Vicon
    CSV, C3D, tidy CSV or a foreign MCAP) to a geoswim log, byte for byte the
    file the CLI writes.

    Units become metres and the world z axis up (``up``: ``auto``, ``x``, ``y``
    or ``z``; with ``auto`` the declared axis is checked against the principal
    plane of the markers); frames are sorted and exact duplicates dropped;
    gaps stay gaps. ``format="mcap"`` forces reading the input as MCAP.

    Returns:
        the CLI's ``--json`` summary: ``input``, ``output``, ``format``,
        ``frames``, ``markers``, ``labels_stable``, ``rate_hz``,
        ``source_units``, ``axis_map``, ``up_axis_source``, ``planarity``,
        ``duplicates_dropped``, ``reordered``, ``warnings``.

    Raises:
        LogError: unreadable input, or an MCAP without a marker channel.
        RigError: a bad rig, or one naming a marker the recording lacks.
    """
    rig_path: Optional[str] = None
    rig_d: Optional[Dict[str, Any]] = None
    if isinstance(rig, (str, os.PathLike)):
        rig_path = os.fspath(rig)
    else:
        rig_d = _rig_dict(rig)
    summary: Dict[str, Any] = json.loads(_geoswim.convert(
        os.fspath(input),
        os.fspath(output),
        format,
        units,
        up,
        rig_d,
        rig_path,
        compression,
        lenient,
    ))
    return summary
