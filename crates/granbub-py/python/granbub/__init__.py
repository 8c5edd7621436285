"""granbub from Python: the analytic model of granular bubbles and droplets (Metzger et al.,
JFM 2022) vectorised over numpy arrays, and the granbub CFD-DEM simulator (cases, runs,
checkpoints, results).

>>> import granbub
>>> round(float(granbub.gas_shift(1.5, 0.15).u_c_star), 4)   # Fig. 2d
1.2935
>>> granbub.regime(2.0, 0.9)                                  # Fig. 4
'rising_finger'
"""

from ._granbub import __version__
from ._model import (
    PAPER_D_B,
    PAPER_EPS,
    PAPER_G,
    PAPER_NU,
    PAPER_RHO_B,
    PAPER_RHO_G,
    REGIMES,
    GasShift,
    GasShift2D,
    archimedes,
    gas_shift,
    gas_shift_2d,
    neutral_buoyancy,
    neutral_buoyancy_at,
    re_mf,
    regime,
    u_mf,
)
from ._case import BlowUpError, Case, Progress, RunInterrupted, resume, run
from ._results import Frame, GasFrame, Run, Strip, Sweep, open_run, open_sweep, read_csv, read_vtk

__all__ = [
    "__version__",
    "PAPER_D_B",
    "PAPER_EPS",
    "PAPER_G",
    "PAPER_NU",
    "PAPER_RHO_B",
    "PAPER_RHO_G",
    "REGIMES",
    "GasShift",
    "GasShift2D",
    "archimedes",
    "gas_shift",
    "gas_shift_2d",
    "neutral_buoyancy",
    "neutral_buoyancy_at",
    "re_mf",
    "regime",
    "u_mf",
    "BlowUpError",
    "Case",
    "Progress",
    "RunInterrupted",
    "resume",
    "run",
    "Frame",
    "GasFrame",
    "Run",
    "Strip",
    "Sweep",
    "open_run",
    "open_sweep",
    "read_csv",
    "read_vtk",
]
