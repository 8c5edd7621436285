"""Cases and runs: the same case files, ``--set`` overrides, run loop, checkpoints and outputs
as the ``granbub`` CLI (``granbub check``, ``granbub run``, ``granbub resume``)."""

from __future__ import annotations

import json
import math
import os
import sys
import time as _time
from pathlib import Path
from typing import Any, Callable, Dict, Mapping, NamedTuple, Optional, Union

from . import _granbub as _native

PathLike = Union[str, "os.PathLike[str]"]


class BlowUpError(RuntimeError):
    """A guard stopped the run (NaN, overlap above ``guard.max_overlap``, a particle outside the
    box, gas mass error, diverging pressure solve); ``checkpoint`` is the last good one."""

    def __init__(self, message: str, checkpoint: Optional[str] = None):
        super().__init__(message)
        self.checkpoint = checkpoint


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT) stopped a run after writing a checkpoint; continue it with
    :func:`granbub.resume` (or ``granbub resume DIR``), bit for bit."""

    def __init__(self, message: str, info: Mapping[str, Any]):
        super().__init__(message)
        #: The run folder.
        self.dir = Path(info["dir"])
        #: The checkpoint written on the interrupt.
        self.checkpoint = Path(info["checkpoint"])
        #: Simulated time [s] and step of the checkpoint.
        self.time = float(info["time"])
        self.step = int(info["step"])

    def __str__(self) -> str:
        return str(self.args[0])


class Progress(NamedTuple):
    """Progress of a run, reported after each metrics frame."""

    time: float
    end_time: float
    particle_steps_per_second: float
    eta_seconds: float
    #: Height of the cluster centroid [m].
    centroid_y: float
    #: Share of the cluster particles in its largest connected part.
    coherence: float


def _toml_value(key: str, v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(key, x) for x in v) + "]"
    try:  # numpy scalars
        import numpy as np

        if isinstance(v, np.generic):
            return _toml_value(key, v.item())
        if isinstance(v, np.ndarray):
            return _toml_value(key, v.tolist())
    except ImportError:  # pragma: no cover
        pass
    raise ValueError(
        f"{key}: cannot set a {type(v).__name__} ({v!r}); give a number, bool, string or list"
    )


def _flatten(prefix: str, values: Mapping[str, Any], out: Dict[str, Any]) -> None:
    for k, v in values.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, Mapping):
            _flatten(key, v, out)
        else:
            out[key] = v


def _case_error(e: ValueError) -> ValueError:
    return ValueError(str(e).replace("--set ", "set "))


class Case:
    """A validated simulation case (the CLI's case file with every default filled in).

    Build one with :meth:`builtin`, :meth:`from_toml` or :meth:`load`; :meth:`set` returns a
    new case with overrides, e.g. ``Case.builtin("demo").set(**{"cluster.d_star": 2})``.
    """

    __slots__ = ("_toml",)

    def __init__(self, toml: str):
        """The case of case-file text (merged over its ``base``, by default the paper's)."""
        try:
            self._toml = _native.resolve_case(text=toml)
        except ValueError as e:
            raise _case_error(e) from None

    @classmethod
    def _resolved(cls, toml: str) -> "Case":
        c = cls.__new__(cls)
        c._toml = toml
        return c

    @classmethod
    def builtin(cls, name: str = "demo", **sets: Any) -> "Case":
        """A built-in case: ``"paper"`` (the paper's bed) or ``"demo"`` (small, minutes)."""
        try:
            c = cls._resolved(_native.resolve_case(builtin=name))
        except ValueError as e:
            raise _case_error(e) from None
        return c.set(**sets) if sets else c

    @classmethod
    def from_toml(cls, text: str) -> "Case":
        """The case of case-file text."""
        return cls(text)

    @classmethod
    def load(cls, path: PathLike) -> "Case":
        """The case of a case file (TOML), as ``granbub check FILE``."""
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as e:
            raise ValueError(f"case file {p}: {e.strerror or e}") from None
        return cls(text)

    def set(self, *pairs: Any, **sets: Any) -> "Case":
        """A copy with overrides: ``set("cluster.d_star", 2)``, ``set(**{"cluster.d_star": 2})``
        or ``set(cluster={"d_star": 2})``. Keys are the case-file keys; errors name the key."""
        if len(pairs) % 2:
            raise ValueError("set: give keys and values in pairs, e.g. set('cluster.d_star', 2)")
        flat: Dict[str, Any] = {}
        _flatten("", dict(zip(pairs[::2], pairs[1::2])), flat)
        _flatten("", sets, flat)
        args = [f"{k}={_toml_value(k, v)}" for k, v in flat.items()]
        try:
            return Case._resolved(_native.resolve_case(text=self._toml, sets=args))
        except ValueError as e:
            raise _case_error(e) from None

    def check(self) -> Dict[str, Any]:
        """The derived numbers of ``granbub check --json``: particles per phase, dt and
        dt/T_R, U/U_mf,b, Re_b and Ar_b (simulation and model), W*, d_c/W_c, Gamma, gas cells,
        steps, particle-steps, the estimated wall time, the model's U_c* and regime."""
        return json.loads(_native.check_json(self._toml))

    def to_dict(self) -> Dict[str, Any]:
        """Every field of the case as nested dicts."""
        return json.loads(_native.case_json(self._toml))

    def to_toml(self) -> str:
        """The fully resolved case file."""
        return self._toml

    def save(self, path: PathLike) -> None:
        """Writes the resolved case file (usable with ``granbub run FILE``)."""
        Path(path).write_text(self._toml, encoding="utf-8")

    @property
    def name(self) -> str:
        return str(self.to_dict()["name"])

    def __getitem__(self, key: str) -> Any:
        v: Any = self.to_dict()
        for part in key.split("."):
            if not isinstance(v, dict) or part not in v:
                raise KeyError(key)
            v = v[part]
        return v

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Case) and self.to_dict() == other.to_dict()

    def __hash__(self) -> int:
        return hash(self._toml)

    def __repr__(self) -> str:
        d = self.check()
        return (
            f"<granbub.Case {d['case']!r}: {d['particles']} particles, d* = {d['d_star']:.3g}, "
            f"drho* = {d['drho_star']:.3g}, W* = {d['w_star']:.3g}>"
        )


def _default_cache() -> Path:
    return Path(os.environ.get("GRANBUB_CACHE") or ".granbub-cache")


def _stderr_log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


class _AutoProgress:
    """A tqdm bar when tqdm is installed, else a line on stderr every 10 s (as the CLI)."""

    def __init__(self) -> None:
        self.bar = None
        self.last = -math.inf
        try:
            from tqdm.auto import tqdm

            self._tqdm = tqdm
        except ImportError:
            self._tqdm = None

    def __call__(self, p: Progress) -> None:
        if self._tqdm is not None:
            if self.bar is None:
                self.bar = self._tqdm(total=p.end_time, unit="s", unit_scale=True, desc="granbub")
            self.bar.n = min(p.time, p.end_time)
            self.bar.set_postfix(
                centroid_mm=f"{1e3 * p.centroid_y:.1f}", coherence=f"{p.coherence:.2f}", refresh=False
            )
            self.bar.refresh()
            return
        now = _time.monotonic()
        if now - self.last >= 10.0 or p.time == 0.0:
            self.last = now
            _stderr_log(
                f"t = {p.time:.3f}/{p.end_time} s, {p.particle_steps_per_second:.2e} particle-steps/s, "
                f"centroid {1e3 * p.centroid_y:.1f} mm, coherence {p.coherence:.2f}"
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


ProgressArg = Union[None, bool, Callable[[Progress], Any]]
LogArg = Union[None, bool, Callable[[str], Any]]


def _execute(
    out: Path,
    case: Optional[Case],
    *,
    end_time: Optional[float],
    threads: Optional[int],
    cache: Optional[PathLike],
    force: bool,
    figures: bool,
    progress: ProgressArg,
    log: LogArg,
):
    from ._results import Run

    if threads is not None and (not isinstance(threads, int) or threads < 1):
        raise ValueError(f"threads: expected a whole number >= 1, got {threads!r}")
    if end_time is not None:
        end_time = float(end_time)
    auto = None
    if progress is None or progress is True:
        auto = _AutoProgress()
        cb: Optional[Callable[[Progress], Any]] = auto
    elif progress is False:
        cb = None
    elif callable(progress):
        cb = progress
    else:
        raise ValueError("progress: give None (automatic), False or a callable(Progress)")
    if log is None or log is True:
        log_cb: Optional[Callable[[str], Any]] = _stderr_log
    elif log is False:
        log_cb = None
    elif callable(log):
        log_cb = log
    else:
        raise ValueError("log: give None (stderr), False or a callable(str)")

    def on_progress(d: Dict[str, float]) -> None:
        if cb is not None:
            cb(Progress(**d))

    try:
        kind, message, details = _native.run(
            str(out),
            None if case is None else case._toml,
            str(Path(cache) if cache is not None else _default_cache()),
            end_time=end_time,
            threads=threads,
            force=bool(force),
            figures=bool(figures),
            log=log_cb,
            progress=on_progress,
        )
    finally:
        if auto is not None:
            auto.close()
    if kind == "ok":
        return Run(out)
    if kind == "input":
        raise ValueError(message)
    if kind == "blowup":
        raise BlowUpError(message, json.loads(details).get("checkpoint"))
    if kind == "interrupted":
        raise RunInterrupted(message, json.loads(details))
    if kind == "stopped":
        raise KeyboardInterrupt(message)
    raise RuntimeError(message)


def run(
    case: Case,
    out: Optional[PathLike] = None,
    threads: Optional[int] = None,
    *,
    cache: Optional[PathLike] = None,
    force: bool = False,
    figures: bool = True,
    progress: ProgressArg = None,
    log: LogArg = None,
):
    """Prepares the bed and runs the cluster, as ``granbub run``; returns the :class:`Run`.

    Parameters
    ----------
    case : Case
    out : path, optional
        Output folder (default ``runs/<case name>``); refused if it holds another run unless
        ``force``.
    threads : int, optional
        Worker threads (default all cores; any count gives the same result bit for bit).
    cache : path, optional
        Cache of settled bulk beds (default ``$GRANBUB_CACHE`` or ``.granbub-cache``).
    figures : bool
        Draw the figures into the folder afterwards (as the CLI).
    progress : None, False or callable
        ``None``: a tqdm bar when tqdm is installed, else a line on stderr every 10 s;
        ``False``: nothing; a callable gets a :class:`Progress` after each metrics frame.
    log : None, False or callable
        Log lines (bed preparation, warnings): ``None`` prints them on stderr.

    The simulation runs without the GIL. Ctrl-C (a KeyboardInterrupt, also Jupyter's
    "interrupt kernel") writes a checkpoint and raises :class:`RunInterrupted`; continue with
    :func:`resume`. During the bed preparation it stops at once and raises KeyboardInterrupt
    (nothing to resume; the folder is left empty). Bad input raises ``ValueError``; a guard, :class:`BlowUpError`.
    """
    if not isinstance(case, Case):
        raise ValueError(f"case: expected a granbub.Case, got {type(case).__name__}")
    out_p = Path(out) if out is not None else Path("runs") / case.name
    return _execute(
        out_p,
        case,
        end_time=None,
        threads=threads,
        cache=cache,
        force=force,
        figures=figures,
        progress=progress,
        log=log,
    )


def resume(
    dir: PathLike,
    end_time: Optional[float] = None,
    threads: Optional[int] = None,
    *,
    figures: bool = True,
    progress: ProgressArg = None,
    log: LogArg = None,
):
    """Continues a run folder from its newest valid checkpoint, as ``granbub resume DIR``;
    ``end_time`` [s] extends (or shortens) the run. The result is bitwise the run that was
    never stopped (``summary["state_hash"]``). Returns the :class:`Run`."""
    return _execute(
        Path(dir),
        None,
        end_time=end_time,
        threads=threads,
        cache=None,
        force=False,
        figures=figures,
        progress=progress,
        log=log,
    )
