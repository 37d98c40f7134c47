"""A trivial pythonfmu FMU for the master-overhead benchmark: y = k u (direct feedthrough)."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class PyGain(Fmi2Slave):
    description = "y = k u"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.k = 2.0
        self.register_variable(Real("u", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous))
        self.register_variable(Real("y", causality=Fmi2Causality.output, variability=Fmi2Variability.continuous))
        self.register_variable(Real("k", causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))

    def do_step(self, current_time, step_size):
        self.y = self.k * self.u
        return True
