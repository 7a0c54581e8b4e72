"""Design-space sweeps of the ΔΣ-modulated induction motor drive on Dask (`scripts/sweep`).

Every cell of the Cartesian grid is one Table II-style co-simulation through the FMUs: the
modulator (`eval_slip` = the cell's slip) feeds `v_out` to a linearized motor at the cell's
slip, Gauss-Seidel with h = 1/fs, v_ref = 190·sin(2π·50·t); a second, reference motor is fed
v_ref itself; the SNR is that of `i_a_avg` over [skip, seconds). The reference current depends
only on (slip, fs) and is one Dask task per pair, passed to the cells that need it.

Modules: `grid` (columns, option types, the product), `runner` (worker side, tasks), `store`
(sweep.csv/parquet, fingerprint), `cluster` (Dask, progress), `summary` (summary.md), `plot`
(sweep.png), `cli` (the command line).
"""
