"""The inverter's three legs a, b, c as three instances of one modulator FMU (DeltaSigmaModulator
or PwmModulator), each fed its own command: the one leg driver of the three-phase study, the PWM
study and the benchmarks. One sub-interval h per fmi2DoStep with the FMI 2.0 FMUs, or with `n`
FMI 3.0 block steps of n sub-intervals through the `v_ref_block`/`v_out_block` ports.
"""
import numpy as np
from fmpy.fmi2 import fmi2True

from .fmu import BlockPort, Port, close, get_booleans, get_reals, open_fmu, set_parameters

LEGS = "abc"


class ThreeLegs:
    """Three instances of the FMU at `path`, named leg_a, leg_b, leg_c, with `params` set; `h`
    the sub-interval, `n` the block size (None: one sub-interval per step)."""

    def __init__(self, path, params, h, n=None):
        self.file = open_fmu(str(path))
        self.h, self.n = h, n
        self.fmus = [self.file.instantiate(f"leg_{k}", params, samples_per_step=n) for k in LEGS]
        if n is None:
            self.ports = [(Port(f, self.file, "v_ref"), Port(f, self.file, "v_out"), f.fmi2DoStep) for f in self.fmus]
        else:
            self.blocks = [(BlockPort(f, self.file, n, "v_ref_block"), BlockPort(f, self.file, n, "v_out_block"))
                           for f in self.fmus]
            self.col = np.empty(n)

    def step(self, t, u):
        """One sub-interval from t: u the three commands; returns the three levels."""
        out = [0.0, 0.0, 0.0]
        for k, (v_ref, v_out, step_fn) in enumerate(self.ports):
            v_ref.set(u[k])
            step_fn(v_ref.c, t, self.h, fmi2True)
            out[k] = v_out.get()
        return out

    def step_block(self, t, u, out):
        """One block step of n sub-intervals from t: u (n × 3) the commands; fills out (n × 3)
        with the levels and returns it."""
        col = self.col
        for k, (f, (v_ref, v_out)) in enumerate(zip(self.fmus, self.blocks)):
            v_ref.set(np.ascontiguousarray(u[:, k]))
            f.doStep(t, self.n * self.h)
            v_out.get(col)
            out[:, k] = col
        return out

    def set_parameters(self, params):
        """The same tunable parameters on every leg (between steps)."""
        for f in self.fmus:
            set_parameters(f, self.file, params)

    def leg_a(self, *names):
        """Real outputs of leg a (the legs' statistics are alike; a is the one reported)."""
        return get_reals(self.fmus[0], self.file, *names)

    def any(self, flag):
        """Whether Boolean output `flag` (overload, overmodulation) is set on any leg."""
        return any(get_booleans(f, self.file, flag)[0] for f in self.fmus)

    def close(self):
        for f in self.fmus:
            close(f)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
