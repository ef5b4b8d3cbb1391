"""A sampled PD position controller as a plain pythonfmu FMU (no project code): a test object for the master.

At each communication point it samples position and velocity and holds

    force = gain_p (position_reference - position) - gain_d velocity

over the next step (it is computed in doStep from the inputs at the start of the step).
"""

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real


class PdController(Fmi2Slave):
    author = "crane-cosim"
    description = "Sampled PD controller, output held over each step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.gain_p = 50.0
        self.gain_d = 5.0
        self.position_reference = 0.0
        self.position = 0.0
        self.velocity = 0.0
        self.force = 0.0
        for name, text in (("gain_p", "proportional gain [N/m]"), ("gain_d", "derivative gain [N s/m]")):
            self.register_variable(
                Real(
                    name,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    description=text,
                    start=getattr(self, name),
                )
            )
        self.register_variable(
            Real(
                "position_reference",
                causality=Fmi2Causality.parameter,
                variability=Fmi2Variability.tunable,
                description="[m]",
                start=0.0,
            )
        )
        for name in ("position", "velocity"):
            self.register_variable(Real(name, causality=Fmi2Causality.input, description="[SI]", start=0.0))
        self.register_variable(
            Real(
                "force",
                causality=Fmi2Causality.output,
                initial=Fmi2Initial.exact,
                description="force command [N]",
                start=0.0,
            )
        )

    def do_step(self, current_time, step_size):
        self.force = self.gain_p * (self.position_reference - self.position) - self.gain_d * self.velocity
        return True
