"""Configuration files to models: read (a train expanded into the circuit of its cars) and
built, the one way from a file to a model or a circuit."""
import os
from pathlib import Path
from typing import Any, Mapping, Optional

from ..physics.model import Model
from .airspring import build_model, validate
from .circuit import VehicleCircuit, build_circuit, circuit_section
from .keys import ConfigError
from .reading import find_config_file, read_yaml
from .train import train_circuit


def read_config(path: Optional[os.PathLike] = None, expand_train: bool = True) -> dict:
    """The nested mapping of a YAML file (Table 1 when ``path`` is None).

    A train's file (``train:``) is read as the circuit of its cars
    (:func:`.train.train_circuit`), unless ``expand_train`` is false.
    """
    path = Path(path) if path is not None else find_config_file()
    raw = read_yaml(path)
    if 'train' in raw and expand_train:     # the circuit of its cars
        if set(raw) != {'train'}:
            raise ConfigError(f'{path}: a train configuration has one top-level key, train')
        return {'circuit': train_circuit(raw['train'], path.parent)}
    return raw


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


def load_circuit(path) -> VehicleCircuit:
    """Read a YAML file whose top level is ``circuit:`` and build it."""
    try:
        return build_circuit(circuit_section(read_config(path)))
    except ConfigError as error:
        raise ConfigError(f'{path}: {error}') from None
