"""The vocabulary of every configuration: its error, its keys with units and ranges, and the
YAML loader that refuses what a key cannot be."""
from collections.abc import Hashable
from dataclasses import dataclass
import math
import re
import reprlib
from typing import Any, Optional

import yaml



FRICTION_MODELS = ('fully_rough', 'colebrook_white')


class ConfigError(ValueError):
    """A configuration key is missing, unknown, or out of its accepted range."""


REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One configuration key: its accepted range, default and meaning (with unit)."""

    path: str
    description: str
    default: Any = REQUIRED
    minimum: Optional[float] = None
    maximum: Optional[float] = None
    exclusive_minimum: bool = False
    choices: Optional[tuple] = None

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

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


def positive_key(path, description, default=REQUIRED, maximum=None):
    """A key > 0 (a length, a ratio) with an optional upper bound."""
    return Key(path, description, default, 0.0, maximum, exclusive_minimum=True)


def key_between(path, description, low, high, default=REQUIRED):
    """A key in ``[low, high]``: the range where the models are physics, not overflow."""
    return Key(path, description, default, low, high)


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
