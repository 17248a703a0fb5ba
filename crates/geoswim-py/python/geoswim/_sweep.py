"""The extensibility sweep (thesis §3.3–3.4): :class:`SweepConfig` and :func:`sweep`.

For every curvature model x elongation kind the coefficient b of
``lambda = 1 + b kappa^2`` (quadratic) or ``lambda = 1 + b |kappa|`` (absolute)
runs from 0 to ``b_max`` in ``steps`` values; at each b the gait of maximum
efficiency ``D_dir / C`` is optimised (seeded from the previous b's optimum),
and so is that of the RMS-length inextensible twin, whose body length is
``L_rms = sqrt(<L(alpha(t))^2>)`` along the extensible optimum. Computed by
geoswim-core (``sweep.rs``).

Distributing a sweep: the (system, kind) chains are independent, and within a
chain every b is seeded from the previous one, so a chain is the unit of work.
:meth:`SweepConfig.chains` splits a configuration into one configuration per
chain; ``sweep`` runs each anywhere (configurations and results pickle), and
:meth:`SweepTable.combine` puts the rows back in the order of the serial run.
The numbers are the same bit for bit.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

from . import _geoswim
from ._gait import Gait
from ._results import _report
from ._system import System

__all__ = ["SweepConfig", "SweepOptimum", "SweepRow", "SweepTable", "rms_length", "sweep"]

StrPath = Union[str, "os.PathLike[str]"]

_DEFAULT: Dict[str, Any] = _geoswim.sweep_config_default()


def _window_from(value: Any) -> Union[str, Tuple[float, float]]:
    """A sweep file's ``window``: a name, or ``[lo, hi]`` as a tuple."""
    if isinstance(value, str):
        return value
    return tuple(float(v) for v in value)  # type: ignore[return-value]


@dataclass(frozen=True)
class SweepConfig:
    """A sweep (the fields of a sweep file, ``version = 1``); every field has the
    default of ``geoswim sweep``. Validated on construction (ConfigError naming
    the field); immutable, hashable, picklable.

    Attributes:
        systems: curvature models, ``"piecewise"`` and/or ``"serpenoid"``.
        elongations: ``"quadratic"`` and/or ``"absolute"``.
        b_max_quadratic: largest b of ``lambda = 1 + b kappa^2``.
        b_max_absolute: largest b of ``lambda = 1 + b |kappa|``.
        steps: b values from 0 to b_max inclusive.
        coords_nodes: finite-element nodes per axis of the optimal coordinates.
        direction: ``"x"``, ``"y"`` or ``"theta"``.
        order: Fourier harmonics per shape variable of the gaits.
        window: shape window of every optimisation: ``"preset"`` (each preset's
            own, the default), ``"thesis"`` (the thesis's sysplotter windows,
            growing with b) or ``(lo, hi)``.
        drag_ratio: lateral:longitudinal drag ratio of every system, or None
            for the presets' own (2); the thesis's §3.1.2 model uses 1.8.
    """

    systems: Tuple[str, ...] = tuple(_DEFAULT["systems"])
    elongations: Tuple[str, ...] = tuple(_DEFAULT["elongations"])
    b_max_quadratic: float = float(_DEFAULT["b_max"]["quadratic"])
    b_max_absolute: float = float(_DEFAULT["b_max"]["absolute"])
    steps: int = int(_DEFAULT["steps"])
    coords_nodes: int = int(_DEFAULT["coords_nodes"])
    direction: str = str(_DEFAULT["direction"])
    order: int = int(_DEFAULT["order"])
    window: Union[str, Tuple[float, float]] = "preset"
    drag_ratio: Optional[float] = None
    version: int = field(default=1, repr=False)

    def __post_init__(self) -> None:
        for name in ("systems", "elongations"):
            value = getattr(self, name)
            if isinstance(value, str):
                value = (value,)
            object.__setattr__(self, name, tuple(str(v) for v in value))
        if not isinstance(self.window, str):
            object.__setattr__(self, "window", tuple(float(v) for v in self.window))
        # the core parses and checks it; its names as the core writes them (θ: "theta")
        checked = _geoswim.sweep_config_validate(self.to_dict())
        object.__setattr__(self, "direction", str(checked["direction"]))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> SweepConfig:
        """From the sweep-file layout (``b_max`` a table of ``quadratic``, ``absolute``)."""
        b_max = d.get("b_max", {})
        return cls(
            systems=tuple(d.get("systems", _DEFAULT["systems"])),
            elongations=tuple(d.get("elongations", _DEFAULT["elongations"])),
            b_max_quadratic=float(b_max.get("quadratic", _DEFAULT["b_max"]["quadratic"])),
            b_max_absolute=float(b_max.get("absolute", _DEFAULT["b_max"]["absolute"])),
            steps=int(d.get("steps", _DEFAULT["steps"])),
            coords_nodes=int(d.get("coords_nodes", _DEFAULT["coords_nodes"])),
            direction=str(d.get("direction", _DEFAULT["direction"])),
            order=int(d.get("order", _DEFAULT["order"])),
            window=_window_from(d.get("window", "preset")),
            drag_ratio=None if d.get("drag_ratio") is None else float(d["drag_ratio"]),
            version=int(d.get("version", 1)),
        )

    @classmethod
    def from_toml_string(cls, text: str) -> SweepConfig:
        """From the text of a sweep file (unknown keys are a ConfigError)."""
        return cls.from_dict(_geoswim.sweep_config_from_toml(text))

    @classmethod
    def from_toml(cls, path: StrPath) -> SweepConfig:
        """From a sweep file (FileNotFoundError etc. if unreadable)."""
        with open(os.fspath(path), encoding="utf-8") as f:
            return cls.from_toml_string(f.read())

    def to_dict(self) -> Dict[str, Any]:
        """The sweep-file layout (the ``"config"`` object of ``geoswim sweep --json``)."""
        return {
            "version": self.version,
            "systems": list(self.systems),
            "elongations": list(self.elongations),
            "b_max": {"quadratic": self.b_max_quadratic, "absolute": self.b_max_absolute},
            "steps": self.steps,
            "coords_nodes": self.coords_nodes,
            "direction": self.direction,
            "order": self.order,
            "window": self.window if isinstance(self.window, str) else list(self.window),
        } | ({} if self.drag_ratio is None else {"drag_ratio": self.drag_ratio})

    def b_values(self, kind: str) -> List[float]:
        """The b values of an elongation kind: ``b_max * i / (steps - 1)``, i = 0 .. steps - 1."""
        return list(_geoswim.sweep_b_values(self.to_dict(), kind))

    def chains(self) -> List[SweepConfig]:
        """One configuration per (system, kind) chain, in the order of the serial run."""
        return [
            dataclasses.replace(self, systems=(s,), elongations=(k,))
            for s in self.systems
            for k in self.elongations
        ]

    @property
    def optimisation_count(self) -> int:
        """Gait optimisations the sweep runs (two per row: system and twin)."""
        return 2 * len(self.systems) * len(self.elongations) * self.steps


@dataclass(frozen=True, eq=False)
class SweepOptimum:
    """The optimum of one system at one b (efficiency along the sweep's direction): an optimum
    object of ``sweep.json``, the serialisation of geoswim-core's ``SweepOptimum``."""

    displacement: float
    """Displacement along the direction in optimal coordinates (exact simulation)."""
    cost: float
    """Metric cost ``int sqrt(alpha_dot^T M alpha_dot) dt``."""
    efficiency: float
    """``displacement / cost``."""
    status: str
    """``converged``, ``stalled`` or ``iteration-limit``."""
    iterations: int
    gait: Gait
    _json: str = field(default="", repr=False)

    @classmethod
    def _from_dict(cls, d: Mapping[str, Any]) -> SweepOptimum:
        """From its JSON object (``sweep.json``)."""
        return cls(
            displacement=float(d["displacement"]),
            cost=float(d["cost"]),
            efficiency=float(d["efficiency"]),
            status=str(d["status"]),
            iterations=int(d["iterations"]),
            gait=Gait.from_dict(d["gait"]),
            _json=json.dumps(d),
        )

    def to_dict(self) -> Dict[str, Any]:
        """The CLI's JSON object of an optimum (the core's serialisation)."""
        return _report(self._json)


@dataclass(frozen=True, eq=False)
class SweepRow:
    """One row: an extensible system at one b and its RMS-length twin (a row of
    ``sweep.json``, the serialisation of geoswim-core's ``SweepRow``, whose ``"twin"`` is
    ``{"length_rms": twin_length, "optimum": twin}``)."""

    system: str
    elongation: str
    b: float
    window: Tuple[float, float]
    """The shape window ``(lo, hi)`` of this row's optimisations."""
    extensible: SweepOptimum
    twin_length: float
    """``L_rms = sqrt(<L(alpha(t))^2>)`` over the extensible optimum's period."""
    twin: SweepOptimum
    _json: str = field(default="", repr=False)

    @classmethod
    def _from_dict(cls, d: Mapping[str, Any]) -> SweepRow:
        """From its JSON object (``sweep.json``)."""
        lo, hi = d["window"]
        return cls(
            system=str(d["system"]),
            elongation=str(d["elongation"]),
            b=float(d["b"]),
            window=(float(lo), float(hi)),
            extensible=SweepOptimum._from_dict(d["extensible"]),
            twin_length=float(d["twin"]["length_rms"]),
            twin=SweepOptimum._from_dict(d["twin"]["optimum"]),
            _json=json.dumps(d),
        )

    def to_dict(self) -> Dict[str, Any]:
        """The CLI's JSON object of a row (the core's serialisation)."""
        return _report(self._json)


@dataclass(frozen=True, eq=False)
class SweepTable:
    """The result of :func:`sweep`: rows ordered by system, then kind (both in
    the configuration's order), then b increasing."""

    config: SweepConfig
    rows: Tuple[SweepRow, ...]

    @classmethod
    def combine(cls, config: SweepConfig, parts: Iterable[SweepTable]) -> SweepTable:
        """The table of ``config`` from the tables of its :meth:`SweepConfig.chains`
        (in any order), with the rows in the order of the serial run.

        Raises:
            ValueError: a chain is missing, repeated, or ran with other settings.
        """
        by_chain: Dict[Tuple[str, str], SweepTable] = {}
        for part in parts:
            for chain in part.config.chains():
                key = (chain.systems[0], chain.elongations[0])
                if key in by_chain:
                    raise ValueError(f"chain {key} given twice")
                if dataclasses.replace(chain, systems=config.systems, elongations=config.elongations) != config:
                    raise ValueError(f"chain {key} ran with other settings than {config}")
                by_chain[key] = part
        rows: List[SweepRow] = []
        for chain in config.chains():
            key = (chain.systems[0], chain.elongations[0])
            if key not in by_chain:
                raise ValueError(f"chain {key} is missing")
            rows.extend(r for r in by_chain[key].rows if (r.system, r.elongation) == key)
        return cls(config=config, rows=tuple(rows))

    def chain(self, system: str, elongation: str) -> Tuple[SweepRow, ...]:
        """The rows of one (system, kind) chain, b increasing."""
        return tuple(r for r in self.rows if r.system == system and r.elongation == elongation)

    def to_dict(self) -> Dict[str, Any]:
        """The JSON object of ``geoswim sweep --json`` (sweep.json)."""
        return {
            "config": self.config.to_dict(),
            "convention": "xi = -A alpha_dot",
            "rows": [r.to_dict() for r in self.rows],
        }


def sweep(
    config: Optional[SweepConfig] = None,
    *,
    map: Optional[Callable[[Callable[[SweepConfig], SweepTable], Sequence[SweepConfig]], Iterable[SweepTable]]] = None,
) -> SweepTable:
    """Run the extensibility sweep of ``config`` (default: the full study).

    Without ``map``, the chains run in parallel threads (rayon) in this
    process, without the GIL; Ctrl-C raises KeyboardInterrupt (the abandoned
    sweep finishes in the background). With ``map`` (e.g.
    ``concurrent.futures.ProcessPoolExecutor().map``), each chain of
    :meth:`SweepConfig.chains` is run by ``map(sweep, chains)`` and the tables
    are combined; the numbers are the same bit for bit. For dask::

        futures = client.map(geoswim.sweep, config.chains())
        table = geoswim.SweepTable.combine(config, client.gather(futures))

    Raises:
        ConfigError: an invalid configuration, or a failing optimisation
            (the message names the system, kind and b).
    """
    config = SweepConfig() if config is None else config
    if not isinstance(config, SweepConfig):
        raise TypeError(f"config must be a geoswim.SweepConfig, got {type(config).__name__}")
    if map is not None:
        return SweepTable.combine(config, map(sweep, config.chains()))
    table = _report(_geoswim.sweep(config.to_dict()))
    return SweepTable(config=config, rows=tuple(SweepRow._from_dict(r) for r in table["rows"]))


def rms_length(system: System, gait: Gait) -> float:
    """``L_rms = sqrt(mean_k L(alpha(t_k))^2)`` over 200 phases t_k = k / 200 of the
    gait, L the total physical length ``L * int_0^1 lambda(kappa(alpha, u)) du``
    (the body length of a sweep row's inextensible twin)."""
    return _geoswim.rms_length(system._inner, gait._inner)
