"""The inverter's three legs as one VectorDeltaSigmaModulator instance (three-phase hexagonal
ΔΣ, SPEC §16): the driver of Table V, beside `legs.ThreeLegs` (three instances of a one-leg
modulator). With `n` the FMI 3.0 FMU (dist/fmi3/) is stepped in blocks of n ticks, h = n/fs,
through the `v_a_ref_block` … `v_c_ref_block` inputs and the `v_a_block` … `v_c_block` outputs
(each tick's leg level, ±v_full_scale); without it one tick per step through the scalars.

Blocks are (3, n) arrays here, leg after leg (the ports' own layout: no transposes).
"""
import numpy as np

from .fmu import BlockPort, Port, close, get_booleans, get_reals, get_values, open_fmu, set_parameters

MODEL = "VectorDeltaSigmaModulator"
REF_BLOCKS = ("v_a_ref_block", "v_b_ref_block", "v_c_ref_block")
LEVEL_BLOCKS = ("v_a_block", "v_b_block", "v_c_block")


class VectorLegs:
    """One VectorDeltaSigmaModulator instance at `path` with `params` set (its `fs` included or
    the FMU's default); `n` the block length in ticks (None: one tick per step)."""

    def __init__(self, path, params, n=None, name="vector"):
        self.file = open_fmu(str(path))
        self.fmu = self.file.instantiate(name, params, samples_per_step=n)
        self.fs = float((params or {}).get("fs", self.file.start("fs")))
        self.n = n
        if n is None:
            self.refs = Port(self.fmu, self.file, "v_a_ref", "v_b_ref", "v_c_ref")
            self.levels = Port(self.fmu, self.file, "v_a", "v_b", "v_c")
        else:
            self.refs = BlockPort(self.fmu, self.file, n, *REF_BLOCKS)
            self.levels = BlockPort(self.fmu, self.file, n, *LEVEL_BLOCKS)

    def step(self, t, u):
        """One tick from t: u the three references; returns the three leg levels."""
        self.refs.set(*u)
        self.fmu.doStep(t, 1.0 / self.fs)
        return self.levels.get_all()

    def step_block(self, t, u, out):
        """One block step of n ticks from t (on the tick grid): u (3, n) the references of each
        tick, C-contiguous; fills out (3, n) with each tick's leg levels and returns it."""
        self.refs.set(u)
        self.fmu.doStep(t, self.n / self.fs)
        self.levels.get(out)
        return out

    def status(self):
        """The run's statistics: `switching_rate` (per leg: all transitions / 3 per second),
        `switch_count` (all legs), `y_peak`, `overload`."""
        rate, y_peak = get_reals(self.fmu, self.file, "switching_rate", "y_peak")
        count, = get_values(self.fmu, self.file, "switch_count")
        overload, = get_booleans(self.fmu, self.file, "overload")
        return {"switching_rate": rate, "switch_count": count, "y_peak": y_peak, "overload": overload}

    def values(self, *names):
        return get_values(self.fmu, self.file, *names)

    def set_parameters(self, params):
        """Tunable parameters (`switching_penalty`, `design_slip`) between steps."""
        set_parameters(self.fmu, self.file, params)

    def close(self):
        close(self.fmu)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def clarke(v):
    """Amplitude-invariant Clarke transform of leg values v (3, …): (2/3)(v_a + a·v_b + a²·v_c),
    a complex array (α + jβ); a value common to the three legs cancels."""
    a = np.exp(2j * np.pi / 3.0)
    v = np.asarray(v, dtype=float)
    return (2.0 / 3.0) * (v[0] + a * v[1] + a * a * v[2])
