"""An FMI 3.0 test FMU (pythonfmu3) for the master: Float64, Int32 and Boolean both ways, failure on request.

Outputs as ProbeSource's (tests/master/fmus/probe_source.py): ``signal = amplitude * sin(time)``, ``count`` =
number of steps taken, ``flag`` = count is odd. Inputs as ProbeSink's: ``value``, ``number`` and ``switch``
are copied to ``last_value``, ``last_number`` and ``last_switch`` in each step, so that a value can go from
an FMI 2.0 FMU through this one to another. ``wide`` (Int64, ``count * 2**33``) and ``ratio`` (Float64,
count / 8) are outputs no test connects; ``label_length`` is the length of the String parameter ``label``.
With ``fail_at_time`` set, the step that starts at or after that time fails: ``fail_mode`` 1 returns False
with a logged error (fmi3Discard), 2 raises (pythonfmu3 reports fmi3Fatal), 3 returns fmi3OK with
terminateSimulation = true.
"""

import math

from pythonfmu3 import (
    Boolean,
    Float64,
    Fmi3Causality,
    Fmi3Initial,
    Fmi3Slave,
    Fmi3Status,
    Fmi3StepResult,
    Fmi3Variability,
    Int32,
    Int64,
    String,
)


class ProbeRelay3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.description = "FMI 3.0 test probe: outputs, inputs echoed, and a failure on request"
        self.time = 0.0
        self.amplitude = 1.0
        self.fail_at_time = 1e300
        self.fail_mode = 1
        self.value, self.number, self.switch = 0.0, 0, False
        self.last_value, self.last_number, self.last_switch = 0.0, 0, False
        self.signal, self.count, self.flag, self.wide, self.ratio = 0.0, 0, False, 0, 0.0
        self.label, self.label_length = "", 0
        parameter, output, fixed = Fmi3Causality.parameter, Fmi3Causality.output, Fmi3Variability.fixed
        discrete, exact = Fmi3Variability.discrete, Fmi3Initial.exact
        self.register_variable(
            Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous)
        )
        self.register_variable(Float64("amplitude", causality=parameter, variability=fixed, start=1.0))
        self.register_variable(Float64("fail_at_time", causality=parameter, variability=fixed, start=1e300))
        self.register_variable(Int32("fail_mode", causality=parameter, variability=fixed, start=1))
        self.register_variable(String("label", causality=parameter, variability=fixed, start=""))
        self.register_variable(Float64("value", causality=Fmi3Causality.input, start=0.0))
        self.register_variable(Int32("number", causality=Fmi3Causality.input, variability=discrete, start=0))
        self.register_variable(
            Boolean("switch", causality=Fmi3Causality.input, variability=discrete, start=False)
        )
        for variable in (
            Float64("signal", causality=output, initial=exact, start=0.0),
            Int32("count", causality=output, variability=discrete, initial=exact, start=0),
            Boolean("flag", causality=output, variability=discrete, initial=exact, start=False),
            Float64("last_value", causality=output, initial=exact, start=0.0),
            Int32("last_number", causality=output, variability=discrete, initial=exact, start=0),
            Boolean("last_switch", causality=output, variability=discrete, initial=exact, start=False),
            Int64("wide", causality=output, variability=discrete, initial=exact, start=0),
            Float64("ratio", causality=output, initial=exact, start=0.0),
            Int32("label_length", causality=output, variability=discrete, initial=exact, start=0),
        ):
            self.register_variable(variable)

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_at_time:
            if self.fail_mode == 2:
                raise RuntimeError(f"probe raised at t = {current_time}")
            if self.fail_mode == 3:
                self.log(f"probe ends the simulation at t = {current_time}", Fmi3Status.warning)
                return Fmi3StepResult(status=Fmi3Status.ok, terminateSimulation=True)
            self.log(f"probe refuses the step at t = {current_time}", Fmi3Status.error)
            return False
        self.last_value, self.last_number, self.last_switch = self.value, self.number, self.switch
        self.count += 1
        self.flag = self.count % 2 == 1
        self.wide = self.count * 2**33
        self.ratio = self.count / 8
        self.label_length = len(self.label)
        self.signal = self.amplitude * math.sin(current_time + step_size)
        self.time = current_time + step_size
        return True
