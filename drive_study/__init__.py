"""The study of Callegari & Bizzarri (ICECS 2012) through this repository's FMUs, and beyond it.

    from drive_study import open_fmu, table2_cell
    table2_cell("motor_fir_0.6", 0.6)          # one Table II cell through the FMUs, dB

Modules: `fmu` (FMU access), `paper` (the paper's set-up, numbers and conclusions), `tables`
(Tables I and II), `response` (admittance, NTF), `coupling`, `legs` (three modulator
instances as an inverter's legs), `three_phase`, `pwm`, `plots`, `report`,
`readme_table`, `ssp` (the SSP systems), `sweep` (design sweeps on Dask). `python -m
drive_study` runs the whole study. Submodules load on first use, so that `ssp` and
`readme_table` (standard library only) need no fmpy.
"""
import importlib

__version__ = "0.1.0"
_LAZY = {"open_fmu": "fmu", "FmuFile": "fmu", "Port": "fmu", "close": "fmu",
         "table1": "tables", "table2": "tables", "table2_cell": "tables", "snr_db": "paper",
         "DESIGNS": "paper", "SLIPS": "paper"}
__all__ = sorted(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
