"""A test FMU for the master: Real, Integer and Boolean outputs, and a failure on request.

``signal = amplitude * sin(time)``, ``count`` = number of steps taken, ``flag`` = count is odd, ``stage`` =
count // 4 and ``held`` = count // 3 is odd (values that stay for a few steps), and ``echo = 2 * feedback``
(the input, as sampled at the start of the step). With ``fail_at_time`` set, the step that starts at or
after that time fails: ``fail_mode`` 1 returns fmi2Discard with a logged message, 2 raises (pythonfmu
reports fmi2Fatal).
"""

import math

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class ProbeSource(Fmi2Slave):
    description = "Test source with Real, Integer and Boolean outputs that can fail on request"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.amplitude = 1.0
        self.fail_at_time = 1e300
        self.fail_mode = 1
        self.feedback = 0.0
        self.signal = 0.0
        self.echo = 0.0
        self.count = 0
        self.flag = False
        self.stage = 0
        self.held = False
        fixed, discrete = Fmi2Variability.fixed, Fmi2Variability.discrete
        self.register_variable(
            Real("amplitude", causality=Fmi2Causality.parameter, variability=fixed, start=1.0)
        )
        self.register_variable(
            Real("fail_at_time", causality=Fmi2Causality.parameter, variability=fixed, start=1e300)
        )
        self.register_variable(
            Integer("fail_mode", causality=Fmi2Causality.parameter, variability=fixed, start=1)
        )
        self.register_variable(Real("feedback", causality=Fmi2Causality.input, start=0.0))
        exact = Fmi2Initial.exact
        self.register_variable(Real("signal", causality=Fmi2Causality.output, initial=exact, start=0.0))
        self.register_variable(Real("echo", causality=Fmi2Causality.output, initial=exact, start=0.0))
        self.register_variable(
            Integer("count", causality=Fmi2Causality.output, variability=discrete, initial=exact, start=0)
        )
        self.register_variable(
            Boolean("flag", causality=Fmi2Causality.output, variability=discrete, initial=exact, start=False)
        )
        self.register_variable(
            Integer("stage", causality=Fmi2Causality.output, variability=discrete, initial=exact, start=0)
        )
        self.register_variable(
            Boolean("held", causality=Fmi2Causality.output, variability=discrete, initial=exact, start=False)
        )

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_at_time:
            if self.fail_mode == 2:
                raise RuntimeError(f"probe raised at t = {current_time}")
            self.log(f"probe refuses the step at t = {current_time}", Fmi2Status.error)
            return False
        self.echo = 2.0 * self.feedback
        self.count += 1
        self.flag = self.count % 2 == 1
        self.stage = self.count // 4
        self.held = (self.count // 3) % 2 == 1
        self.signal = self.amplitude * math.sin(current_time + step_size)
        return True
