"""The oscillator plant of examples/oscillator as an FMI 3.0 FMU (pythonfmu3): a test object for the master.

    m x'' + c x' + k x = force

The same equations and floating-point operations as examples/oscillator/oscillator_plant.py (an FMU carries
its own code, so they are written again here): the force is held over each communication step and the step
is integrated exactly with the matrix exponential, [x, v](t + h) = Phi [x, v](t) + Gamma force. Module and
model names differ from the FMI 2.0 plant's, so that both can be loaded in one process.
"""

import numpy as np
from pythonfmu3 import Float64, Fmi3Causality, Fmi3Initial, Fmi3Slave, Fmi3Variability
from scipy.linalg import expm


class OscillatorPlant3(Fmi3Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = "crane-cosim"
        self.description = "Mass-spring-damper with a force input, integrated exactly over each step"
        self.time = 0.0
        self.mass = 1.0
        self.stiffness = 100.0
        self.damping = 0.5
        self.initial_position = 0.1
        self.force = 0.0
        self.position = self.initial_position
        self.velocity = 0.0
        self.register_variable(
            Float64("time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous)
        )
        units = (("mass", "kg"), ("stiffness", "N/m"), ("damping", "N.s/m"), ("initial_position", "m"))
        for name, unit in units:
            self.register_variable(
                Float64(
                    name,
                    causality=Fmi3Causality.parameter,
                    variability=Fmi3Variability.fixed,
                    description=f"[{unit}]",
                    start=getattr(self, name),
                )
            )
        self.register_variable(
            Float64("force", causality=Fmi3Causality.input, description="force [N]", start=0.0)
        )
        for name in ("position", "velocity"):
            self.register_variable(
                Float64(
                    name,
                    causality=Fmi3Causality.output,
                    initial=Fmi3Initial.exact,
                    description=f"{name} [SI]",
                    start=getattr(self, name),
                )
            )
        self._step_size = None

    def exit_initialization_mode(self):
        self.position = self.initial_position
        self.velocity = 0.0

    def do_step(self, current_time, step_size):
        if step_size != self._step_size:
            state_matrix = np.array([[0.0, 1.0], [-self.stiffness / self.mass, -self.damping / self.mass]])
            augmented = np.zeros((3, 3))
            augmented[:2, :2] = state_matrix
            augmented[1, 2] = 1.0 / self.mass
            transition = expm(augmented * step_size)
            self._phi, self._gamma, self._step_size = transition[:2, :2], transition[:2, 2], step_size
        state = self._phi @ np.array([self.position, self.velocity]) + self._gamma * self.force
        self.position, self.velocity = float(state[0]), float(state[1])
        self.time = current_time + step_size
        return True
