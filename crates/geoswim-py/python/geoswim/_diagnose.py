"""The sim-to-real diagnosis (docs/interfaces.md section 7): ``geoswim diagnose`` from Python."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from . import _geoswim
from ._empirical import LogLike, _source
from ._logs import Log, RigLike, _rig_dict
from ._system import System

__all__ = ["Diagnosis", "ParameterEstimate", "diagnose"]


@dataclass(frozen=True)
class ParameterEstimate:
    """One fitted parameter of the verdict, read from the native typed report (the same
    numbers as the flat ``<name>``, ``<name>_ci95``, ... keys of :attr:`Diagnosis.parameters`).

    Attributes:
        name: ``b``, ``r``, ``c_head``, ...
        value: the reported value.
        ci95: value +- 1.96 stderr, clipped to the parameter's domain.
        stderr: its standard error.
        source: ``dynamic`` (fitted to the motion) or ``direct`` (the markers' stretch).
        at_bound: whether the fit ended at a bound of its search range.
        folds: the estimate without each fold.
        direct, dynamic: ``(value, stderr)`` of the two elongation estimates, or None.
        agreement_z: their z-score, or None.
    """

    name: str
    value: float
    ci95: Tuple[float, float]
    stderr: float
    source: str
    at_bound: bool
    folds: List[float]
    direct: Optional[Tuple[float, float]]
    dynamic: Optional[Tuple[float, float]]
    agreement_z: Optional[float]


@dataclass(frozen=True)
class Diagnosis:
    """What :func:`diagnose` found; :meth:`to_dict` is the JSON of docs/interfaces.md section 7.

    Attributes:
        effect: ``none``, ``unknown``, or the library effect(s) (``elongation``,
            ``drag-ratio``, ``head-drag``, ``frame-offset``; two joined by ``+``).
        parameters: the fitted parameters with 95 % intervals (``b_ci95`` ...) and
            the estimates without each log in turn (``b_folds`` ...).
        confidence: the BIC weight of the verdict among the relevant alternatives.
        ranking: every effect with its cross-validated RMSE and delta BIC.
        where: component, shape cells (alpha1, alpha2, gap) and gait phase of the gap.
        gap: RMSE per component before and after on held-out gaits, and ``shrink``.
    """

    effect: str
    parameters: Dict[str, Any]
    confidence: float
    ranking: List[Dict[str, Any]]
    where: Dict[str, Any]
    gap: Dict[str, Any]
    report: Dict[str, Any]
    _inner: Optional[_geoswim.Diagnosis] = field(default=None, repr=False, compare=False)

    @property
    def estimates(self) -> List[ParameterEstimate]:
        """The verdict's parameters as typed values (empty for ``none`` and ``unknown``)."""
        if self._inner is None:
            raise ValueError("estimates needs the Diagnosis returned by geoswim.diagnose")
        return [ParameterEstimate(*t) for t in self._inner.estimates()]

    @property
    def shrink(self) -> float:
        """1 - RMSE_after / RMSE_before on held-out logs (``gap.shrink``)."""
        return float(self.gap["shrink"])

    def to_dict(self) -> Dict[str, Any]:
        """The whole report (the ``--json`` output of ``geoswim diagnose``)."""
        copy: Dict[str, Any] = json.loads(json.dumps(self.report))
        return copy

    def write_report(self, directory: Union[str, "os.PathLike[str]"]) -> List[str]:
        """Write what ``geoswim diagnose --out DIR`` writes into ``directory`` (created if
        missing): ``diagnosis.json``, the self-contained ``report.html``, its figures as PNG
        and SVG, ``velocity_N.csv``, the separating gaits and ``corrected_system.toml``.
        The same Rust code writes both, so the files are the CLI's. Returns the names
        written, sorted. Every file is written atomically.
        """
        if self._inner is None:
            raise ValueError(
                "write_report needs the Diagnosis returned by geoswim.diagnose "
                "(this one was built by hand)"
            )
        path = os.fspath(directory)
        self._inner.write_report(path)
        return sorted(os.listdir(path))


def diagnose(
    system: System,
    logs: Union[LogLike, Sequence[LogLike]],
    *,
    rig: Optional[RigLike] = None,
    bootstrap: int = 2,
    max_effects: int = 2,
    seed: int = 1,
    lenient: bool = False,
) -> Diagnosis:
    """Diagnose the gap between the nominal ``system`` and what the robot did in ``logs``:
    ``geoswim diagnose --system S --data LOG ...`` (the same report).

    Each log is one gait, held out in turn. For every library effect E with parameters
    theta, the predicted body velocity xi = -A(alpha; theta) alpha_dot along the measured
    shape path is fitted to the measured one (weighted by the noise floor), scored by
    leave-one-log-out RMSE and delta BIC; the verdict is the best effect that is
    significant and relevant, or ``none`` / ``unknown``. ``lenient`` is ``--lenient``
    (see :func:`load_trial`).
    """
    items: Sequence[LogLike]
    if isinstance(logs, (str, os.PathLike, Log)):
        items = [logs]
    else:
        items = list(logs)
    inner = _geoswim.diagnose(
        system._inner,
        [_source(x) for x in items],
        rig=_rig_dict(rig),
        bootstrap=bootstrap,
        max_effects=max_effects,
        seed=seed,
        lenient=lenient,
    )
    report: Dict[str, Any] = json.loads(inner.json())
    return Diagnosis(
        effect=str(report["effect"]),
        parameters=dict(report["parameters"]),
        confidence=float(report["confidence"]),
        ranking=list(report["ranking"]),
        where=dict(report["where"]),
        gap=dict(report["gap"]),
        report=report,
        _inner=inner,
    )
