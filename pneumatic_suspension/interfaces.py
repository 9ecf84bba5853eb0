"""The interface contract (``msg_defs/interfaces.yaml``) as Python objects.

The nodes create their endpoints from it, the tests check code against it,
and ``python -m pneumatic_suspension.interfaces --markdown`` prints the
table of docs/ros.md. Nothing here imports ROS: message types stay strings
(``sensor_msgs/msg/JointState``) until a node resolves them.
"""
import argparse
from dataclasses import dataclass
import importlib
from pathlib import Path
import sys
from typing import Optional

import yaml

from . import PACKAGE

CONTRACT_FILE = 'interfaces.yaml'


@dataclass(frozen=True)
class Field:
    """One field of a message and what it carries."""

    field: str
    quantity: str
    unit: str


@dataclass(frozen=True)
class QosProfile:
    """History, depth, reliability and durability of an endpoint."""

    history: str
    depth: int
    reliability: str
    durability: str


@dataclass(frozen=True)
class Topic:
    """A topic of the suite: relative name, standard type, fields, QoS."""

    name: str
    type: str
    qos: QosProfile
    description: str
    fields: tuple
    #: The nodes that publish it and that subscribe to it (a tuple of executables).
    publishers: tuple = ()
    subscribers: tuple = ()
    #: The name of its QoS profile in the contract (``signal``, ``status``).
    profile: str = 'signal'
    #: Published only with this kind of configuration (``airspring``, ``circuit``); None: any.
    configuration: Optional[str] = None

    def message_class(self):
        """The generated Python class of the type (imports the message package)."""
        return import_type(self.type)


@dataclass(frozen=True)
class Service:
    """A service of the suite."""

    name: str
    type: str
    server: str
    description: str

    def service_class(self):
        return import_type(self.type)


@dataclass(frozen=True)
class Contract:
    """Every topic and service, by name."""

    topics: dict
    services: dict

    def signal_topics(self) -> list:
        """Names of the topics that carry the simulation's signals (not the nodes' status)."""
        return [t.name for t in self.topics.values() if t.profile != 'status']

    def topics_of(self, node: str, role: str, configuration: Optional[str] = None) -> list:
        """The topics of a node (``'pneumatic_model_node'``) in a role (``'publisher'`` or
        ``'subscriber'``), all of them or those it has with one kind of ``configuration``
        (``'circuit'``)."""
        return [t for t in self.topics.values() if node in getattr(t, role + 's') and (
            configuration is None or t.configuration in (None, configuration))]


def stamp_nanoseconds(stamp) -> int:
    """A ``builtin_interfaces/Time`` (a message's or a decoded bag record's) in ns since 1970."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class SelectionError(LookupError):
    """A JointState carries no usable entry for the airspring asked for."""


def joint_state_problem(message) -> Optional[str]:
    """What makes a ``sensor_msgs/JointState`` unreadable as the contract's displacement
    (a name repeated, positions or velocities not one per name), or None. No velocity at
    all is read as rates of 0."""
    names = list(message.name)
    if len(set(names)) != len(names):
        repeated = sorted({name for name in names if names.count(name) > 1})
        return f'a JointState naming {", ".join(map(repr, repeated))} more than once'
    positions, velocities = len(message.position), len(message.velocity)
    if positions != len(names):
        return (f'a JointState of {len(names)} names and {positions} positions: one position '
                'per name')
    if velocities not in (0, len(names)):
        return (f'a JointState of {len(names)} names and {velocities} velocities: one per name, '
                'or none (rates 0)')
    return None


def joint_state_sample(message, airspring_name: str = '') -> tuple:
    """``(z, z_dot)`` [m, m/s] of one airspring in a ``sensor_msgs/JointState``.

    The entry named ``airspring_name`` (the first if empty), its position and
    its velocity (0 if the message has none): the contract's carrier of the
    bellow motion, read the same way by the model node, ``replay`` and the
    replayed excitation. Works on rclpy messages and on decoded bag records.
    Raises :class:`SelectionError` saying what is missing or malformed
    (:func:`joint_state_problem`).
    """
    problem = joint_state_problem(message)
    if problem is not None:
        raise SelectionError(problem)
    names = list(message.name)
    if airspring_name:
        if airspring_name not in names:
            raise SelectionError(f'no JointState entry {airspring_name!r} (the message names '
                                 f'{names}): check the airspring name')
        index = names.index(airspring_name)
    else:
        index = 0
    if not names:
        raise SelectionError('a JointState with no entry')
    velocity = message.velocity[index] if message.velocity else 0.0
    return float(message.position[index]), float(velocity)


def entries_named(message, names, why: str = '') -> list:
    """The indices of ``names`` among a JointState's entries (a message's or a decoded
    record's); SelectionError naming those missing, and ``why`` they are needed."""
    entries = list(message.name)
    missing = [name for name in names if name not in entries]
    if missing:
        raise SelectionError(f'no JointState entry for airsprings {missing} (the message '
                             f'names {entries})' + (f': {why}' if why else ''))
    return [entries.index(name) for name in names]


def import_type(name: str):
    """``sensor_msgs/msg/JointState`` -> the class ``sensor_msgs.msg.JointState``."""
    package, kind, type_name = name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), type_name)


def find_contract_file() -> Path:
    """``msg_defs/interfaces.yaml`` in the source tree or the package's share directory."""
    candidates = [Path(__file__).resolve().parent.parent / 'msg_defs' / CONTRACT_FILE,
                  Path(sys.prefix) / 'share' / PACKAGE / 'msg_defs' / CONTRACT_FILE]
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory(PACKAGE))
        candidates.insert(0, share / 'msg_defs' / CONTRACT_FILE)
    except Exception:  # noqa: BLE001 -- not in a ROS workspace
        pass
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f'{CONTRACT_FILE} not found in ' + ', '.join(map(str, candidates)))


def _names(nodes) -> tuple:
    """A contract entry's ``publisher`` or ``subscriber``: one node, a list, or none."""
    if nodes is None:
        return ()
    return (nodes,) if isinstance(nodes, str) else tuple(nodes)


def load_contract(path: Optional[Path] = None) -> Contract:
    """Read and check the contract: every topic's QoS names a profile, every field has a unit."""
    with open(path or find_contract_file(), encoding='utf-8') as stream:
        raw = yaml.safe_load(stream)
    profiles = {name: QosProfile(**values) for name, values in raw['qos_profiles'].items()}
    topics = {}
    for entry in raw['topics']:
        fields = tuple(Field(**f) for f in entry['fields'])
        topics[entry['name']] = Topic(
            name=entry['name'], type=entry['type'], qos=profiles[entry['qos']],
            description=' '.join(entry['description'].split()), fields=fields,
            publishers=_names(entry.get('publisher')),
            subscribers=_names(entry.get('subscriber')),
            profile=entry['qos'], configuration=entry.get('configuration'))
    services = {entry['name']: Service(entry['name'], entry['type'], entry['server'],
                                       ' '.join(entry['description'].split()))
                for entry in raw.get('services', [])}
    return Contract(topics, services)


def markdown_table(contract: Contract) -> str:
    """The contract as the table of docs/ros.md."""
    lines = ['| topic / service | type | field | quantity | unit | QoS |',
             '|---|---|---|---|---|---|']
    for topic in contract.topics.values():
        qos = f'{topic.qos.reliability}, {topic.qos.durability}, depth {topic.qos.depth}'
        for i, field in enumerate(topic.fields):
            head = (f'`{topic.name}`', f'`{topic.type}`') if i == 0 else ('', '')
            lines.append(f'| {head[0]} | {head[1]} | `{field.field}` | {field.quantity} | '
                         f'{field.unit} | {qos if i == 0 else ""} |')
    for service in contract.services.values():
        lines.append(f'| `{service.name}` (service) | `{service.type}` | | '
                     f'{service.description} | | |')
    return '\n'.join(lines)


TABLE_BEGIN = '<!-- contract table: begin -->\n'
TABLE_END = '\n<!-- contract table: end -->'


def with_table(readme: str, contract: Contract) -> str:
    """A page's text (docs/ros.md) with the contract table between its markers replaced."""
    start = readme.index(TABLE_BEGIN) + len(TABLE_BEGIN)
    return readme[:start] + markdown_table(contract) + readme[readme.index(TABLE_END):]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description='Print the interface contract.')
    parser.add_argument('--markdown', action='store_true', help='as the table of docs/ros.md')
    parser.add_argument('--update-readme', type=Path, metavar='PAGE',
                        help='replace the table between the contract markers of this page '
                             '(docs/ros.md)')
    args = parser.parse_args(argv)
    contract = load_contract()
    if args.update_readme:
        args.update_readme.write_text(with_table(args.update_readme.read_text(), contract))
    elif args.markdown:
        print(markdown_table(contract))
    else:
        for topic in contract.topics.values():
            print(f'{topic.name}: {topic.type} -- {topic.description}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
