"""A mass-spring-damper plant as a plain pythonfmu FMU (no project code): a test object for the master.

    m x'' + c x' + k x = force

The force is held constant over each communication step (zero-order hold), so the step is integrated
exactly with the matrix exponential of the state matrix: [x, v](t + h) = Phi [x, v](t) + Gamma force.
"""

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from scipy.linalg import expm


class OscillatorPlant(Fmi2Slave):
    author = "crane-cosim"
    description = "Mass-spring-damper with a force input, integrated exactly over each step (zero-order hold)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.mass = 1.0
        self.stiffness = 100.0
        self.damping = 0.5
        self.initial_position = 0.1
        self.force = 0.0
        self.position = self.initial_position
        self.velocity = 0.0
        fixed = Fmi2Variability.fixed
        for name, text in (
            ("mass", "mass m [kg]"),
            ("stiffness", "spring stiffness k [N/m]"),
            ("damping", "damping c [N s/m]"),
            ("initial_position", "x at t = 0 [m]"),
        ):
            self.register_variable(
                Real(
                    name,
                    causality=Fmi2Causality.parameter,
                    variability=fixed,
                    description=text,
                    start=getattr(self, name),
                )
            )
        self.register_variable(
            Real("force", causality=Fmi2Causality.input, description="force [N]", start=0.0)
        )
        for name in ("position", "velocity"):
            self.register_variable(
                Real(
                    name,
                    causality=Fmi2Causality.output,
                    initial=Fmi2Initial.exact,
                    description=f"{name} [SI]",
                    start=getattr(self, name),
                )
            )
        self._step_size = None

    def exit_initialization_mode(self):
        self.position = self.initial_position
        self.velocity = 0.0

    def _discretise(self, step_size):
        state_matrix = np.array([[0.0, 1.0], [-self.stiffness / self.mass, -self.damping / self.mass]])
        augmented = np.zeros((3, 3))
        augmented[:2, :2] = state_matrix
        augmented[1, 2] = 1.0 / self.mass
        transition = expm(augmented * step_size)
        self._phi, self._gamma = transition[:2, :2], transition[:2, 2]
        self._step_size = step_size

    def do_step(self, current_time, step_size):
        if step_size != self._step_size:
            self._discretise(step_size)
        state = self._phi @ np.array([self.position, self.velocity]) + self._gamma * self.force
        self.position, self.velocity = float(state[0]), float(state[1])
        return True
