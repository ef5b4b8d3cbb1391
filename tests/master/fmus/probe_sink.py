"""A test FMU for the master: Real, Integer and Boolean inputs, echoed to outputs at each step."""

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real


class ProbeSink(Fmi2Slave):
    description = "Test sink that copies its inputs to outputs in each step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.value = 0.0
        self.number = 0
        self.switch = False
        self.last_value = 0.0
        self.last_number = 0
        self.last_switch = False
        discrete, exact = Fmi2Variability.discrete, Fmi2Initial.exact
        self.register_variable(Real("value", causality=Fmi2Causality.input, start=0.0))
        self.register_variable(
            Integer("number", causality=Fmi2Causality.input, variability=discrete, start=0)
        )
        self.register_variable(
            Boolean("switch", causality=Fmi2Causality.input, variability=discrete, start=False)
        )
        self.register_variable(Real("last_value", causality=Fmi2Causality.output, initial=exact, start=0.0))
        self.register_variable(
            Integer(
                "last_number", causality=Fmi2Causality.output, variability=discrete, initial=exact, start=0
            )
        )
        self.register_variable(
            Boolean(
                "last_switch",
                causality=Fmi2Causality.output,
                variability=discrete,
                initial=exact,
                start=False,
            )
        )

    def do_step(self, current_time, step_size):
        self.last_value = self.value
        self.last_number = self.number
        self.last_switch = self.switch
        return True
