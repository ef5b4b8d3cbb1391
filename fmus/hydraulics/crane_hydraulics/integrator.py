"""Fixed-step L-stable SDIRK2 with simplified Newton iteration, compiled with numba.

The circuit is stiff (eigenvalues from -1e-3 to beyond -1e5 1/s, model notes) and has to be integrated
inside every 1 ms communication step far faster than real time. The method is the two-stage, stiffly
accurate, L-stable singly diagonally implicit Runge-Kutta method of order 2 (Alexander 1977) with
gamma = 1 - 1/sqrt(2):

    Y1 = y_n + gamma h f(t_n + gamma h, Y1)
    Y2 = y_n + (1 - gamma) h f(t_n + gamma h, Y1) + gamma h f(t_n + h, Y2),     y_n+1 = Y2.

Each stage is solved by simplified Newton iteration with the matrix I - gamma h J, J the analytic Jacobian
(circuit.py) evaluated once per sub-step, and again at the current iterate if the iteration diverges or
stalls (a valve opening within the sub-step). A communication step of length H is cut into
ceil(H / maximum_substep) equal sub-steps (1 per 1 ms by default). A sub-step whose Newton iteration does
not converge, or whose local error estimate (Y2 against the first-order y_n + h k1, filtered by
(I - gamma h J)^-1) exceeds 0.002 bar, is split in two, down to 1/1024 of the nominal sub-step; the
error test is skipped at the smallest size, and a Newton failure there fails the step. In smooth operation
no sub-step splits; a valve that opens or closes within a sub-step (a POCV reopening) splits a few.

The energy integrals are quadratures with the same weights (they do not feed back into the circuit). After
each sub-step the pressures are floored at the cavitation pressure.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .circuit import PRESSURE_COUNT, SPOOL_POSITION, STATE_COUNT, state_derivative
from .energy import accumulate_energies
from .motor import motor_speed_at
from .parameters import CAVITATION_PRESSURE, MAXIMUM_SUBSTEP

__all__ = ["GAMMA", "STEP_FAILED", "STEP_OK", "WORKSPACE_SIZE", "integrate_step", "new_workspace"]

GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
STEP_OK = 0
STEP_FAILED = 1

_NEWTON_ITERATIONS = 10
_PRESSURE_TOLERANCE = 1.0e-2  # [Pa] absolute part of the Newton tolerance
_RELATIVE_TOLERANCE = 1.0e-9
_SPOOL_TOLERANCE = 1.0e-10
_MAXIMUM_SPLITS = 10
# local error tolerance that makes a sub-step split in two (a valve opening or closing inside it)
_PRESSURE_ERROR_TOLERANCE = 20.0  # [Pa], 0.0002 bar
_RELATIVE_ERROR_TOLERANCE = 1.0e-5
_SPOOL_ERROR_TOLERANCE = 1.0e-3
_JACOBIAN_REFRESHES = 2


@njit(cache=True)
def _lu_factor(matrix, pivots):
    """In-place LU factorisation with partial pivoting; returns False if the matrix is singular."""
    size = matrix.shape[0]
    for column in range(size):
        best = column
        largest = abs(matrix[column, column])
        for row in range(column + 1, size):
            if abs(matrix[row, column]) > largest:
                largest = abs(matrix[row, column])
                best = row
        if largest == 0.0 or not math.isfinite(largest):
            return False
        pivots[column] = best  # stored as a float
        if best != column:
            for k in range(size):
                swap = matrix[column, k]
                matrix[column, k] = matrix[best, k]
                matrix[best, k] = swap
        inverse = 1.0 / matrix[column, column]
        for row in range(column + 1, size):
            factor = matrix[row, column] * inverse
            matrix[row, column] = factor
            if factor != 0.0:
                for k in range(column + 1, size):
                    matrix[row, k] -= factor * matrix[column, k]
    return True


@njit(cache=True)
def _lu_solve(matrix, pivots, vector):
    """Solve in place with a factorisation from _lu_factor."""
    size = matrix.shape[0]
    for column in range(size):
        best = int(pivots[column])
        if best != column:
            swap = vector[column]
            vector[column] = vector[best]
            vector[best] = swap
    for row in range(size):
        total = vector[row]
        for k in range(row):
            total -= matrix[row, k] * vector[k]
        vector[row] = total
    for row in range(size - 1, -1, -1):
        total = vector[row]
        for k in range(row + 1, size):
            total -= matrix[row, k] * vector[k]
        vector[row] = total / matrix[row, row]


@njit(cache=True)
def _factor_iteration_matrix(
    stage,
    time,
    coefficient,
    matrix,
    pivots,
    segments,
    segment_count,
    position0,
    velocity,
    command,
    step_start,
    parameters,
    derivative,
    jacobian,
    capacitance,
    capacitance_slope,
):
    """Evaluate the Jacobian at (time, stage) and factor I - coefficient J; returns False if singular."""
    motor_speed = motor_speed_at(segments, segment_count, time, parameters)
    position = position0 + velocity * (time - step_start)
    state_derivative(
        stage,
        motor_speed,
        position,
        velocity,
        command,
        parameters,
        derivative,
        jacobian,
        True,
        capacitance,
        capacitance_slope,
    )
    for i in range(STATE_COUNT):
        for j in range(STATE_COUNT):
            matrix[i, j] = -coefficient * jacobian[i, j]
        matrix[i, i] += 1.0
    return _lu_factor(matrix, pivots)


@njit(cache=True)
def _solve_stage(
    stage,
    base,
    time,
    coefficient,
    matrix,
    pivots,
    segments,
    segment_count,
    position0,
    velocity,
    command,
    step_start,
    parameters,
    derivative,
    jacobian,
    residual,
    capacitance,
    capacitance_slope,
):
    """Solve stage = base + coefficient f(time, stage) by simplified Newton.

    The iteration matrix is the one of the sub-step start; if the iteration diverges or stalls, the
    Jacobian is re-evaluated at the current iterate (up to twice). Returns the number of iterations used,
    or -1 if the iteration did not converge.
    """
    motor_speed = motor_speed_at(segments, segment_count, time, parameters)
    position = position0 + velocity * (time - step_start)
    previous_norm = math.inf
    refreshes = 0
    iteration = 0
    while iteration < _NEWTON_ITERATIONS * (1 + _JACOBIAN_REFRESHES):
        iteration += 1
        state_derivative(
            stage,
            motor_speed,
            position,
            velocity,
            command,
            parameters,
            derivative,
            jacobian,
            False,
            capacitance,
            capacitance_slope,
        )
        for i in range(STATE_COUNT):
            residual[i] = base[i] + coefficient * derivative[i] - stage[i]
            if not math.isfinite(residual[i]):
                return -1
        _lu_solve(matrix, pivots, residual)
        norm = 0.0
        for i in range(STATE_COUNT):
            if i == SPOOL_POSITION:
                scale = _SPOOL_TOLERANCE
            else:
                scale = _PRESSURE_TOLERANCE + _RELATIVE_TOLERANCE * abs(stage[i])
            norm = max(norm, abs(residual[i]) / scale)
        diverging = norm > 2.0 * previous_norm
        if not diverging:
            for i in range(STATE_COUNT):
                stage[i] += residual[i]
            if norm <= 1.0:
                return iteration
            previous_norm = norm
        if diverging or iteration % _NEWTON_ITERATIONS == 0:
            if refreshes == _JACOBIAN_REFRESHES:
                return -1
            refreshes += 1
            if not _factor_iteration_matrix(
                stage,
                time,
                coefficient,
                matrix,
                pivots,
                segments,
                segment_count,
                position0,
                velocity,
                command,
                step_start,
                parameters,
                derivative,
                jacobian,
                capacitance,
                capacitance_slope,
            ):
                return -1
            previous_norm = math.inf
    return -1


@njit(cache=True)
def _substep(
    y,
    energies,
    time,
    step,
    segments,
    segment_count,
    position0,
    velocity,
    command,
    step_start,
    parameters,
    work,
    jacobian,
    matrix,
    pivots,
    check_error,
):
    """One SDIRK2 sub-step from (time, y); updates y and energies in place.

    Returns the Newton iterations used, -1 if Newton's method failed, or -2 if ``check_error`` and the local
    error estimate exceeds its tolerance (y and energies are then unchanged).
    """
    derivative = work[0]
    residual = work[1]
    stage1 = work[2]
    stage2 = work[3]
    base = work[4]
    capacitance = work[5][:PRESSURE_COUNT]
    capacitance_slope = work[6][:PRESSURE_COUNT]
    coefficient = GAMMA * step
    if not _factor_iteration_matrix(
        y,
        time,
        coefficient,
        matrix,
        pivots,
        segments,
        segment_count,
        position0,
        velocity,
        command,
        step_start,
        parameters,
        derivative,
        jacobian,
        capacitance,
        capacitance_slope,
    ):
        return -1
    # stage 1, predicted by a linearly implicit Euler step: the first Newton update from Y1 = y_n,
    # which needs only f(y_n), already evaluated with the Jacobian
    for i in range(STATE_COUNT):
        base[i] = y[i]
        residual[i] = coefficient * derivative[i]
    _lu_solve(matrix, pivots, residual)
    for i in range(STATE_COUNT):
        stage1[i] = y[i] + residual[i]
    time1 = time + GAMMA * step
    iterations1 = _solve_stage(
        stage1,
        base,
        time1,
        coefficient,
        matrix,
        pivots,
        segments,
        segment_count,
        position0,
        velocity,
        command,
        step_start,
        parameters,
        derivative,
        jacobian,
        residual,
        capacitance,
        capacitance_slope,
    )
    if iterations1 < 0:
        return -1
    # stage 2: base = y + (1 - gamma) h k1 with k1 = (Y1 - y) / (gamma h)
    ratio = (1.0 - GAMMA) / GAMMA
    for i in range(STATE_COUNT):
        slope_part = stage1[i] - y[i]
        base[i] = y[i] + ratio * slope_part
        stage2[i] = y[i] + slope_part / GAMMA
    time2 = time + step
    iterations2 = _solve_stage(
        stage2,
        base,
        time2,
        coefficient,
        matrix,
        pivots,
        segments,
        segment_count,
        position0,
        velocity,
        command,
        step_start,
        parameters,
        derivative,
        jacobian,
        residual,
        capacitance,
        capacitance_slope,
    )
    if iterations2 < 0:
        return -1
    # local error estimate: Y2 minus the first-order solution y + h k1, filtered by (I - gamma h J)^-1 so
    # that the stiff components, which L-stability damps anyway, do not count (as in Hairer's RADAU5)
    if check_error:
        for i in range(STATE_COUNT):
            residual[i] = stage2[i] - base[i] - stage1[i] + y[i]
        _lu_solve(matrix, pivots, residual)
        for i in range(STATE_COUNT):
            if i == SPOOL_POSITION:
                scale = _SPOOL_ERROR_TOLERANCE
            else:
                scale = _PRESSURE_ERROR_TOLERANCE + _RELATIVE_ERROR_TOLERANCE * abs(y[i])
            if abs(residual[i]) > scale:
                return -2
    # energies: the same quadrature weights, (1 - gamma) h at stage 1 and gamma h at stage 2
    accumulate_energies(
        energies,
        (1.0 - GAMMA) * step,
        stage1,
        motor_speed_at(segments, segment_count, time1, parameters),
        parameters,
    )
    accumulate_energies(
        energies, GAMMA * step, stage2, motor_speed_at(segments, segment_count, time2, parameters), parameters
    )
    cavitation = parameters[CAVITATION_PRESSURE]
    for i in range(STATE_COUNT):
        y[i] = stage2[i]
    for i in range(PRESSURE_COUNT):
        y[i] = max(y[i], cavitation)
    return iterations1 + iterations2


def new_workspace() -> np.ndarray:
    """Scratch memory for integrate_step (allocated once per model, not per step)."""
    return np.zeros(WORKSPACE_SIZE)


WORKSPACE_SIZE = (
    7 * STATE_COUNT + 2 * STATE_COUNT * STATE_COUNT + 3 * STATE_COUNT + 2 * 4 + 2 * (_MAXIMUM_SPLITS + 2)
)


@njit(cache=True)
def integrate_step(
    y,
    energies,
    step_start,
    step_size,
    segments,
    segment_count,
    position,
    velocity,
    command,
    parameters,
    workspace,
):
    """Integrate the circuit over one communication step; returns (status, sub-steps, Newton iterations).

    ``y`` (the 7 circuit states) and ``energies`` (4 integrals) are updated in place. The motor motion
    comes from the segment table (motor.plan_motor_motion); the piston moves as
    x(t) = position + velocity (t - step_start) within the step. On failure y and energies are unchanged.
    """
    substeps = max(1, math.ceil(step_size / parameters[MAXIMUM_SUBSTEP] - 1e-9))
    nominal = step_size / substeps
    n = STATE_COUNT
    offset = 0
    work = workspace[offset : offset + 7 * n].reshape((7, n))
    offset += 7 * n
    jacobian = workspace[offset : offset + n * n].reshape((n, n))
    offset += n * n
    matrix = workspace[offset : offset + n * n].reshape((n, n))
    offset += n * n
    trial_y = workspace[offset : offset + n]
    offset += n
    saved_y = workspace[offset : offset + n]
    offset += n
    trial_energies = workspace[offset : offset + 4]
    offset += 4
    saved_energies = workspace[offset : offset + 4]
    offset += 4
    pivots = workspace[offset : offset + n]  # row indices, stored as floats
    offset += n
    # pending pieces of the current nominal sub-step: (start time, length), processed last-in first-out
    pending_start = workspace[offset : offset + _MAXIMUM_SPLITS + 2]
    offset += _MAXIMUM_SPLITS + 2
    pending_length = workspace[offset : offset + _MAXIMUM_SPLITS + 2]
    saved_y[:] = y
    saved_energies[:] = energies
    taken = 0
    iterations = 0
    for k in range(substeps):
        pending_start[0] = step_start + k * nominal
        pending_length[0] = nominal
        depth = 1
        while depth > 0:
            depth -= 1
            start = pending_start[depth]
            length = pending_length[depth]
            trial_y[:] = y
            trial_energies[:] = energies
            smallest = length < nominal / 2.0 ** (_MAXIMUM_SPLITS - 1)
            used = _substep(
                trial_y,
                trial_energies,
                start,
                length,
                segments,
                segment_count,
                position,
                velocity,
                command,
                step_start,
                parameters,
                work,
                jacobian,
                matrix,
                pivots,
                not smallest,
            )
            if used >= 0:
                y[:] = trial_y
                energies[:] = trial_energies
                taken += 1
                iterations += used
                continue
            if length < nominal / 2.0**_MAXIMUM_SPLITS or depth + 2 > pending_start.shape[0]:
                y[:] = saved_y
                energies[:] = saved_energies
                return STEP_FAILED, taken, iterations
            half = 0.5 * length
            pending_start[depth] = start + half  # second half, done after the first
            pending_length[depth] = half
            pending_start[depth + 1] = start
            pending_length[depth + 1] = half
            depth += 2
    return STEP_OK, taken, iterations
