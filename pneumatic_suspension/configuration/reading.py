"""Configuration files found and read: the shipped ones by name, any file's YAML as a mapping,
refused in one sentence if it is not a small regular text file of valid YAML."""
import os
from pathlib import Path
import stat
import sys
from typing import Mapping, Optional

import yaml

from .. import PACKAGE
from .keys import MAX_CONFIG_BYTES, ConfigError, YamlLoader


DEFAULT_CONFIG = 'paper_table1.yaml'


def find_config_file(name: str = DEFAULT_CONFIG) -> Path:
    """Locate a shipped parameter file: the package's share directory or the source tree."""
    candidates = []
    try:  # A ROS 2 workspace: the ament index knows the share directory.
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config' / name)
    except Exception:  # noqa: BLE001 -- not installed, or the package is not in the index
        pass
    candidates += [Path(sys.prefix) / 'share' / PACKAGE / 'config' / name,
                   Path(__file__).resolve().parents[2] / 'config' / name]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f'{name} not found in ' + ', '.join(map(str, candidates)))


def read_yaml(path: Optional[os.PathLike] = None) -> dict:
    """The mapping of a YAML file as it is (Table 1 when ``path`` is None): a train not
    expanded (:func:`.files.read_config` does that)."""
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
