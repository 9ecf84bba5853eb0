"""YAML to a validated model: the one factory that the command line, the nodes and the tests use.

A configuration is a mapping (see ``config/paper_table1.yaml``): the model
name, the state at rest, and the bellow, tank and pipe sections. Every key
ends with its unit. :data:`SCHEMA` lists every key with its range and
default; an invalid configuration raises :class:`ConfigError` naming the key
and the accepted range.

>>> model = load_model(model='incompressible_differential', overrides={'pipe.length_m': 0.5})
>>> model.name, model.connectors[0].pipe.length_m
('incompressible_differential', 0.5)
"""
from collections.abc import Hashable
from dataclasses import dataclass
import math
import os
from pathlib import Path
import re
import reprlib
import stat
import sys
from typing import Any, Mapping, Optional

import yaml

from . import PACKAGE
from .physics.chamber import (DEFAULT_BELLOW_HEAT_TRANSFER_COEFFICIENT,
                              DEFAULT_TANK_HEAT_TRANSFER_COEFFICIENT, Bellow, Chamber,
                              WallHeatExchange, equivalent_wall_area)
from .physics.circuit import PneumaticCircuit
from .physics.friction import colebrook_fully_rough, colebrook_white
from .physics.gas import GAMMA_AIR, P_ATMOSPHERIC, R_AIR, PerfectGas
from .physics.model import Model
from .physics.monolithic import (AirspringGeometry, BergParameters, EquivalentMechanical,
                                 OscillatingAirMass)
from .physics.pipe import PipeGeometry
from .physics.pipe_models import PIPE_MODELS
DEFAULT_CONFIG = 'paper_table1.yaml'
MONOLITHIC_MODELS = ('oscillating_air_mass', 'equivalent_mechanical')
#: Every model name a configuration may select: the four pipe models, then the monolithic two.
MODEL_NAMES = tuple(PIPE_MODELS) + MONOLITHIC_MODELS
FRICTION_MODELS = ('fully_rough', 'colebrook_white')


class ConfigError(ValueError):
    """A configuration key is missing, unknown, or out of its accepted range."""


_REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One configuration key: its accepted range, default and meaning (with unit)."""

    path: str
    description: str
    default: Any = _REQUIRED
    minimum: Optional[float] = None
    maximum: Optional[float] = None
    exclusive_minimum: bool = False
    choices: Optional[tuple] = None

    @property
    def required(self) -> bool:
        return self.default is _REQUIRED

    def accepted(self) -> str:
        """The accepted range as a sentence fragment."""
        if self.choices:
            return 'one of ' + ', '.join(map(str, self.choices))
        low = '(' if self.exclusive_minimum else '['
        high = ']' if self.maximum is not None else ')'
        lo = '-inf' if self.minimum is None else f'{self.minimum:g}'
        hi = 'inf' if self.maximum is None else f'{self.maximum:g}'
        return f'a number in {low}{lo}, {hi}{high}'

    def validate(self, value):
        if value is None:
            # YAML's null (~): only a key that is derived unless given may be left so.
            if self.default is None:
                return None
            raise ConfigError(f'{self.path} = null: expected {self.accepted()} '
                              f'({self.description})')
        if self.choices:
            if value not in self.choices:
                raise ConfigError(f'{self.path} = {excerpt(value)}: expected {self.accepted()}')
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f'{self.path} = {excerpt(value)}: expected {self.accepted()}')
        value = float(value)
        too_low = self.minimum is not None and (
            value <= self.minimum if self.exclusive_minimum else value < self.minimum)
        too_high = self.maximum is not None and value > self.maximum
        if not math.isfinite(value) or too_low or too_high:
            raise ConfigError(f'{self.path} = {excerpt(value)}: expected {self.accepted()} '
                              f'({self.description})')
        return value


def _positive(path, description, default=_REQUIRED, maximum=None):
    """A key > 0 (a length, a ratio) with an optional upper bound."""
    return Key(path, description, default, 0.0, maximum, exclusive_minimum=True)


def _between(path, description, low, high, default=_REQUIRED):
    """A key in ``[low, high]``: the range where the models are physics, not overflow."""
    return Key(path, description, default, low, high)


def _chamber_keys(section, what, heat_transfer_coefficient):
    return [
        Key(f'{section}.heat_transfer_coefficient_W_m2K',
            f'{what} inner-wall heat transfer coefficient h [W/(m^2 K)]; 0 = adiabatic',
            heat_transfer_coefficient, 0.0, 1e4),
        _between(f'{section}.wall_area_m2', f'{what} inner wall area [m^2]; default: a '
                 'cylinder of length twice its diameter', 1e-6, 1e4, None),
        _between(f'{section}.wall_temperature_K',
                 f'{what} wall temperature [K]; default: initial_temperature_K', 1.0, 2000.0,
                 None),
    ]


#: Every configuration key, in file order. The bounds are wide but physical: a tank of
#: 1e-200 m^3 or a gas constant of 1e308 is an overflow or a division by zero, not an airspring.
SCHEMA = [
    Key('model', 'model to build', 'fanno_differential', choices=MODEL_NAMES),
    _between('initial_pressure_Pa', 'absolute pressure at rest in every chamber [Pa]',
             1e3, 1e8),
    _between('initial_temperature_K', 'air temperature at rest [K]', 1.0, 2000.0),
    _between('atmospheric_pressure_Pa', 'ambient pressure p_a of Eq. 3 [Pa]', 0.0, 1e6,
             P_ATMOSPHERIC),
    _between('gas.gas_constant_J_kgK', 'specific gas constant R [J/(kg K)]', 10.0, 1e4, R_AIR),
    Key('gas.gamma', 'ratio of specific heats gamma [-]', GAMMA_AIR, 1.0, 5.0 / 3.0,
        exclusive_minimum=True),
    _between('bellow.volume_m3', 'nominal bellow volume V_b0 [m^3]', 1e-6, 10.0),
    _between('bellow.volume_gradient_m2', 'bellow volume gradient dV_b/dz [m^2]', 1e-6, 10.0),
    _between('bellow.effective_area_m2', 'bellow effective area A_e of Eq. 3 [m^2]',
             1e-6, 10.0),
    _between('bellow.crushing_min_m', 'lowest crushing, the full extension [m]; default '
             '-V_b0/(dV_b/dz), the volume doubled', -10.0, 0.0, None),
    _positive('bellow.crushing_max_m', 'highest crushing [m], below V_b0/(dV_b/dz); default '
              '0.9 V_b0/(dV_b/dz), the volume down to a tenth', None, 10.0),
    *_chamber_keys('bellow', 'bellow', DEFAULT_BELLOW_HEAT_TRANSFER_COEFFICIENT),
    _between('tank.volume_m3', 'auxiliary tank volume V_r [m^3]', 1e-6, 100.0),
    *_chamber_keys('tank', 'tank', DEFAULT_TANK_HEAT_TRANSFER_COEFFICIENT),
    _between('pipe.length_m', 'pipe length L_p [m]', 1e-4, 1000.0),
    _between('pipe.diameter_m', 'pipe diameter d_p [m]', 1e-4, 1.0),
    _positive('pipe.roughness_m', 'pipe wall roughness epsilon [m]', 0.15e-3, maximum=0.01),
    Key('pipe.friction', 'friction law for lambda: Eq. 18, or Colebrook-White at '
        'design_reynolds_number', 'fully_rough', choices=FRICTION_MODELS),
    _between('pipe.design_reynolds_number', 'Reynolds number [-] at which '
             'colebrook_white evaluates lambda', 1.0, 1e9, 1e5),
    Key('pipe.friction_factor', 'Darcy lambda [-]; overrides the friction law when given',
        None, 0.0, 1.0),
    Key('pipe.lumped_loss', 'lumped loss coefficient zeta of the incompressible models [-]',
        1.0, 0.0, 1e4),
    _between('pipe.fanno_delay_per_kg', 'delay parameter alpha of Eq. 17 [1/kg]', 1e-3, 1e9,
             1250.0),
    _between('equivalent_mechanical.parallel_stiffness_N_m', 'Berg k1 [N/m]; '
             'default from the geometry', 1e-3, 1e12, None),
    _between('equivalent_mechanical.series_stiffness_N_m', 'Berg k2 [N/m]; '
             'default from the geometry', 1e-3, 1e12, None),
    _between('equivalent_mechanical.mass_kg', 'Berg mass M [kg]; default from the geometry',
             1e-9, 1e9, None),
    _between('equivalent_mechanical.damping_coefficient', 'Berg damper c [N (s/m)^beta]; '
             'default from the geometry', 0.0, 1e12, None),
    Key('equivalent_mechanical.damping_exponent', 'Berg damper exponent beta [-]', 2.0, 1.0, 2.0),
]
_KEYS = {key.path: key for key in SCHEMA}
_SECTIONS = {path.split('.')[0] for path in _KEYS if '.' in path}


def _flatten(mapping: Mapping, prefix: str = '') -> dict:
    flat = {}
    for name, value in mapping.items():
        path = f'{prefix}{name}'
        if isinstance(value, Mapping):
            if path not in _SECTIONS:
                raise ConfigError(f'unknown section {path!r}; sections are '
                                  + ', '.join(sorted(_SECTIONS)))
            flat.update(_flatten(value, path + '.'))
        else:
            flat[path] = value
    return flat


def validate(raw: Mapping, overrides: Optional[Mapping[str, Any]] = None) -> dict:
    """A flat, complete, validated configuration ``{'pipe.length_m': 1.0, ...}``.

    Parameters
    ----------
    raw : mapping
        The nested configuration as read from YAML.
    overrides : mapping, optional
        Flat ``{'pipe.length_m': 0.5}`` values that replace those of ``raw``.
    """
    if 'circuit' in (raw or {}):
        raise ConfigError('a circuit configuration (circuit: ...): `pneumatic-suspension '
                          'simulate` runs it; this takes a one-airspring configuration such as '
                          'config/paper_table1.yaml')
    flat = _flatten(raw or {})
    flat.update(overrides or {})
    unknown = sorted(set(flat) - set(_KEYS))
    if unknown:
        raise ConfigError(f'unknown key {unknown[0]!r}; known keys: ' + ', '.join(_KEYS))
    config = {}
    for path, key in _KEYS.items():
        value = flat.get(path, key.default)
        if value is _REQUIRED:
            raise ConfigError(f'missing key {path!r}: {key.description}, {key.accepted()}')
        config[path] = key.validate(value)
    return config


#: The largest configuration file read [bytes]: a car's is some 5 kB, a train's a few
#: hundred bytes; beyond this a file is a mistake (or a hostile one), refused before it is read.
MAX_CONFIG_BYTES = 1 << 20

_EXCERPT = reprlib.Repr()
_EXCERPT.maxstring = _EXCERPT.maxother = 60
_EXCERPT.maxlist = _EXCERPT.maxdict = _EXCERPT.maxtuple = 4
_EXCERPT.maxlevel = 2


def excerpt(value) -> str:
    """A short repr of ``value`` for a message: at most some 60 characters of a string, four
    items of a list or mapping, two levels deep (a YAML bomb's value is not expanded)."""
    return _EXCERPT.repr(value)


def name_problem(name) -> Optional[str]:
    """What is wrong with a name of a configuration's component (a chamber, a connector, an
    airspring, a car), or None: names are strings (YAML reads ``1:`` as a number, ``on:`` as
    true), non-empty."""
    if isinstance(name, (bool, int, float)):
        kind = 'true or false' if isinstance(name, bool) else 'a number'
        return f'the name {name!r} is read as {kind}, not a string: quote it (\'{name}\')'
    if not isinstance(name, str):
        return f'the name {excerpt(name)} is a {type(name).__name__}, not a string'
    if not name:
        return 'an empty name'
    return None


class YamlLoader(yaml.SafeLoader):
    """YAML as engineers write it, and refusing what would silently lose a value.

    YAML 1.1 reads ``4.0e5`` (no exponent sign) as a string: read floats.
    PyYAML keeps the last of two equal keys: two chambers of one name would
    be one; refuse it.
    """

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, Hashable):
                raise yaml.constructor.ConstructorError(
                    None, None, f'a key that is a {type(key).__name__}: keys are names',
                    key_node.start_mark)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f'duplicate key {excerpt(key)}', key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


YamlLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'''^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$''', re.X),
    list('-+0123456789.'))


def find_config_file(name: str = DEFAULT_CONFIG) -> Path:
    """Locate a shipped parameter file: the package's share directory or the source tree."""
    candidates = []
    try:  # A ROS 2 workspace: the ament index knows the share directory.
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config' / name)
    except Exception:  # noqa: BLE001 -- not installed, or the package is not in the index
        pass
    candidates += [Path(sys.prefix) / 'share' / PACKAGE / 'config' / name,
                   Path(__file__).resolve().parent.parent / 'config' / name]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f'{name} not found in ' + ', '.join(map(str, candidates)))


def read_config(path: Optional[os.PathLike] = None, expand_train: bool = True) -> dict:
    """The nested mapping of a YAML file (Table 1 when ``path`` is None).

    A train's file (``train:``) is read as the circuit of its cars
    (:func:`.circuit_config.train_circuit`), unless ``expand_train`` is false.
    """
    path = Path(path) if path is not None else find_config_file()
    try:
        raw = yaml.load(_config_text(path), Loader=YamlLoader) or {}
    except yaml.YAMLError as error:
        raise ConfigError(f'{path}: not valid YAML: {" ".join(str(error).split())[:300]}') \
            from error
    except RecursionError:
        raise ConfigError(f'{path}: nested too deeply (a configuration is a few levels of '
                          'mappings)') from None
    if not isinstance(raw, Mapping):
        raise ConfigError(f'{path}: expected a mapping of keys, got {type(raw).__name__}')
    if 'train' in raw and expand_train:     # the circuit of its cars (circuit_config.py)
        from .circuit_config import train_circuit
        if set(raw) != {'train'}:
            raise ConfigError(f'{path}: a train configuration has one top-level key, train')
        return {'circuit': train_circuit(raw['train'], path.parent)}
    return raw


def _config_text(path: Path) -> str:
    """The text of a configuration file, refused in one sentence if it is no regular file (a
    directory, a FIFO that would block), too large, unreadable or not text."""
    try:
        status = path.stat()
        if not stat.S_ISREG(status.st_mode):
            raise ConfigError(f'{path}: not a regular file; a configuration is a YAML file')
        if status.st_size > MAX_CONFIG_BYTES:
            raise ConfigError(f'{path}: {status.st_size} bytes, over the {MAX_CONFIG_BYTES} '
                              'a configuration may have (a car\'s is some 5 kB)')
        with open(path, 'rb') as stream:
            data = stream.read(MAX_CONFIG_BYTES + 1)     # it may have grown since
    except OSError as error:
        raise ConfigError(f'{path}: cannot read it ({error.strerror or error}); '
                          'a configuration is a YAML file') from None
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError(f'{path}: over the {MAX_CONFIG_BYTES} bytes a configuration may have')
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError:
        raise ConfigError(f'{path}: not a text file (a YAML configuration is expected)') from None


def _friction_factor(c: dict) -> float:
    if c['pipe.friction_factor'] is not None:
        return c['pipe.friction_factor']
    relative_roughness = c['pipe.roughness_m'] / c['pipe.diameter_m']
    if relative_roughness > 0.1:
        raise ConfigError(f'pipe.roughness_m / pipe.diameter_m = {relative_roughness:g}: '
                          'expected at most 0.1')
    if c['pipe.friction'] == 'fully_rough':
        return colebrook_fully_rough(relative_roughness)                   # Eq. 18
    return colebrook_white(c['pipe.design_reynolds_number'], relative_roughness)


def _heat_exchange(c: dict, section: str, volume: float) -> WallHeatExchange:
    area = c[f'{section}.wall_area_m2'] or equivalent_wall_area(volume)
    wall_temperature = c[f'{section}.wall_temperature_K'] or c['initial_temperature_K']
    return WallHeatExchange(c[f'{section}.heat_transfer_coefficient_W_m2K'], area,
                            wall_temperature)


def build_model(c: dict) -> Model:
    """The model a validated configuration (from :func:`validate`) describes.

    A combination of values that passes each key's range but still makes no
    model (a division by zero, an overflow) is a ConfigError too.
    """
    try:
        return _build_model(c)
    except ArithmeticError as error:
        raise ConfigError(f'this configuration gives no {c["model"]} model ({error}): '
                          'check its extreme values') from error


def _build_model(c: dict) -> Model:
    gas = PerfectGas(c['gas.gas_constant_J_kgK'], c['gas.gamma'])
    bellow = Bellow('bellow', c['bellow.volume_m3'],
                    _heat_exchange(c, 'bellow', c['bellow.volume_m3']),
                    volume_gradient_m2=c['bellow.volume_gradient_m2'],
                    effective_area_m2=c['bellow.effective_area_m2'],
                    crushing_min_m=c['bellow.crushing_min_m'],
                    crushing_max_m=c['bellow.crushing_max_m'])
    if not bellow.crushing_range_m[1] < bellow.volume_limit_m:
        raise ConfigError(f'bellow.crushing_max_m = {bellow.crushing_range_m[1]!r}: expected '
                          f'below V_b0/(dV_b/dz) = {bellow.volume_limit_m:.6g} m, where the '
                          'bellow\'s volume ends')
    tank = Chamber('tank', c['tank.volume_m3'], _heat_exchange(c, 'tank', c['tank.volume_m3']))
    pipe = PipeGeometry(c['pipe.length_m'], c['pipe.diameter_m'], _friction_factor(c),
                        c['pipe.lumped_loss'])
    name = c['model']
    if name in PIPE_MODELS:
        # The paper's orientation: port a is the tank, port b the bellow, q = q_tb.
        connector = PIPE_MODELS[name]('pipe', pipe, gas, upstream=1, downstream=0,
                                      delay_per_kg=c['pipe.fanno_delay_per_kg'])
        return PneumaticCircuit([bellow, tank], [connector], gas, c['initial_pressure_Pa'],
                                c['initial_temperature_K'], c['atmospheric_pressure_Pa'],
                                name=name)
    geometry = AirspringGeometry(bellow, tank, pipe, gas, c['initial_pressure_Pa'],
                                 c['initial_temperature_K'], c['atmospheric_pressure_Pa'])
    if name == 'oscillating_air_mass':
        return OscillatingAirMass(geometry)
    return EquivalentMechanical(geometry, _berg_parameters(c, geometry))


def _berg_parameters(c: dict, geometry: AirspringGeometry) -> BergParameters:
    derived = BergParameters.from_geometry(geometry)
    given = {name: c[f'equivalent_mechanical.{name}'] for name in (
        'parallel_stiffness_N_m', 'series_stiffness_N_m', 'mass_kg', 'damping_coefficient',
        'damping_exponent')}
    return BergParameters(**{name: getattr(derived, name) if value is None else value
                             for name, value in given.items()})


def load_model(path: Optional[os.PathLike] = None, model: Optional[str] = None,
               overrides: Optional[Mapping[str, Any]] = None) -> Model:
    """Read, validate and build: the one way to get a model from a configuration.

    Parameters
    ----------
    path : path, optional
        A YAML file; Table 1 (``config/paper_table1.yaml``) by default.
    model : str, optional
        Overrides the file's ``model`` key.
    overrides : mapping, optional
        Flat key paths to values, e.g. ``{'pipe.length_m': 0.5}``.
    """
    overrides = dict(overrides or {})
    if model is not None:
        overrides['model'] = model
    return build_model(validate(read_config(path), overrides))
