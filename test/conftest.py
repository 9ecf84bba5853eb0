"""Shared fixtures: Table 1 and its models."""
import pytest

from pneumatic_suspension.config import read_config, validate
from pneumatic_suspension.physics.gas import PerfectGas
from pneumatic_suspension.physics.pipe import PipeGeometry

TABLE1_LAMBDA = 0.03567


@pytest.fixture
def table1_raw():
    """The nested Table 1 configuration as read from config/paper_table1.yaml."""
    return read_config()


@pytest.fixture
def table1(table1_raw):
    """Table 1, validated and flat."""
    return validate(table1_raw)


@pytest.fixture
def air():
    return PerfectGas()


@pytest.fixture
def table1_pipe():
    return PipeGeometry(length_m=1.0, diameter_m=0.018, friction_factor=TABLE1_LAMBDA)
