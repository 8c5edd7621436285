"""Case files: the same TOML, ``--set`` overrides, validation and derived numbers as the
``granbub`` CLI (``granbub check``). The runs of a case are in :mod:`granbub._case`; its results
(:class:`granbub.Run`) name their case through this module, so the two do not import each other."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Dict, Mapping, Union

from . import _granbub as _native

PathLike = Union[str, "os.PathLike[str]"]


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
