from __future__ import annotations

import pytest

from services.policies.kinematics import ArmKinematics


@pytest.fixture(scope="session")
def kin():
    k = ArmKinematics("right")
    yield k
    k.close()
