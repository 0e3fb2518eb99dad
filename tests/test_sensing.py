"""State feedback: 100 Hz sampling, 12 ms delay, Table III noise."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hoverkit.sim.plant import NonIdealities
from hoverkit.sim.sensing import Feedback, rotation_exp

NOISELESS = NonIdealities(
    position_noise_m=0.0, velocity_noise_m_s=0.0, attitude_noise_rad=0.0, rate_noise_rad_s=0.0
)


def state(k: int):
    """A state that encodes its step number (position x = k)."""
    return np.array([float(k), 0.0, 0.0]), np.zeros(3), np.eye(3), np.zeros(3)


def test_feedback_is_sampled_every_fifth_step_and_arrives_six_steps_late():
    fb = Feedback(NOISELESS, dt=0.002, rng=np.random.default_rng(0))
    assert (fb.period_steps, fb.delay_steps) == (5, 6)
    fb.reset(*state(0))
    seen = []
    for k in range(40):
        fb.update(k, *state(k))
        seen.append(fb.position[0])
    for k, x in enumerate(seen):
        # newest sample s (a multiple of 5) with s + 6 <= k; before the first: the initial state
        expected = max([s for s in range(0, k + 1, 5) if s + 6 <= k], default=0)
        assert x == expected, k


def test_ideal_feedback_is_the_state_itself():
    fb = Feedback(NonIdealities.ideal(), dt=0.002, rng=np.random.default_rng(0))
    assert (fb.period_steps, fb.delay_steps) == (1, 0)
    for k in range(5):
        fb.update(k, *state(k))
        assert fb.position[0] == k


def test_noise_has_the_table_iii_deviations():
    ni = NonIdealities(feedback_rate_hz=None, feedback_delay_s=0.0)
    fb = Feedback(ni, dt=0.002, rng=np.random.default_rng(1))
    p, v, R, w = np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3)
    rows = []
    for k in range(4000):
        fb.update(k, p, v, R, w)
        E = fb.rotation
        rot = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        rows.append(np.concatenate([fb.position, fb.velocity, rot, fb.rate]))
    std = np.std(np.array(rows), axis=0)
    expected = np.repeat([6.4e-4, 1.4e-3, 1.2e-3, 2.7e-3], 3)
    assert std == pytest.approx(expected, rel=0.06)
    assert np.allclose(fb.rotation.T @ fb.rotation, np.eye(3), atol=1e-12)


@pytest.mark.parametrize("phi", [(0.0, 0.0, 0.0), (0.1, -0.2, 0.3), (0.0, 0.0, math.pi / 2)])
def test_rotation_exp_turns_by_the_vector_length(phi):
    phi = np.array(phi)
    R = rotation_exp(phi)
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
    angle = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2)))
    assert angle == pytest.approx(np.linalg.norm(phi), abs=1e-12)
    assert np.allclose(R @ phi, phi, atol=1e-12)  # the axis is fixed
