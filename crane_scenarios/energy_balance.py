"""Where the energy of a run went: the energy balance of the crane from its recorded energy outputs.

Every term is the change over the run (last row minus first) of an output that the models integrate inside
their own integrators (docs/hydraulics.md, "Energy audit"; docs/mechanics.md, "Energy"):

    E_drawn - E_fed_back = sum of the losses + sum of the changes of the stored energies
                           - E_swept - E_bond + residual

with the losses of the drive (motor, converter and its no-load loss, brake resistor), the pump (friction,
leakage), the valves (throttling), the cylinder's seals (friction) and the boom (pivot friction, dampers); the
stored energies of the oil volumes, the accumulator and the boom (kinetic, potential); E_swept, the
compression energy of the oil the piston sweeps (a source of the continuity equation 4.23 in volume flows);
and E_bond, the energy the
co-simulation coupling itself created: what the mechanics received from the cylinder (its input force times
its own velocity) less what the hydraulics gave (its own force times its input velocity), the power-bond
residual of Sadjina et al., "Energy conservation and power bonds in co-simulations" (Engineering with
Computers, 2017). It is zero for a monolithic solution and shrinks with the communication step
(docs/validation.md). The residual is what is left: the integrators' error (and a cavitation floor's, if one
acted).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "BALANCE_COLUMNS",
    "ENERGY_FIELDS",
    "LOSS_LABELS",
    "OPTIONAL_BALANCE_COLUMNS",
    "STORED_LABELS",
    "EnergyBalance",
    "EnergyTrace",
    "energy_balance",
    "energy_fields",
    "energy_rows",
    "energy_trace",
]

_INPUTS = {
    "drawn": ("hydraulics.electrical_energy_input", "electrical energy drawn by the drive"),
    "fed_back": ("hydraulics.electrical_energy_recovered", "electrical energy fed back by the drive"),
}
_LOSSES = {
    "brake_resistor": ("hydraulics.brake_resistor_energy", "brake resistor"),
    "motor": ("hydraulics.motor_loss_energy", "servo motor (copper, iron, friction)"),
    "converter": ("hydraulics.converter_loss_energy", "frequency converter"),
    "converter_no_load": ("hydraulics.converter_no_load_energy", "frequency converter, no-load"),
    "pump_friction": ("hydraulics.pump_friction_energy", "pump, hydro-mechanical"),
    "pump_pressure_friction": (
        "hydraulics.pump_pressure_friction_energy",
        "pump, hydro-mechanical, pressure-dependent",
    ),
    "pump_leakage": ("hydraulics.pump_leakage_energy", "pump, volumetric (leakage)"),
    "pocv": ("hydraulics.pocv_throttling_energy", "POCVs no. 10, throttling"),
    "check_valves": ("hydraulics.check_valve_throttling_energy", "check valves no. 5, throttling"),
    "relief_valves": ("hydraulics.relief_valve_throttling_energy", "relief valves no. 12, throttling"),
    "orifice": ("hydraulics.orifice_throttling_energy", "orifice (POCV 4, filter, cooler), throttling"),
    "directional_valve": (
        "hydraulics.directional_valve_throttling_energy",
        "3/2 valve no. 11, throttling",
    ),
    "proportional_valve": (
        "hydraulics.proportional_valve_throttling_energy",
        "proportional valve, throttling (valve-controlled crane)",
    ),
    "seal_friction": ("hydraulics.seal_friction_energy", "cylinder seals, friction"),
    "boom_friction": ("mechanics.friction_energy", "boom pivot friction"),
    "boom_damping": ("mechanics.damping_energy", "torsion damping and end stops"),
}
_OPTIONAL_LOSSES = ("proportional_valve",)
"""Losses only some hydraulics book (CraneValveHydraulics): counted where recorded."""
_STORED = {
    "oil_compression": ("hydraulics.oil_compression_energy", "oil volumes, compression"),
    "accumulator": ("hydraulics.accumulator_energy", "accumulator"),
    "boom_kinetic": ("mechanics.kinetic_energy", "boom, kinetic"),
    "boom_potential": ("mechanics.potential_energy", "boom, potential (gravity, spring, stops)"),
    "rotor_kinetic": ("hydraulics.rotor_kinetic_energy", "drive's rotor, kinetic"),
}
_OPTIONAL_STORED: tuple[str, ...] = ()
"""Stored energies only some hydraulics book: counted where recorded (every hydraulics books them all)."""
_SWEPT = ("hydraulics.swept_compression_energy", "compression energy swept by the piston (eq 4.23)")
_HYDRAULIC_BOND = "hydraulics.cylinder_hydraulic_energy"
_MECHANICAL_BOND = "mechanics.cylinder_mechanical_energy"

BALANCE_COLUMNS = (
    *(column for column, _ in _INPUTS.values()),
    *(column for name, (column, _) in _LOSSES.items() if name not in _OPTIONAL_LOSSES),
    *(column for name, (column, _) in _STORED.items() if name not in _OPTIONAL_STORED),
    _SWEPT[0],
    _HYDRAULIC_BOND,
    _MECHANICAL_BOND,
)
"""The recorded columns the balance reads."""
OPTIONAL_BALANCE_COLUMNS = (
    *(_LOSSES[name][0] for name in _OPTIONAL_LOSSES),
    *(_STORED[name][0] for name in _OPTIONAL_STORED),
)
"""The columns it reads where they are recorded (a component only some hydraulics have)."""

LOSS_LABELS = {name: label for name, (_, label) in _LOSSES.items()}
"""Each loss's label, by its name in :attr:`EnergyBalance.losses`."""
STORED_LABELS = {name: label for name, (_, label) in _STORED.items()}
"""Each stored energy's label, by its name in :attr:`EnergyBalance.stored_changes`."""

ENERGY_FIELDS = (
    "energy_drawn_J",
    "energy_fed_back_J",
    "energy_net_electrical_J",
    *(f"energy_loss_{name}_J" for name in _LOSSES),
    *(f"energy_stored_{name}_J" for name in _STORED),
    "energy_swept_compression_J",
    "energy_power_bond_residual_J",
    "energy_residual_J",
    "energy_relative_residual",
)
"""The balance's figures as flat summary keys: the columns of sweep.csv (:func:`energy_fields`)."""


@dataclass(frozen=True)
class EnergyBalance:
    """The energy balance of one run [J]; ``residual`` closes it, ``relative_residual`` is its share of the
    energy moved (the electrical energy drawn plus fed back)."""

    drawn: float
    fed_back: float
    losses: dict[str, float]
    stored_changes: dict[str, float]
    swept: float
    cylinder_hydraulic: float
    cylinder_mechanical: float

    @property
    def bond(self) -> float:
        """[J] the power-bond residual: the energy the coupling created (< 0: destroyed)."""
        return self.cylinder_mechanical - self.cylinder_hydraulic

    @property
    def residual(self) -> float:
        """[J] E_drawn - E_fed_back - losses - stored changes + E_swept + E_bond."""
        return _residual(self)

    @property
    def moved(self) -> float:
        """[J] the energy moved: drawn plus fed back."""
        return self.drawn + self.fed_back

    @property
    def relative_residual(self) -> float:
        return self.residual / self.moved if self.moved > 0.0 else 0.0

    def as_dict(self) -> dict[str, object]:
        """For summary.json: every term [J], the power-bond residual and the balance's residual."""
        return {
            "electrical_drawn_J": self.drawn,
            "electrical_fed_back_J": self.fed_back,
            "losses_J": dict(self.losses),
            "stored_changes_J": dict(self.stored_changes),
            "swept_compression_J": self.swept,
            "cylinder_hydraulic_J": self.cylinder_hydraulic,
            "cylinder_mechanical_J": self.cylinder_mechanical,
            "power_bond_residual_J": self.bond,
            "residual_J": self.residual,
            "relative_residual": self.relative_residual,
        }


@dataclass(frozen=True)
class EnergyTrace:
    """The balance's terms over a run [J]: each the change of its output since the first row, row by row
    (``time`` [s]); :meth:`at` is the balance up to a row, ``at(-1)`` the run's (:func:`energy_balance`)."""

    time: np.ndarray
    drawn: np.ndarray
    fed_back: np.ndarray
    losses: dict[str, np.ndarray]
    stored_changes: dict[str, np.ndarray]
    swept: np.ndarray
    cylinder_hydraulic: np.ndarray
    cylinder_mechanical: np.ndarray

    def at(self, row: int = -1) -> EnergyBalance:
        """The balance from the first row to ``row``."""
        return EnergyBalance(
            drawn=float(self.drawn[row]),
            fed_back=float(self.fed_back[row]),
            losses={name: float(values[row]) for name, values in self.losses.items()},
            stored_changes={name: float(values[row]) for name, values in self.stored_changes.items()},
            swept=float(self.swept[row]),
            cylinder_hydraulic=float(self.cylinder_hydraulic[row]),
            cylinder_mechanical=float(self.cylinder_mechanical[row]),
        )

    @property
    def bond(self) -> np.ndarray:
        """[J] the power-bond residual over the run."""
        return self.cylinder_mechanical - self.cylinder_hydraulic

    @property
    def residual(self) -> np.ndarray:
        """[J] the balance's residual over the run (as :attr:`EnergyBalance.residual`)."""
        return _residual(self)


def _residual(terms: EnergyBalance | EnergyTrace) -> Any:
    """E_drawn - E_fed_back - losses - stored changes + E_swept + E_bond [J], of one balance (floats) or
    of a trace (arrays, row by row)."""
    return (
        terms.drawn
        - terms.fed_back
        - sum(terms.losses.values())
        - sum(terms.stored_changes.values())
        + terms.swept
        + terms.bond
    )


def energy_trace(column: Callable[[str], np.ndarray]) -> EnergyTrace | None:
    """The balance's terms over the run from the recorded columns (``column(label)``, with ``time``), or
    None if one of them was not recorded (a replacement FMU without the energy outputs) or the run has no
    rows."""

    def change(label: str) -> np.ndarray:
        values = np.asarray(column(label), dtype=float)
        return values - values[0]

    def changes(table: dict[str, tuple[str, str]]) -> dict[str, np.ndarray]:
        found = {}
        for name, (label, _) in table.items():
            try:
                found[name] = change(label)
            except KeyError:
                if name not in (*_OPTIONAL_LOSSES, *_OPTIONAL_STORED):  # counted only where recorded
                    raise
        return found

    try:
        if len(column(_HYDRAULIC_BOND)) == 0:
            return None
        return EnergyTrace(
            time=np.asarray(column("time"), dtype=float),
            drawn=change(_INPUTS["drawn"][0]),
            fed_back=change(_INPUTS["fed_back"][0]),
            losses=changes(_LOSSES),
            stored_changes=changes(_STORED),
            swept=change(_SWEPT[0]),
            cylinder_hydraulic=change(_HYDRAULIC_BOND),
            cylinder_mechanical=change(_MECHANICAL_BOND),
        )
    except KeyError:
        return None


def energy_balance(column: Callable[[str], np.ndarray]) -> EnergyBalance | None:
    """The balance from the recorded columns (``column(label)``), or None if one of them was not recorded
    (a replacement FMU without the energy outputs) or the run has no rows: the last row of
    :func:`energy_trace`."""
    trace = energy_trace(column)
    return None if trace is None else trace.at(-1)


def energy_fields(balance: EnergyBalance | None) -> dict[str, float | None]:
    """The balance as the flat summary keys :data:`ENERGY_FIELDS` (all None without a balance)."""
    if balance is None:
        return dict.fromkeys(ENERGY_FIELDS)
    values = [
        balance.drawn,
        balance.fed_back,
        balance.drawn - balance.fed_back,
        *(balance.losses.get(name, 0.0) for name in _LOSSES),  # 0: a component these hydraulics lack
        *(balance.stored_changes.get(name, 0.0) for name in _STORED),  # 0: one these hydraulics lack
        balance.swept,
        balance.bond,
        balance.residual,
        balance.relative_residual,
    ]
    return dict(zip(ENERGY_FIELDS, values, strict=True))


def energy_rows(balance: EnergyBalance | None) -> list[tuple[str, str]]:
    """(label, value) rows for printing and for report.md."""
    if balance is None:
        return [("energy balance", "- (the energy outputs were not recorded)")]
    rows = [(label, f"{getattr(balance, name):.3f} J") for name, (_, label) in _INPUTS.items()]
    rows += [
        (f"loss: {label}", f"{balance.losses[name]:.3f} J")
        for name, (_, label) in _LOSSES.items()
        if name in balance.losses
    ]
    rows += [
        (f"stored: {label}", f"{balance.stored_changes[name]:+.3f} J")
        for name, (_, label) in _STORED.items()
        if name in balance.stored_changes
    ]
    rows += [
        (_SWEPT[1], f"{balance.swept:.3f} J"),
        ("coupling: power-bond residual (created)", f"{balance.bond:+.3e} J"),
        (
            "balance residual",
            f"{balance.residual:+.3e} J ({balance.relative_residual:+.2e} of {balance.moved:.1f} J moved)",
        ),
    ]
    return rows
