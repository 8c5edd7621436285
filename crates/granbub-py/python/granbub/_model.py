"""The analytic model of Metzger et al. (JFM 2022), vectorised over numpy arrays.

Every function broadcasts its arguments like a numpy ufunc and evaluates the Rust crate
``granbub-model`` element by element (the values are the Rust values, bit for bit). Scalars in
give a scalar out (``numpy.float64`` or ``str``), arrays in give arrays of the broadcast shape.
Bad input raises ``ValueError`` naming the argument, with the same message as the CLI.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Optional

import numpy as np

from . import _granbub as _native

#: The paper's void fraction of both packings (section 3).
PAPER_EPS = 0.4
#: The paper's bulk and gas (section 2): d_b = 1.16 mm, rho_b = 6000 kg/m^3, air.
PAPER_D_B = 1.16e-3
PAPER_RHO_B = 6000.0
PAPER_RHO_G = 1.2
PAPER_NU = 1.5e-5
PAPER_G = 9.81

#: The five regimes of section 5 (Fig. 4), as returned by :func:`regime`.
REGIMES = (
    "rising_bubble",
    "rising_finger",
    "disintegrating_bubble",
    "sinking_droplet",
    "stagnant_cone",
)


class GasShift(NamedTuple):
    """Gas velocities relative to the inlet velocity U (Eqs. 3.1 and 3.3)."""

    #: U_c* = u_c/U, through the cluster.
    u_c_star: Any
    #: U_b* = u_b/U, through the bulk beside the cluster.
    u_b_star: Any


def _as_float(name: str, value: Any) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name}: expected a number or an array of numbers, got {value!r}"
        ) from None
    return a


def _broadcast(**args: Any):
    """Broadcasts the given (name, value) pairs; ``None`` values stay ``None``.

    Returns (shape, {name: little-endian float64 bytes or None}).
    """
    names = [k for k, v in args.items() if v is not None]
    arrays = [_as_float(k, args[k]) for k in names]
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError:
        shapes = ", ".join(f"{k} {a.shape}" for k, a in zip(names, arrays))
        raise ValueError(
            f"{names[0]}: the shapes do not broadcast together ({shapes})"
        ) from None
    out = {k: None for k in args}
    for k, a in zip(names, arrays):
        out[k] = np.ascontiguousarray(np.broadcast_to(a, shape), dtype="<f8").tobytes()
    return shape, out


def _result(shape, data: bytes):
    a = np.frombuffer(data, dtype="<f8").astype(np.float64).reshape(shape)
    return a[()] if a.ndim == 0 else a


def gas_shift(
    d_star: Any,
    w_star: Any = 0.15,
    eps: Any = PAPER_EPS,
    re_b: Optional[Any] = None,
    ar_b: Optional[Any] = None,
) -> GasShift:
    """Gas shift of a cluster: how much gas it draws in (U_c* > 1) or pushes out (U_c* < 1).

    Solves continuity (Eq. 3.1) and the pressure balance with Ergun's law (Eqs. 3.2, 3.3;
    closed form of App. A) for U_c* and U_b*.

    Parameters
    ----------
    d_star : float or array
        Relative particle diameter d* = d_c/d_b (> 0); most accurate for 0.4 < d* < 2.5.
    w_star : float or array
        Relative cluster width W* = W_c/W, in [0, 1). Default 0.15 (the paper's).
    eps : float or array
        Void fraction of both packings, in (0, 1). Default 0.4.
    re_b : float or array, optional
        Bulk Reynolds number Re_b = U d_b/nu (> 0). Default Re_mf,b(Ar_b) from Eq. 4.2, the
        inlet at minimum fluidization (88.75 for the paper's bed).
    ar_b : float or array, optional
        Bulk Archimedes number (> 0, Eq. 4.2). Default the paper's bulk, 3.402e5.

    Returns
    -------
    GasShift
        ``(u_c_star, u_b_star)``, each of the broadcast shape.
    """
    shape, a = _broadcast(d_star=d_star, w_star=w_star, eps=eps, re_b=re_b, ar_b=ar_b)
    uc, ub = _native.gas_shift(a["d_star"], a["w_star"], a["eps"], a["re_b"], a["ar_b"])
    return GasShift(_result(shape, uc), _result(shape, ub))


class GasShift2D(NamedTuple):
    """The gas shift of a finite cluster (the 2-D model) and the neutral-buoyancy limit at it."""

    #: U_c* = u_c/U on the cluster's horizontal centre line (the paper's definition).
    u_c_star: Any
    #: U_b* beside the cluster on that line.
    u_b_star: Any
    #: The neutral-buoyancy limit of section 4 at this U_c*.
    drho_nb: Any


def gas_shift_2d(
    d_star: Any,
    w_star: Any = 0.15,
    eps: Any = PAPER_EPS,
    re_b: Optional[Any] = None,
    ar_b: Optional[Any] = None,
    eps_b: Optional[Any] = None,
    eps_c: Optional[Any] = None,
    drag: str = "ergun",
    bed_aspect: Any = 1.25,
    cluster_aspect: Any = 1.0,
    cluster_bottom: Any = 0.15,
) -> GasShift2D:
    """Gas shift of a finite W_c x H_c cluster: the bed's steady gas flow solved in 2-D.

    The paper's model (:func:`gas_shift`) puts cluster and bulk in two columns as tall as the
    bed. This solves the volume-averaged flow through the bed seen face on instead (Darcy-
    Forchheimer with Ergun's or Koch-Hill's resistance, inflow at the bottom, fixed pressure
    at the top, closed side walls) round a rectangular cluster, and measures U_c* on the
    cluster's centre line. The same numbers as ``granbub model --finite-cluster``.

    Parameters
    ----------
    d_star, w_star, eps, re_b, ar_b
        As in :func:`gas_shift` (here 0 < W* < 1).
    eps_b, eps_c : float or array, optional
        Void fractions of bulk and cluster (default: ``eps``).
    drag : str
        ``"ergun"`` (the paper's model, Eq. 3.2) or ``"koch-hill"`` (the simulations' law).
    bed_aspect : float or array
        H/W, the bed's height over its width. Default 1.25 (the paper's).
    cluster_aspect : float or array
        H_c/W_c. Default 1 (a square); larger for a finger.
    cluster_bottom : float or array
        y_0/W, the cluster's lower edge above the inlet. Default 0.15 (the paper's).

    Returns
    -------
    GasShift2D
        ``(u_c_star, u_b_star, drho_nb)``, each of the broadcast shape.
    """
    shape, a = _broadcast(
        d_star=d_star,
        w_star=w_star,
        eps=eps,
        re_b=re_b,
        ar_b=ar_b,
        eps_b=eps_b,
        eps_c=eps_c,
        bed_aspect=bed_aspect,
        cluster_aspect=cluster_aspect,
        cluster_bottom=cluster_bottom,
    )
    if not isinstance(drag, str):
        raise ValueError(f"drag: expected 'ergun' or 'koch-hill', got {drag!r}")
    uc, ub, nb = _native.gas_shift_2d(
        a["d_star"],
        a["w_star"],
        a["eps"],
        a["bed_aspect"],
        a["cluster_aspect"],
        a["cluster_bottom"],
        drag,
        a["eps_b"],
        a["eps_c"],
        a["re_b"],
        a["ar_b"],
    )
    return GasShift2D(_result(shape, uc), _result(shape, ub), _result(shape, nb))


def neutral_buoyancy(
    d_star: Any,
    w_star: Any = 0.15,
    eps: Any = PAPER_EPS,
    re_b: Optional[Any] = None,
    ar_b: Optional[Any] = None,
) -> Any:
    """Neutral buoyancy limit: the density ratio drho*_NB at which the cluster neither rises
    nor sinks (section 4 and App. B: Eq. 4.2 with Re_mf,c = d* Re_b U_c*).

    Clusters with drho* below it rise, above it sink. Arguments as in :func:`gas_shift`.
    """
    shape, a = _broadcast(d_star=d_star, w_star=w_star, eps=eps, re_b=re_b, ar_b=ar_b)
    return _result(
        shape, _native.neutral_buoyancy(a["d_star"], a["w_star"], a["eps"], a["re_b"], a["ar_b"])
    )


def neutral_buoyancy_at(
    d_star: Any,
    u_c_star: Any,
    eps: Any = PAPER_EPS,
    re_b: Optional[Any] = None,
    ar_b: Optional[Any] = None,
) -> Any:
    """The neutral buoyancy limit for a given gas shift U_c* = u_c/U instead of the model's
    (App. B: Eq. 4.2 with Re_mf,c = d* Re_b U_c*).

    With a simulated U_c* (a run's ``u_c_star_line`` in summary.json) this is the paper's
    criterion on the simulation's own gas shift: by it a cluster of drho* below the limit
    rises. ``neutral_buoyancy_at(d, gas_shift(d, w).u_c_star)`` is ``neutral_buoyancy(d, w)``.
    ``u_c_star`` must be > 0; other arguments as in :func:`gas_shift`.
    """
    shape, a = _broadcast(d_star=d_star, u_c_star=u_c_star, eps=eps, re_b=re_b, ar_b=ar_b)
    return _result(
        shape,
        _native.neutral_buoyancy_at(a["d_star"], a["u_c_star"], a["eps"], a["re_b"], a["ar_b"]),
    )


def regime(
    d_star: Any,
    drho_star: Any,
    w_star: Any = 0.15,
    eps: Any = PAPER_EPS,
    re_b: Optional[Any] = None,
    ar_b: Optional[Any] = None,
) -> Any:
    """The regime of a cluster on the map of section 5 (Fig. 4), without a stagnant cone band.

    ``drho_star`` is the relative density difference drho* = (rho_c - rho_g)/(rho_b - rho_g)
    (>= 0). Returns one of :data:`REGIMES` (a ``str`` for scalar input, else a numpy array of
    ``str``). Other arguments as in :func:`gas_shift`.
    """
    shape, a = _broadcast(
        d_star=d_star, drho_star=drho_star, w_star=w_star, eps=eps, re_b=re_b, ar_b=ar_b
    )
    names = _native.regime(
        a["d_star"], a["drho_star"], a["w_star"], a["eps"], a["re_b"], a["ar_b"]
    )
    if shape == ():
        return names[0]
    return np.array(names, dtype=str).reshape(shape)


def archimedes(
    d_b: Any = PAPER_D_B,
    rho_b: Any = PAPER_RHO_B,
    rho_g: Any = PAPER_RHO_G,
    nu: Any = PAPER_NU,
    g: Any = PAPER_G,
) -> Any:
    """Archimedes number Ar = d^3 (rho - rho_g) g / (rho_g nu^2) (Eq. 4.2).

    SI units: d_b in m, densities in kg/m^3, nu in m^2/s, g in m/s^2. The defaults are the
    paper's bulk in air (Ar_b = 3.402e5).
    """
    shape, a = _broadcast(d_b=d_b, rho_b=rho_b, rho_g=rho_g, nu=nu, g=g)
    return _result(shape, _native.archimedes(a["d_b"], a["rho_b"], a["rho_g"], a["nu"], a["g"]))


def re_mf(ar_b: Any, eps: Any = PAPER_EPS) -> Any:
    """Reynolds number at minimum fluidization Re_mf(Ar, eps) from Ergun's law (Eq. 4.2)."""
    shape, a = _broadcast(ar_b=ar_b, eps=eps)
    return _result(shape, _native.re_mf(a["ar_b"], a["eps"]))


def u_mf(
    d_b: Any = PAPER_D_B,
    rho_b: Any = PAPER_RHO_B,
    rho_g: Any = PAPER_RHO_G,
    nu: Any = PAPER_NU,
    g: Any = PAPER_G,
    eps: Any = PAPER_EPS,
) -> Any:
    """Minimum fluidization velocity U_mf = Re_mf(Ar, eps) nu/d in m/s (Eq. 4.2).

    1.148 m/s for the paper's bulk at eps = 0.4 (the paper quotes 1.13 m/s). Units as in
    :func:`archimedes`.
    """
    shape, a = _broadcast(d_b=d_b, rho_b=rho_b, rho_g=rho_g, nu=nu, g=g, eps=eps)
    return _result(
        shape, _native.u_mf(a["d_b"], a["rho_b"], a["rho_g"], a["nu"], a["g"], a["eps"])
    )
