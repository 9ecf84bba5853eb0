"""Message definitions as rosbag2 stores them in MCAP schemas.

The schema of a type is its ``.msg`` text followed by the text of every type
it depends on, each once, after a line of 80 ``=`` and ``MSG: pkg/Type``
(the layout of rosbag2_storage_mcap's message definition cache, which
Foxglove and the ``mcap_ros2`` decoder read). The ``.msg`` files are found
in the message packages' ``share/`` directories: through the ament index in
a ROS 2 installation, under the Python environment's ``share/`` for the PyPI
wheels.
"""
from functools import lru_cache
import json
from pathlib import Path
import re
import sys

from .errors import DefinitionNotFoundError

SEPARATOR = '=' * 80
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
               'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_ARRAY_OR_BOUND = re.compile(r'(<=\d+)?(\[[^\]]*\])?$')


def share_directory(package: str) -> Path:
    """The ``share/<package>`` directory of a message package."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(package))
    except Exception:  # noqa: BLE001 -- no ament index: the wheels' layout
        candidate = Path(sys.prefix) / 'share' / package
        if candidate.is_dir():
            return candidate
        raise DefinitionNotFoundError(
            f'no share directory for {package!r} (looked in the ament index and {candidate}); '
            'install the message package') from None


def _split(type_name: str):
    """``sensor_msgs/msg/JointState`` or ``sensor_msgs/JointState`` -> (package, name)."""
    parts = type_name.split('/')
    if len(parts) == 3:
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise DefinitionNotFoundError(f'{type_name!r} is not a pkg/msg/Type name')


@lru_cache(maxsize=None)
def msg_text(type_name: str) -> str:
    """The ``.msg`` file of one type, as written."""
    package, name = _split(type_name)
    path = share_directory(package) / 'msg' / f'{name}.msg'
    if not path.is_file():
        raise DefinitionNotFoundError(f'{path} not found for {type_name}')
    return path.read_text(encoding='utf-8')


def dependencies(text: str, package: str) -> list:
    """The non-primitive field types of a ``.msg`` text, as ``pkg/Type``, sorted."""
    found = set()
    for line in text.splitlines():
        tokens = line.split('#', 1)[0].split()
        if len(tokens) < 2:
            continue
        field_type = _ARRAY_OR_BOUND.sub('', tokens[0])
        if field_type in _PRIMITIVES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(found)


@lru_cache(maxsize=None)
def full_definition(type_name: str) -> str:
    """The schema text of ``type_name``: its ``.msg`` and, once each, those it depends on.

    Falls back to :func:`definition_from_class` for a type whose ``.msg`` file
    is not installed.
    """
    seen = set()

    def text_of(current: str) -> str:
        try:
            return msg_text(current)
        except DefinitionNotFoundError:
            return definition_from_class(current)

    def append(current: str) -> str:
        package, _ = _split(current)
        text = text_of(current)
        result = text
        for dependency in dependencies(text, package):
            if dependency not in seen:
                seen.add(dependency)
                result += f'\n{SEPARATOR}\nMSG: {dependency}\n' + append(dependency)
        return result

    return append(type_name)


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The ``RIHS01_...`` type description hash (the ``.json`` beside the ``.msg``), or ''."""
    package, name = _split(type_name)
    path = share_directory(package) / 'msg' / f'{name}.json'
    try:
        hashes = json.loads(path.read_text(encoding='utf-8'))['type_hashes']
    except (OSError, KeyError, ValueError):
        return ''
    full = f'{package}/msg/{name}'
    return next((h['hash_string'] for h in hashes if h['type_name'] == full), '')


# IDL type names of generated classes (get_fields_and_field_types) -> .msg names.
_IDL_TO_MSG = {'double': 'float64', 'float': 'float32', 'boolean': 'bool', 'octet': 'byte',
               'int8': 'int8', 'uint8': 'uint8', 'int16': 'int16', 'uint16': 'uint16',
               'int32': 'int32', 'uint32': 'uint32', 'int64': 'int64', 'uint64': 'uint64',
               'string': 'string', 'wstring': 'wstring', 'char': 'char'}
_SEQUENCE = re.compile(r'^sequence<([^,>]+)(?:,\s*(\d+))?>$')
_FIXED_ARRAY = re.compile(r'^(.+)\[(\d+)\]$')


def _msg_field_type(idl: str) -> str:
    """One generated-class field type (``sequence<double>``) as in a ``.msg`` (``float64[]``)."""
    sequence = _SEQUENCE.match(idl)
    if sequence:
        bound = f'<={sequence.group(2)}' if sequence.group(2) else ''
        return f'{_msg_field_type(sequence.group(1))}[{bound}]'
    fixed = _FIXED_ARRAY.match(idl)
    if fixed:
        return f'{_msg_field_type(fixed.group(1))}[{fixed.group(2)}]'
    if idl.startswith('string<'):
        return 'string<=' + idl[len('string<'):-1]
    return _IDL_TO_MSG.get(idl, idl)


def definition_from_class(type_name: str) -> str:
    """A ``.msg`` text rebuilt from the generated Python class (no comments, no constants).

    The fallback when a type's ``.msg`` file is not installed: the fields and
    their types are what decoders need.
    """
    import importlib
    package, name = _split(type_name)
    try:
        message_class = getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError) as error:
        raise DefinitionNotFoundError(f'neither a .msg file nor a Python class for '
                                      f'{type_name}: {error}') from None
    lines = [f'{_msg_field_type(field_type)} {field}'
             for field, field_type in message_class.get_fields_and_field_types().items()]
    return '\n'.join(lines) + '\n'
