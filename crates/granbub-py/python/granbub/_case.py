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
from ._casefile import Case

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
