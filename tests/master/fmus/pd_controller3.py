"""The PD controller of examples/oscillator as an FMI 3.0 FMU (pythonfmu3): a test object for the master.

At each communication point it samples position and velocity and holds, over the next step,

    force = gain_p (position_reference - position) - gain_d velocity

the same expression as examples/oscillator/pd_controller.py, under other module and model names.
"""

from pythonfmu3 import Float64, Fmi3Causality, Fmi3Initial, Fmi3Slave, Fmi3Variability


class PdController3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = "crane-cosim"
        self.description = "Sampled PD controller, output held over each step (FMI 3.0)"
        self.time = 0.0
        self.gain_p = 50.0
        self.gain_d = 5.0
        self.position_reference = 0.0
        self.position = 0.0
        self.velocity = 0.0
        self.force = 0.0
        self.register_variable(
            Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous)
        )
        for name, variability in (
            ("gain_p", Fmi3Variability.fixed),
            ("gain_d", Fmi3Variability.fixed),
            ("position_reference", Fmi3Variability.tunable),
        ):
            self.register_variable(
                Float64(
                    name,
                    causality=Fmi3Causality.parameter,
                    variability=variability,
                    start=getattr(self, name),
                )
            )
        for name in ("position", "velocity"):
            self.register_variable(Float64(name, causality=Fmi3Causality.input, start=0.0))
        self.register_variable(
            Float64("force", causality=Fmi3Causality.output, initial=Fmi3Initial.exact, start=0.0)
        )

    def do_step(self, current_time, step_size):
        self.force = self.gain_p * (self.position_reference - self.position) - self.gain_d * self.velocity
        self.time = current_time + step_size
        return True
