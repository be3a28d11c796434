import numpy as np
import pytest

import wrist_gym

FE_RANGE = np.radians([-75.0, 75.0])
RUD_RANGE = np.radians([-45.0, 25.0])


def rom_grid(n=9):
    """(q1, q2) pairs on a grid over the paper's ROM: FE ±75°, RUD −45°..25°."""
    q1, q2 = np.meshgrid(np.linspace(*FE_RANGE, n), np.linspace(*RUD_RANGE, n))
    return np.stack([q1.ravel(), q2.ravel()], axis=1)


@pytest.fixture(params=wrist_gym.JOINT_TYPES)
def joint(request):
    return request.param
