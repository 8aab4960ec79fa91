"""The closed loop of a scenario's trials as the trial-to-trial analysis sees it: gains, delays, learning.

Timing (`ilc_fmi.run.master`, the plant's `model_do_step`): the controller measures q(t_n) and answers with
tau_n; the plant applies over step n the command it received `input_delay` steps earlier plus a jitter of
0..`input_jitter` steps drawn per step from (seed, trial, n), never an older one than the step before
applied, of the commands tau_0, tau_1, ... that reached it one step after they were computed. So the
command acting over step n is tau[n - 1 - D_n], D_n = min(late_n, D_{n-1} + 1). The jitter is part of the
loop, and its draws are known from the seed: `command_delays` draws them as the plant does (its
splitmix64 hash), so that the linearised loop has the same time-varying delay as the trial. (Its average,
a fixed kernel, would not do: a command that the jitter drops or applies twice is a large multiplicative
noise in the feedback path, and it raises the map's peak on `ellipse` from 0.941 to 0.963.)
"""

from dataclasses import dataclass

import numpy as np

from ..scenario.initial_state import joint_vector, parameter_value

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_JITTER_SALT = 0x7A11  # the plant's salt of the jitter's stream


def _splitmix64_uniform(state):
    """Uniform in [0, 1) from each uint64 state, as the plant's `uniform` (one splitmix64 step)."""
    z = state + _GOLDEN
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)


def command_delays(seed, trial, steps, input_delay, input_jitter):
    """D_n, n = 0 .. steps - 1: the command acting over step n is tau[n - 1 - D_n] (the plant's choose_command)."""
    n = np.arange(steps, dtype=np.uint64)
    late = np.full(steps, int(input_delay))
    if input_jitter > 0:
        state = (np.uint64(int(seed) & 0xFFFFFFFF) << np.uint64(32)) ^ np.uint64(int(trial) & 0xFFFFFFFF) \
            ^ (n * np.uint64(0xD1B54A32D192ED03)) ^ (np.uint64(_JITTER_SALT) << np.uint64(48))
        late += ((int(input_jitter) + 1) * _splitmix64_uniform(state)).astype(int)
    delays = np.empty(steps, dtype=int)
    applied = 0
    for step in range(steps):
        applied = max(step - late[step], applied, 0)
        delays[step] = step - applied
    return delays


@dataclass(frozen=True)
class Loop:
    """What closes the loop around the arm and updates tau_ilc between trials; vectors per joint."""

    Kp: np.ndarray  # N.m/rad
    Kd: np.ndarray  # N.m.s/rad
    gamma: np.ndarray  # gamma * gamma_weight, 1
    shift: int  # learning_shift, samples
    cutoff: float  # Q-filter cutoff, Hz, 0 = off
    dt: float  # s
    delays: np.ndarray  # command_delays of the trial's steps
    velocity_by_difference: bool  # the controller's qd is the backward difference of the reported q

    @property
    def joints(self):
        return len(self.Kp)


def scenario_loop(scenario, dt, samples, trial):
    """The Loop of a loaded scenario's values (after any --set), for a trial of `samples` steps."""
    plant, controller = scenario.units["plant"], scenario.units["controller"]
    gamma = float(parameter_value(controller, "gamma")) * joint_vector(controller, "gamma_weight")
    by_difference = str(parameter_value(plant, "velocity_from_position")).lower() in ("true", "1")
    return Loop(Kp=joint_vector(controller, "Kp"), Kd=joint_vector(controller, "Kd"), gamma=gamma,
                shift=int(parameter_value(controller, "learning_shift")),
                cutoff=float(parameter_value(controller, "q_filter_cutoff")), dt=float(dt),
                delays=command_delays(scenario.trials.seed, trial, samples, int(parameter_value(plant, "input_delay")),
                                      int(parameter_value(plant, "input_jitter"))),
                velocity_by_difference=by_difference)
