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

The stages are solved for the oil each pressure node stores, not for its pressure (a change of variables,
not of the model): with m_i(t, p_i) = V_i(t) w(p_i), w the integral of dp / beta_eff (eq 4.26, a closed
form, chambers.py), and the integral of C_acc dp for the accumulator (accumulator.py), the continuity
equation C_i dp_i/dt = N_i reads dm_i/dt = N_i + dV_i/dt w(p_i), and the method is applied to m:

    m(Y1) = m(y_n) + gamma h g(Y1),   m(Y2) = m(y_n) + (1 - gamma) h g(Y1) + gamma h g(Y2).

The branch flows leave one node and enter another, so the sum of the N_i is zero (less the piston's
dV/dt), and a Runge-Kutta method keeps such a linear invariant exactly: the oil in the circuit is
conserved to rounding and to the Newton tolerance whatever the pressures do (the capacitance C_i varies
tenfold with the entrained air and has kinks at the bulk modulus cap and at the accumulator precharge; a
method in the pressures lost about 1e-10 m^3 of oil at every crossing of the cap). What the Newton
iterations leave of the balance (below their tolerance) is given back to the accumulator, the node with by
far the largest capacitance, so that the sum holds to rounding. The Newton matrix is the one of the
pressure form, I - gamma h J; its residuals are the stored-oil residuals divided by C_i (in Pa).

The energy integrals (energy.py and the audit of energy_audit.py) are quadratures with the same weights
(they do not feed back into the circuit). After
each sub-step the pressures are floored at the cavitation pressure: there the oil balance is broken on
purpose (the floor stands for the vapour that fills the missing volume).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..common.array_copy import copy_into
from .accumulator import accumulator_capacitance
from .chambers import chamber_volume_A, chamber_volume_B, oil_compression
from .circuit import (
    PRESSURE_A,
    PRESSURE_ACCUMULATOR,
    PRESSURE_B,
    PRESSURE_COUNT,
    SPOOL_POSITION,
    STATE_COUNT,
    node_stored_oil,
    state_derivative,
)
from .energy import accumulate_energies
from .energy_audit import AUDIT_COUNT, accumulate_audit
from .motor import motor_speed_at, motor_state_at
from .parameters import CAVITATION_PRESSURE, MAXIMUM_SUBSTEP, PISTON_AREA, ROD_SIDE_AREA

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
    """Evaluate the Jacobian at (time, stage) and factor the Newton matrix; returns False if singular.

    The matrix is I - coefficient (J + D): J the Jacobian of the pressure derivatives, D the diagonal that
    the stored-oil form of the stage equations adds, (dC_i/dp_i) (dp_i/dt) / C_i, and dV_i/dt / V_i for a
    chamber (the rows of the stored-oil residuals divided by C_i).
    """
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
    for i in range(PRESSURE_COUNT):
        matrix[i, i] -= coefficient * capacitance_slope[i] * derivative[i] / capacitance[i]
    matrix[PRESSURE_A, PRESSURE_A] -= (
        coefficient * parameters[PISTON_AREA] * velocity / chamber_volume_A(position, parameters)
    )
    matrix[PRESSURE_B, PRESSURE_B] += (
        coefficient * parameters[ROD_SIDE_AREA] * velocity / chamber_volume_B(position, parameters)
    )
    return _lu_factor(matrix, pivots)


@njit(cache=True)
def _stored_oil_rate(node, derivative, capacitance, stored, position, velocity, parameters):
    """d m_i / dt of pressure node ``node``: C_i dp_i/dt = N_i, plus dV_i/dt w(p_i) for a chamber, with
    w = m_i / V_i from the stored oil ``stored`` of the same state."""
    rate = derivative[node] * capacitance[node]
    if node == PRESSURE_A:
        rate += parameters[PISTON_AREA] * velocity * stored[node] / chamber_volume_A(position, parameters)
    elif node == PRESSURE_B:
        rate -= parameters[ROD_SIDE_AREA] * velocity * stored[node] / chamber_volume_B(position, parameters)
    return rate


@njit(cache=True)
def _circuit_oil_rate(stage, velocity, parameters):
    """Sum of d m_i / dt over the pressure nodes: the branch flows cancel, the piston's terms remain."""
    return velocity * (
        parameters[PISTON_AREA] * (oil_compression(stage[PRESSURE_A], parameters) - 1.0)
        - parameters[ROD_SIDE_AREA] * (oil_compression(stage[PRESSURE_B], parameters) - 1.0)
    )


@njit(cache=True)
def _solve_stage(
    stage,
    base,
    base_stored,
    stored,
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
    """Solve m(stage) = base_stored + coefficient g(time, stage) by simplified Newton (the spool, which
    stores no oil: stage = base + coefficient f).

    ``stored`` is scratch for m(stage). The iteration matrix is the one of the sub-step start; if the
    iteration diverges or stalls, the Jacobian is re-evaluated at the current iterate (up to twice). Returns
    the number of iterations used, or -1 if the iteration did not converge.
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
        node_stored_oil(stage, position, parameters, stored)
        for i in range(PRESSURE_COUNT):
            rate = _stored_oil_rate(i, derivative, capacitance, stored, position, velocity, parameters)
            residual[i] = (base_stored[i] + coefficient * rate - stored[i]) / capacitance[i]
        residual[SPOOL_POSITION] = (
            base[SPOOL_POSITION] + coefficient * derivative[SPOOL_POSITION] - stage[SPOOL_POSITION]
        )
        for i in range(STATE_COUNT):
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


# The stages' calls below spell out the same long argument lists (the step's motion, the Newton matrix and
# its scratch arrays) instead of passing them as two tuples. The tuple form was measured (2-core machine,
# fastest of 5, step_profile.py's hydraulics cycle): bit-identical results, but the model's step cost 4 %
# more (12.9 against 12.4 us; most likely numba's reference counting of the arrays at each unpacking).
# With the stage functions inlined (inline="always") the step cost was the same, but the first compilation
# of the kernels took 1.6 s more CPU time (14.8 against 13.2 s), a cost every cold start pays.
@njit(cache=True)
def _substep(
    y,
    energies,
    audit,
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
    """One SDIRK2 sub-step from (time, y); updates y, energies and audit in place.

    Returns the Newton iterations used, -1 if Newton's method failed, or -2 if ``check_error`` and the local
    error estimate exceeds its tolerance (y, energies and audit are then unchanged).
    """
    derivative = work[0]
    residual = work[1]
    stage1 = work[2]
    stage2 = work[3]
    base = work[4]
    capacitance = work[5][:PRESSURE_COUNT]
    capacitance_slope = work[6][:PRESSURE_COUNT]
    stored_start = work[7][:PRESSURE_COUNT]  # m(t_n, y_n)
    stored = work[8][:PRESSURE_COUNT]  # m at a stage
    base_stored = work[9][:PRESSURE_COUNT]
    coefficient = GAMMA * step
    position_start = position0 + velocity * (time - step_start)
    node_stored_oil(y, position_start, parameters, stored_start)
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
    # stage 1, predicted by a linearly implicit Euler step in the pressures: the first Newton update from
    # Y1 = y_n, which needs only f(y_n), already evaluated with the Jacobian
    for i in range(STATE_COUNT):
        base[i] = y[i]
        residual[i] = coefficient * derivative[i]
    _lu_solve(matrix, pivots, residual)
    for i in range(STATE_COUNT):
        stage1[i] = y[i] + residual[i]
    for i in range(PRESSURE_COUNT):
        base_stored[i] = stored_start[i]
    time1 = time + GAMMA * step
    iterations1 = _solve_stage(
        stage1,
        base,
        base_stored,
        stored,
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
    # stage 2: base = m(y) + (1 - gamma) h g1 with h g1 = (m(Y1) - m(y)) / gamma (the spool: in y itself)
    ratio = (1.0 - GAMMA) / GAMMA
    position1 = position0 + velocity * (time1 - step_start)
    node_stored_oil(stage1, position1, parameters, stored)
    for i in range(PRESSURE_COUNT):
        base_stored[i] = stored_start[i] + ratio * (stored[i] - stored_start[i])
    # keep m(Y1) - m(y) for the error estimate (in ``base``, which the pressures do not need any more)
    for i in range(PRESSURE_COUNT):
        base[i] = stored[i] - stored_start[i]
    for i in range(STATE_COUNT):
        slope_part = stage1[i] - y[i]
        stage2[i] = y[i] + slope_part / GAMMA
    base[SPOOL_POSITION] = y[SPOOL_POSITION] + ratio * (stage1[SPOOL_POSITION] - y[SPOOL_POSITION])
    time2 = time + step
    iterations2 = _solve_stage(
        stage2,
        base,
        base_stored,
        stored,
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
    position2 = position0 + velocity * (time2 - step_start)
    node_stored_oil(stage2, position2, parameters, stored)
    # local error estimate: Y2 minus the first-order solution y + h k1 (in stored oil, divided by C),
    # filtered by (I - gamma h J)^-1 so that the stiff components, which L-stability damps anyway, do not
    # count (as in Hairer's RADAU5)
    if check_error:
        for i in range(PRESSURE_COUNT):
            residual[i] = (stored[i] - stored_start[i] - base[i] / GAMMA) / capacitance[i]
        residual[SPOOL_POSITION] = (
            stage2[SPOOL_POSITION] - base[SPOOL_POSITION] - stage1[SPOOL_POSITION] + y[SPOOL_POSITION]
        )
        _lu_solve(matrix, pivots, residual)
        for i in range(STATE_COUNT):
            if i == SPOOL_POSITION:
                scale = _SPOOL_ERROR_TOLERANCE
            else:
                scale = _PRESSURE_ERROR_TOLERANCE + _RELATIVE_ERROR_TOLERANCE * abs(y[i])
            if abs(residual[i]) > scale:
                return -2
    # what the Newton iterations left of the oil balance goes to the accumulator (far below a pascal there)
    imbalance = -step * (
        (1.0 - GAMMA) * _circuit_oil_rate(stage1, velocity, parameters)
        + GAMMA * _circuit_oil_rate(stage2, velocity, parameters)
    )
    for i in range(PRESSURE_COUNT):
        imbalance += stored[i] - stored_start[i]
    accumulator = stage2[PRESSURE_ACCUMULATOR]
    stage2[PRESSURE_ACCUMULATOR] = (
        accumulator - imbalance / accumulator_capacitance(accumulator, parameters)[0]
    )
    # energies: the same quadrature weights, (1 - gamma) h at stage 1 and gamma h at stage 2
    speed1, acceleration1 = motor_state_at(segments, segment_count, time1, parameters)
    speed2, acceleration2 = motor_state_at(segments, segment_count, time2, parameters)
    accumulate_energies(energies, (1.0 - GAMMA) * step, stage1, speed1, parameters)
    accumulate_energies(energies, GAMMA * step, stage2, speed2, parameters)
    accumulate_audit(audit, (1.0 - GAMMA) * step, stage1, speed1, acceleration1, velocity, parameters)
    accumulate_audit(audit, GAMMA * step, stage2, speed2, acceleration2, velocity, parameters)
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
    10 * STATE_COUNT
    + 2 * STATE_COUNT * STATE_COUNT
    + 3 * STATE_COUNT
    + 2 * 4
    + 2 * AUDIT_COUNT
    + 2 * (_MAXIMUM_SPLITS + 2)
)


@njit(cache=True)
def integrate_step(
    y,
    energies,
    audit,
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

    ``y`` (the 7 circuit states), ``energies`` (4 integrals) and ``audit`` (energy_audit.AUDIT_COUNT
    integrals) are updated in place. The motor motion
    comes from the segment table (motor.plan_motor_motion); the piston moves as
    x(t) = position + velocity (t - step_start) within the step. On failure y and the integrals are unchanged.
    """
    substeps = max(1, math.ceil(step_size / parameters[MAXIMUM_SUBSTEP] - 1e-9))
    nominal = step_size / substeps
    n = STATE_COUNT
    offset = 0
    work = workspace[offset : offset + 10 * n].reshape((10, n))
    offset += 10 * n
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
    trial_audit = workspace[offset : offset + AUDIT_COUNT]
    offset += AUDIT_COUNT
    saved_audit = workspace[offset : offset + AUDIT_COUNT]
    offset += AUDIT_COUNT
    pivots = workspace[offset : offset + n]  # row indices, stored as floats
    offset += n
    # pending pieces of the current nominal sub-step: (start time, length), processed last-in first-out
    pending_start = workspace[offset : offset + _MAXIMUM_SPLITS + 2]
    offset += _MAXIMUM_SPLITS + 2
    pending_length = workspace[offset : offset + _MAXIMUM_SPLITS + 2]
    copy_into(saved_y, y)
    copy_into(saved_energies, energies)
    copy_into(saved_audit, audit)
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
            copy_into(trial_y, y)
            copy_into(trial_energies, energies)
            copy_into(trial_audit, audit)
            smallest = length < nominal / 2.0 ** (_MAXIMUM_SPLITS - 1)
            used = _substep(
                trial_y,
                trial_energies,
                trial_audit,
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
                copy_into(y, trial_y)
                copy_into(energies, trial_energies)
                copy_into(audit, trial_audit)
                taken += 1
                iterations += used
                continue
            if length < nominal / 2.0**_MAXIMUM_SPLITS or depth + 2 > pending_start.shape[0]:
                copy_into(y, saved_y)
                copy_into(energies, saved_energies)
                copy_into(audit, saved_audit)
                return STEP_FAILED, taken, iterations
            half = 0.5 * length
            pending_start[depth] = start + half  # second half, done after the first
            pending_length[depth] = half
            pending_start[depth + 1] = start
            pending_length[depth + 1] = half
            depth += 2
    return STEP_OK, taken, iterations
