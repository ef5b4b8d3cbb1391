"""The 2-DOF boom mechanics of the pump-controlled crane test rig (thesis section 4.3, appendices B, E, G).

Modules, one concept each: ``boom_geometry`` (the cylinder triangle, shared with the controller),
``parameters``, ``inertia``, ``friction``, ``end_stops``, ``energy``, ``equilibrium``, ``boom_dynamics``
(equations of motion and the compiled integrator) and ``model`` (the object the FMU drives).
"""

from .boom_geometry import BoomGeometry
from .equilibrium import static_cylinder_force, static_spring_angle
from .model import BoomMechanics, IntegrationError
from .parameters import BoomParameters

__all__ = [
    "BoomGeometry",
    "BoomMechanics",
    "BoomParameters",
    "IntegrationError",
    "static_cylinder_force",
    "static_spring_angle",
]
