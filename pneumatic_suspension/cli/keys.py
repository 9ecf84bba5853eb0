"""``pneumatic-suspension keys``: list every configuration key with its unit and range."""

from ..configuration import SCHEMA


HELP = ('list every configuration key with its unit and range')
DESCRIPTION = None


def add_arguments(parser) -> None:
    """The options of ``keys``."""
    pass


def _print_keys(keys, prefix: str = '') -> None:
    for key in keys:
        default = 'required' if key.required else (
            'derived or optional' if key.default is None else f'default {key.default!r}')
        accepted = key.accepted() if key.choices or key.minimum is not None or \
            key.maximum is not None else 'as its description says'
        print(f'{prefix}{key.path:46s} {accepted:32s} {default}\n    {key.description}')


def main(args) -> int:
    from ..configuration import CHAMBER_KEYS, CONNECTOR_KEYS
    print('A one-airspring configuration (config/paper_table1.yaml):\n')
    _print_keys(SCHEMA)
    print('\nA circuit configuration (config/car.yaml): circuit: chambers, connectors, '
          'airsprings.\nEach chamber and connector has a kind and the keys of its kind:')
    for section, kinds in (('chambers', CHAMBER_KEYS), ('connectors', CONNECTOR_KEYS)):
        for kind, keys in kinds.items():
            print(f'\n{section}.<name>: kind {kind}')
            _print_keys(keys, '  ')
    print('\nairsprings.<JointState name>: <its bellow>, in the order of the input pairs')
    from ..vehicle.configuration import SEGMENT_KEYS, VEHICLE_KEYS
    print('\nA vehicle configuration (config/vehicle.yaml): vehicle:')
    _print_keys(VEHICLE_KEYS, '  ')
    print('\nA track file (config/track_example.yaml): track:\n  layout: a list of segments '
          'from the start, each:')
    for key, description in SEGMENT_KEYS.items():
        print(f'    {key}: {description}')
    print('  irregularities: none, a spectrum (erri_low, erri_high, fra_1 ... fra_6; seeded), '
          'or {csv: PATH} of a measured track (distance_m,left_m,right_m, a header line)')
    return 0
