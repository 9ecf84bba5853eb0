"""The one model factory: Table 1, validation messages, overrides."""
import pytest
import yaml

from pneumatic_suspension.configuration import (MODEL_NAMES, SCHEMA, ConfigError, build_model,
                                                load_model, read_config, validate)
from pneumatic_suspension.physics.assembly.circuit import PneumaticCircuit


def test_table1_is_read_as_the_paper_gives_it(table1):
    assert table1['bellow.volume_m3'] == pytest.approx(11.6e-3)
    assert table1['bellow.volume_gradient_m2'] == 0.13
    assert table1['bellow.effective_area_m2'] == 0.13
    assert table1['tank.volume_m3'] == pytest.approx(27e-3)
    assert table1['pipe.length_m'] == 1.0
    assert table1['pipe.diameter_m'] == 0.018
    assert table1['initial_pressure_Pa'] == 4e5
    assert table1['initial_temperature_K'] == 293.0
    assert table1['pipe.fanno_delay_per_kg'] == 1250.0


def test_table1_pipe_gets_the_papers_friction_factor(table1):
    model = build_model({**table1, 'model': 'fanno_algebraic'})
    assert model.connectors[0].pipe.friction_factor == pytest.approx(0.03567, abs=5e-6)


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_every_model_builds_and_starts_at_the_initial_pressure(name):
    model = load_model(model=name)
    x = model.initial_state()
    outputs = model.outputs(0.0, x, (0.0, 0.0))
    assert model.name == name
    assert outputs['bellow_pressure_Pa'] == pytest.approx(4e5)
    assert outputs['tank_pressure_Pa'] == pytest.approx(4e5)
    assert outputs['bellow_force_N'] == pytest.approx(0.13 * (4e5 - 101325.0))


def test_pipe_models_join_tank_to_bellow(table1):
    model = build_model({**table1, 'model': 'incompressible_algebraic'})
    assert isinstance(model, PneumaticCircuit)
    pipe = model.connectors[0]
    assert model.chambers[pipe.upstream].name == 'tank'
    assert model.chambers[pipe.downstream].name == 'bellow'


def test_unknown_model_names_the_key_and_the_choices(table1_raw):
    with pytest.raises(ConfigError) as error:
        validate(table1_raw, {'model': 'magic'})
    message = str(error.value)
    assert "model = 'magic'" in message
    for name in MODEL_NAMES:
        assert name in message


@pytest.mark.parametrize('key, value, fragment', [
    ('tank.volume_m3', -0.01, 'tank.volume_m3 = -0.01: expected a number in [1e-06, 100]'),
    ('bellow.volume_m3', 0.0, 'bellow.volume_m3 = 0.0: expected a number in [1e-06, 10]'),
    ('gas.gamma', 2.0, 'gas.gamma = 2.0: expected a number in (1, 1.66667]'),
    ('pipe.length_m', 'long', "pipe.length_m = 'long': expected a number"),
    ('bellow.heat_transfer_coefficient_W_m2K', -1, 'expected a number in [0, 10000]'),
    ('pipe.friction', 'smooth', 'expected one of fully_rough, colebrook_white'),
])
def test_out_of_range_values_name_the_key_and_the_range(table1_raw, key, value, fragment):
    with pytest.raises(ConfigError) as error:
        validate(table1_raw, {key: value})
    assert fragment in str(error.value)


def test_missing_key_is_named(table1_raw):
    del table1_raw['tank']['volume_m3']
    with pytest.raises(ConfigError, match=r"missing key 'tank.volume_m3'.*\[m\^3\]"):
        validate(table1_raw)


def test_unknown_key_is_named_with_the_known_ones(table1_raw):
    table1_raw['pipe']['lenght_m'] = 1.0
    with pytest.raises(ConfigError,
                       match=r"unknown key 'pipe.lenght_m'; known keys: .*pipe.length_m"):
        validate(table1_raw)


def test_unknown_section_is_named(table1_raw):
    table1_raw['valve'] = {'dead_band_m': 0.01}
    with pytest.raises(ConfigError, match="unknown section 'valve'"):
        validate(table1_raw)


def test_yaml_exponents_without_sign_are_numbers(tmp_path, table1_raw):
    path = tmp_path / 'c.yaml'
    text = yaml.safe_dump(table1_raw).replace('initial_pressure_Pa: 400000.0',
                                              'initial_pressure_Pa: 4.5e5')
    path.write_text(text)
    assert 'initial_pressure_Pa: 4.5e5' in text
    assert validate(read_config(path))['initial_pressure_Pa'] == 4.5e5


def test_invalid_yaml_and_non_mapping_files_are_reported(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('pipe: [unclosed')
    with pytest.raises(ConfigError, match='not valid YAML'):
        read_config(bad)
    scalar = tmp_path / 'scalar.yaml'
    scalar.write_text('42')
    with pytest.raises(ConfigError, match='expected a mapping'):
        read_config(scalar)


def test_roughness_larger_than_a_tenth_of_the_diameter_is_rejected(table1_raw):
    with pytest.raises(ConfigError, match='pipe.roughness_m / pipe.diameter_m'):
        build_model(validate(table1_raw, {'pipe.roughness_m': 0.005, 'pipe.diameter_m': 0.02}))


def test_colebrook_white_option_and_explicit_friction_factor(table1_raw):
    white = build_model(validate(table1_raw, {'pipe.friction': 'colebrook_white',
                                              'model': 'fanno_algebraic'}))
    assert white.connectors[0].pipe.friction_factor > 0.03567
    given = build_model(validate(table1_raw, {'pipe.friction_factor': 0.02,
                                              'model': 'fanno_algebraic'}))
    assert given.connectors[0].pipe.friction_factor == 0.02


def test_every_key_has_a_unit_or_says_it_is_dimensionless():
    for key in SCHEMA:
        assert '[' in key.description or key.choices, key.path
