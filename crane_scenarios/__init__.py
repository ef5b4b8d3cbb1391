"""The crane's scenarios: the thesis' simulation and experiment programme, runnable by name.

``scenario`` reads the scenario files of ``scenarios/``; ``metrics`` computes the thesis' figures of merit
from a run; ``figures`` draws them; ``runner`` runs a scenario through the master and writes it all;
``monolithic`` and ``linearisation`` are the references the co-simulation is checked against (they need
``fmus/hydraulics``, ``fmus/mechanics`` and ``fmus/controller`` on the Python path).
"""
