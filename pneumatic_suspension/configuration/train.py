"""A train of cars as one circuit: the cars' circuits side by side, joined by the main pipe."""
from pathlib import Path
from typing import Mapping


from .circuit import CIRCUIT_KEYS, checked_keys, section_of
from .keys import ConfigError, excerpt
from .reading import read_yaml


#: What the cars of one circuit share: one gas, one atmosphere, one initial temperature.
_SHARED_KEYS = ('gas_constant_J_kgK', 'gamma', 'atmospheric_pressure_Pa', 'initial_temperature_K')


def cars_in_one_circuit(cars: Mapping) -> dict:
    """One ``circuit:`` mapping of several cars' circuits, side by side (a train's cars).

    ``cars`` maps a car's name to its ``circuit:`` mapping. Every chamber,
    connector and airspring is renamed ``<car>.<name>`` (``car2.bellow_1L``;
    JointState names ``car2.1L``); what a car's circuit-level keys gave its
    chambers (their initial pressure, their walls' temperature) they keep. The
    cars must share :data:`_SHARED_KEYS` (one gas, one atmosphere, one initial
    temperature).
    The cars share no chamber: coupling them (a train's main pipe) is a
    connector between their chambers added to the result.

    Examples
    --------
    >>> from pneumatic_suspension.configuration import find_config_file, read_config
    >>> car = read_config(find_config_file('car.yaml'))['circuit']
    >>> train = cars_in_one_circuit({'car1': car, 'car2': car})
    >>> sorted(train['airsprings'])[:3], train['connectors']['car2.levelling_1L']['to']
    (['car1.1L', 'car1.1R', 'car1.2L'], 'car2.bellow_1L')
    """
    joined = {'chambers': {}, 'connectors': {}, 'airsprings': {}}
    shared = None
    for car, raw in cars.items():
        if not isinstance(raw, Mapping):
            raise ConfigError(f'{car}: expected a circuit mapping')
        if '.' in car:        # car a's b.tank and car a.b's tank would both be a.b.tank
            raise ConfigError(f'train.cars.{car}: a car\'s name has no dot (its components are '
                              'named <car>.<name>)')
        defaults = checked_keys(CIRCUIT_KEYS, f'{car}.circuit', {
            k: v for k, v in raw.items() if k not in ('chambers', 'connectors', 'airsprings')})
        common = {k: defaults[k] for k in _SHARED_KEYS}
        if shared is None:
            shared = common
            joined.update(common)
        elif common != shared:
            raise ConfigError(f'{car}: its ' + ', '.join(_SHARED_KEYS) + ' must be the first '
                              f'car\'s ({shared})')
        for name, values in section_of(raw, 'chambers', car).items():
            if not isinstance(values, Mapping):
                raise ConfigError(f'{car}.chambers.{name}: expected a mapping of keys (kind, '
                                  f'...), got {excerpt(values)}')
            values = dict(values)
            if values.get('kind') in ('tank', 'bellow'):
                values.setdefault('initial_pressure_Pa', defaults['initial_pressure_Pa'])
                values.setdefault('wall_temperature_K', defaults['initial_temperature_K'])
            joined['chambers'][f'{car}.{name}'] = values
        for name, values in section_of(raw, 'connectors', car).items():
            if not isinstance(values, Mapping):
                raise ConfigError(f'{car}.connectors.{name}: expected a mapping of keys (kind, '
                                  f'from, to, ...), got {excerpt(values)}')
            values = dict(values)
            for port in ('from', 'to', 'vent'):
                if isinstance(values.get(port), str):     # else refused, as it is, by _port
                    values[port] = f'{car}.{values[port]}'
            if 'sensors' in values and isinstance(values['sensors'], list):
                values['sensors'] = [f'{car}.{s}' if isinstance(s, str) else s
                                     for s in values['sensors']]
            joined['connectors'][f'{car}.{name}'] = values
        for airspring, bellow in section_of(raw, 'airsprings', car).items():
            joined['airsprings'][f'{car}.{airspring}'] = (f'{car}.{bellow}'
                                                          if isinstance(bellow, str) else bellow)
    joined['initial_pressure_Pa'] = 5.0e5        # unused: every chamber has its own
    return joined


#: The most cars a train may have: 32 cars step in some 200 us (bench_circuit), and a long
#: passenger train has some 20; beyond, a file is refused before its cars are built.
MAX_TRAIN_CARS = 32


#: The keys of a train's main pipe besides those of its connector kind.
_MAIN_PIPE_KEYS = ('chamber', 'kind')


def train_circuit(train: Mapping, directory: Path) -> dict:
    """The ``circuit:`` mapping of a ``train:`` configuration (a file's, relative to ``directory``).

        train:
          cars: {car1: car.yaml, car2: car.yaml}     # circuit files, relative to this one
          main_pipe:                                 # optional: joins consecutive cars
            chamber: main_reservoir                  # the chamber of each car it joins
            kind: fanno_differential                 # a connector kind (default this one)
            length_m: 25.0
            diameter_m: 0.025

    The cars side by side (:func:`cars_in_one_circuit`), and for each pair
    of consecutive cars a connector ``main_pipe_<a>_<b>`` of the main
    pipe's kind and keys from one car's ``chamber`` to the next's, a weak
    coupling unless the main pipe says ``weak_coupling: false`` (each car's
    block of the stepper's W then factorised alone: the cost linear in cars).
    """
    if not isinstance(train, Mapping):
        raise ConfigError('train: expected a mapping (cars, main_pipe)')
    unknown = sorted(set(train) - {'cars', 'main_pipe'})
    if unknown:
        raise ConfigError(f'train.{unknown[0]}: unknown key (cars, main_pipe)')
    cars = section_of(train, 'cars', 'train')
    if len(cars) > MAX_TRAIN_CARS:
        raise ConfigError(f'train.cars: {len(cars)} cars, over the {MAX_TRAIN_CARS} a train may '
                          'have (a long passenger train has some 20)')
    circuits, files = {}, {}
    for name, file in cars.items():
        if not isinstance(file, str):
            raise ConfigError(f'train.cars.{name}: expected the path of a circuit file')
        path = (Path(directory) / file).resolve()
        if path not in files:           # each car file read once, however many cars it makes
            try:
                files[path] = read_yaml(path)
            except ConfigError as error:
                raise ConfigError(f'train.cars.{name}: {error}') from None
        raw = files[path]
        if set(raw) != {'circuit'}:
            raise ConfigError(f'train.cars.{name}: {file} is not a circuit configuration'
                              + (' (a car cannot be a train)' if 'train' in raw else ''))
        circuits[name] = raw['circuit']
    joined = cars_in_one_circuit(circuits)
    pipe = train.get('main_pipe')
    if pipe is None:
        return joined
    return with_main_pipe(joined, list(circuits), pipe)


def with_main_pipe(joined: dict, names: list, pipe) -> dict:
    """``joined`` (:func:`cars_in_one_circuit` of the cars ``names``, in order) with a
    ``main_pipe_<a>_<b>`` connector from each car's ``pipe['chamber']`` to the next's."""
    if not isinstance(pipe, Mapping) or 'chamber' not in pipe:
        raise ConfigError('train.main_pipe: expected a mapping with chamber (the chamber of '
                          'each car it joins), kind and the kind\'s keys')
    for first, second in zip(names, names[1:]):
        for car in (first, second):
            if f'{car}.{pipe["chamber"]}' not in joined['chambers']:
                raise ConfigError(f'train.main_pipe.chamber: {pipe["chamber"]!r} is not a '
                                  f'chamber of {car}')
        joined['connectors'][f'main_pipe_{first}_{second}'] = {
            'kind': pipe.get('kind', 'fanno_differential'), 'weak_coupling': True,
            **{k: v for k, v in pipe.items() if k not in _MAIN_PIPE_KEYS},
            'from': f'{first}.{pipe["chamber"]}', 'to': f'{second}.{pipe["chamber"]}'}
    return joined
