"""The energy sensitivity (crane_scenarios/energy_sensitivity.py): its three sweep files' one-at-a-time
design against the parameters' defaults, and its table from sweep rows; the runs themselves are
docs/valve-control.md's (75 benchmark runs)."""

from __future__ import annotations

import tomllib

import pytest

from crane_scenarios.energy_sensitivity import (
    CRANES,
    FACTORS,
    LOSS_PARAMETERS,
    changed_value,
    crane_energies,
    ratio_table,
)
from crane_scenarios.sweep import find_sweep_file
from fmus.hydraulics.parameters import PARAMETERS, parameter_array

DEFAULTS = {spec.name: spec.default for spec in PARAMETERS}


def test_every_assumed_loss_coefficient_of_the_drive_pump_and_seals_is_varied():
    assert set(LOSS_PARAMETERS) == {
        "pump_viscous_friction_coefficient",
        "pump_coulomb_friction_torque",
        "pump_pressure_friction_coefficient",
        "motor_copper_loss_coefficient",
        "motor_iron_loss_coefficient",
        "motor_friction_torque",
        "converter_efficiency",
        "converter_no_load_power",
        "drive_rotor_inertia",
        "seal_friction_preload",
        "seal_friction_coefficient_A",
        "seal_friction_coefficient_B",
    }


@pytest.mark.parametrize("crane", list(CRANES))
def test_each_crane_s_sweep_file_halves_and_doubles_each_loss_from_its_default(crane):
    content = tomllib.loads(find_sweep_file(CRANES[crane]).read_text(encoding="utf-8"))
    design = content["one_at_a_time"]
    base = design.pop("base")
    assert base == {f"hydraulics.{name}": DEFAULTS[name] for name in LOSS_PARAMETERS}
    assert list(design) == [f"hydraulics.{name}" for name in LOSS_PARAMETERS]
    for name in LOSS_PARAMETERS:
        expected = [changed_value(name, factor) for factor in FACTORS]
        assert design[f"hydraulics.{name}"] == pytest.approx(expected, rel=1e-12)
    assert ("fmu" in content) == (crane != "pump")
    assert content.get("parameters", {}).get("hydraulics.supply_mode", 0.0) == (crane == "load_sensing")


def test_a_coefficient_is_scaled_and_an_efficiency_has_its_loss_scaled():
    assert changed_value("motor_copper_loss_coefficient", 2.0) == pytest.approx(2.0, rel=1e-15)
    assert changed_value("pump_coulomb_friction_torque", 0.5) == pytest.approx(0.25, rel=1e-15)
    assert changed_value("converter_efficiency", 0.5) == pytest.approx(0.985, rel=1e-15)
    assert changed_value("converter_efficiency", 2.0) == pytest.approx(0.94, rel=1e-15)
    for name in LOSS_PARAMETERS:  # every variation is a value the FMU accepts
        for factor in FACTORS:
            parameter_array({name: changed_value(name, factor)})


def _row(index: int, changed: dict[str, float], drawn: float, fed_back: float, status: str = "ok"):
    values = {f"hydraulics.{name}": DEFAULTS[name] for name in LOSS_PARAMETERS}
    values.update({f"hydraulics.{name}": value for name, value in changed.items()})
    return {
        "run_id": f"{index:04d}",
        **values,
        "status": status,
        "error": "" if status == "ok" else "boom",
        "energy_drawn_J": drawn,
        "energy_fed_back_J": fed_back,
        "energy_net_electrical_J": drawn - fed_back,
        "energy_loss_motor_J": 100.0,
        "energy_loss_converter_J": 50.0,
        "energy_loss_pump_friction_J": 30.0,
    }


def test_the_table_gives_each_valve_crane_s_ratio_with_and_without_regeneration():
    doubled = {"motor_copper_loss_coefficient": 2.0}
    halved = {"converter_efficiency": 0.985}
    cranes = {
        "pump": crane_energies(
            [_row(0, {}, 13000.0, 6000.0), _row(1, doubled, 16000.0, 5000.0), _row(2, halved, 12000, 6500.0)]
        ),
        "valve": crane_energies(
            [_row(0, {}, 42000.0, 0.0), _row(1, doubled, 44000.0, 0.0), _row(2, halved, 41000.0, 0.0)]
        ),
        "load_sensing": crane_energies(
            [_row(0, {}, 26000.0, 0.0), _row(1, doubled, 27500.0, 0.0), _row(2, halved, 25500.0, 0.0)]
        ),
    }
    assert cranes["pump"][("-", 1.0)]["drive"] == 150.0 and cranes["pump"][("-", 1.0)]["pump"] == 30.0
    table = ratio_table(cranes)
    assert [(entry["parameter"], entry["factor"]) for entry in table] == [
        ("-", 1.0),
        ("motor_copper_loss_coefficient", 2.0),
        ("converter_efficiency", 0.5),
    ]
    assert table[0]["valve_ratio"] == pytest.approx(6.0, rel=1e-15)
    assert table[0]["load_sensing_ratio_without_regeneration"] == pytest.approx(2.0, rel=1e-15)
    assert table[1]["valve_ratio"] == pytest.approx(4.0, rel=1e-15)
    assert table[1]["load_sensing_ratio"] == pytest.approx(2.5, rel=1e-15)
    assert table[2]["value"] == pytest.approx(0.985, rel=1e-15)


def test_a_failed_run_or_an_unknown_value_stops_the_table():
    with pytest.raises(RuntimeError, match="did not complete: boom"):
        crane_energies([_row(0, {}, 1.0, 0.0, status="failed")])
    with pytest.raises(ValueError, match=r"motor_friction_torque = 0\.07 is no factor"):
        crane_energies([_row(3, {"motor_friction_torque": 0.07}, 1.0, 0.0)])
