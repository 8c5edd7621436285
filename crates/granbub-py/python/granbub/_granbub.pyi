"""Type stubs of the extension module granbub._granbub (the Rust layer; use the functions of
the `granbub` package, which broadcast, reshape and document them)."""

from typing import Callable, List, Optional, Tuple

__version__: str

# Arrays are little-endian float64 bytes of equal length (broadcast by the caller).
def gas_shift(
    d_star: bytes, w_star: bytes, eps: bytes, re_b: Optional[bytes] = None, ar_b: Optional[bytes] = None
) -> Tuple[bytes, bytes]:
    """(U_c*, U_b*) of Eqs. 3.1 and 3.3 (App. A)."""

def gas_shift_2d(
    d_star: bytes,
    w_star: bytes,
    eps: bytes,
    bed_aspect: bytes,
    cluster_aspect: bytes,
    cluster_bottom: bytes,
    drag: str,
    eps_b: Optional[bytes] = None,
    eps_c: Optional[bytes] = None,
    re_b: Optional[bytes] = None,
    ar_b: Optional[bytes] = None,
) -> Tuple[bytes, bytes, bytes]:
    """(U_c*, U_b*, Δρ*_NB) of the 2-D finite-cluster model."""

def neutral_buoyancy(
    d_star: bytes, w_star: bytes, eps: bytes, re_b: Optional[bytes] = None, ar_b: Optional[bytes] = None
) -> bytes:
    """Δρ*_NB of section 4 (Eq. 4.2, App. B)."""

def neutral_buoyancy_at(
    d_star: bytes, u_c_star: bytes, eps: bytes, re_b: Optional[bytes] = None, ar_b: Optional[bytes] = None
) -> bytes:
    """Δρ*_NB at a given gas shift U_c* (App. B)."""

def regime(
    d_star: bytes,
    drho_star: bytes,
    w_star: bytes,
    eps: bytes,
    re_b: Optional[bytes] = None,
    ar_b: Optional[bytes] = None,
) -> List[str]:
    """Regime names of section 5 (Fig. 4)."""

def archimedes(d_b: bytes, rho_b: bytes, rho_g: bytes, nu: bytes, g: bytes) -> bytes:
    """Ar of Eq. 4.2."""

def u_mf(d_b: bytes, rho_b: bytes, rho_g: bytes, nu: bytes, g: bytes, eps: bytes) -> bytes:
    """U_mf in m/s (Eq. 4.2)."""

def re_mf(ar: bytes, eps: bytes) -> bytes:
    """Re_mf(Ar, ε) of Eq. 4.2."""

def resolve_case(builtin: Optional[str] = None, text: Optional[str] = None, sets: List[str] = ...) -> str:
    """The resolved case file of a built-in case or case-file text with key=value overrides."""

def case_json(toml: str) -> str: ...
def check_json(toml: str) -> str: ...
def collect_sweep(dir: str) -> str: ...
def read_strip(path: str) -> Tuple[float, bytes, bytes, bytes, bytes]: ...
def run(
    out: str,
    case_toml: Optional[str],
    cache: str,
    end_time: Optional[float] = None,
    threads: Optional[int] = None,
    force: bool = False,
    figures: bool = True,
    log: Optional[Callable[[str], object]] = None,
    progress: Optional[Callable[[dict], object]] = None,
) -> Tuple[str, str, str]:
    """("ok" | "input" | "blowup" | "interrupted" | "stopped" | "failure", message, JSON details)."""
