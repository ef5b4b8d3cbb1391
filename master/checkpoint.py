"""Checkpoints of a run, and resuming a stopped or killed run from its last one.

A checkpoint is ``checkpoint.json`` in the run's output folder: the master's step and time, the options the
run was started with, every component's serialized FMU state (``fmi2SerializeFMUstate`` or
``fmi3SerializeFMUState``, base64) and the size of ``results.csv`` up to the checkpoint's row. The writer
process (:mod:`master.results_writer`) writes it atomically (a temporary file, then a rename) once every
row before it is on disk, so the last checkpoint and the rows it counts always go together, whenever the run
is killed.

Resuming loads the same system with the same options, initialises it as a fresh run does, sets every FMU
state of the checkpoint, reads the outputs again (the exchange buffers are the master's only other state:
the next step's inputs are computed from them), cuts ``results.csv`` back to the checkpoint's size and goes
on from the step after it. The time of step ``k`` is still ``t_0 + k h``, so a resumed run gives the same
bytes as one that was never stopped, as far as its FMUs' states restore bit for bit (the crane FMUs' do:
docs/reliability.md, "FMU states").
"""

from __future__ import annotations

import base64
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from master.errors import MasterError
from master.observer import Recorder, ResultStream
from master.slave import FmuCallError
from master.system import System

CHECKPOINT_FILE = "checkpoint.json"
FORMAT = "master-checkpoint/1"


@dataclass(frozen=True)
class Checkpoint:
    """A checkpoint as read back: after ``step`` steps (``rows`` = step + 1 rows recorded)."""

    step: int
    time: float
    rows: int
    results_bytes: int
    options: dict[str, Any]
    states: dict[str, bytes]


def steps_per_interval(interval: float, step_size: float, option: str, file: str | None = None) -> int:
    """How many steps ``interval`` seconds are; a MasterError naming ``option`` unless it is a whole multiple
    of the step (within 1e-9 of a step) and positive."""
    if not (math.isfinite(interval) and interval > 0.0):
        raise MasterError(f"{option} must be a positive number of seconds, not {interval!r}", file=file)
    count = round(interval / step_size)
    if count < 1 or abs(interval / step_size - count) > 1e-9 * max(count, 1):
        raise MasterError(
            f"{option} {interval!r} s is not a whole multiple of the step size {step_size!r} s", file=file
        )
    return count


def check_states_can_be_saved(system: System) -> None:
    """Refuse, naming them, the components whose FMU cannot serialize its state."""
    unable = [m for m in system.members.values() if not m.slave.can_serialize_state]
    if unable:
        names = ", ".join(f"{m.name} ({m.slave.source_label})" for m in unable)
        raise MasterError(
            "checkpoints need FMUs that can serialize their state (canSerializeFMUstate, in FMI 3.0 "
            f"canSerializeFMUState); these cannot: {names}",
            file=system.file,
            component=unable[0].name,
        )


class Checkpointer:
    """Saves a checkpoint every ``every`` steps, through the run's result stream."""

    def __init__(
        self, system: System, recorder: Recorder, stream: ResultStream, options: dict[str, Any], every: int
    ) -> None:
        check_states_can_be_saved(system)
        self.system = system
        self.recorder = recorder
        self.stream = stream
        self.options = options
        self.every = every
        self.path = stream.results.parent / CHECKPOINT_FILE

    def after_step(self, step: int, simulated_time: float) -> None:
        if step % self.every == 0:
            self.save(step, simulated_time)

    def save(self, step: int, simulated_time: float) -> None:
        """Save the state after ``step`` steps (its row recorded): the rows first, then the checkpoint."""
        self.recorder.flush()
        states = {}
        for name, member in self.system.members.items():
            try:
                states[name] = base64.b64encode(member.slave.serialized_state()).decode("ascii")
            except FmuCallError as error:
                raise MasterError(
                    f"at t = {simulated_time!r} s: the checkpoint failed: {error}",
                    file=member.slave.source_label,
                    component=name,
                ) from error
        content = {
            "format": FORMAT,
            "step": step,
            "time_s": simulated_time,
            "rows": self.recorder.recorded,
            "options": self.options,
            "states": states,
        }
        self.stream.send_checkpoint(self.path, content)


def read_checkpoint(folder: str | Path) -> Checkpoint:
    """The last checkpoint of the run in ``folder``, or a MasterError saying why there is none."""
    path = Path(folder) / CHECKPOINT_FILE
    if not path.is_file():
        raise MasterError(
            "nothing to resume: no checkpoint.json (was the run started with --checkpoint-interval?)",
            file=str(folder),
        )
    try:
        content = json.loads(path.read_text(encoding="utf-8"))
        if content.get("format") != FORMAT:
            raise ValueError(f"format {content.get('format')!r}, not {FORMAT!r}")
        return Checkpoint(
            step=int(content["step"]),
            time=float(content["time_s"]),
            rows=int(content["rows"]),
            results_bytes=int(content["results_bytes"]),
            options=dict(content["options"]),
            states={name: base64.b64decode(text) for name, text in content["states"].items()},
        )
    except (ValueError, KeyError, TypeError, AttributeError) as error:
        raise MasterError(f"the checkpoint cannot be read: {error}", file=str(path)) from error


def check_same_options(checkpoint: Checkpoint, options: dict[str, Any], folder: Path) -> None:
    """Refuse to resume with options other than the checkpointed run's (its results would not continue)."""
    for key, saved in checkpoint.options.items():
        given = options.get(key)
        if given != saved:
            raise MasterError(
                f"cannot resume with {key} = {given!r}: the run was started with {saved!r}",
                file=str(Path(folder) / CHECKPOINT_FILE),
            )


def restore(system: System, checkpoint: Checkpoint) -> None:
    """Set every component's FMU state of ``checkpoint`` and read the outputs again."""
    missing = sorted(set(system.members) - set(checkpoint.states))
    if missing:
        raise MasterError(f"the checkpoint holds no state of {', '.join(missing)}", component=missing[0])
    for name, member in system.members.items():
        try:
            member.slave.restore_serialized_state(checkpoint.states[name])
        except FmuCallError as error:
            raise MasterError(
                f"the checkpoint's state cannot be set: {error}",
                file=member.slave.source_label,
                component=name,
            ) from error
    for member in system.members.values():
        for buffer in member.inputs.values():
            buffer.last_set = None  # the restored inputs are not the ones last set: set the next ones
        member.get_outputs()
