"""``pneumatic-suspension fmu``: export a configuration as an FMI co-simulation FMU."""

from ..configuration import MODEL_NAMES, ConfigError, find_config_file
from .options import make_directory, path_argument


HELP = ('export a configuration as an FMI co-simulation FMU')
DESCRIPTION = ('Write the FMI 2.0 co-simulation FMU of a configuration (one airspring, a '
               'car, a train): inputs each airspring\'s crushing and rate (<name>.crushing_m, '
               '<name>.crushing_rate_m_s; a rate never set is derived from the crushings), '
               'outputs its force (<name>.force_N) and every named output of the model '
               '(pressures, temperatures, masses, flows, openings, the air drawn and vented), '
               'parameters the configuration\'s numeric keys, internal_step_s and '
               'inputs_at_step_end. By default the inputs set before doStep(t, h) are the '
               'motion at t, FMI\'s usual convention; inputs_at_step_end true takes them as '
               'the motion at t + h, the model node\'s lockstep. Its binary is compiled here '
               'with the C compiler ($CC); the FMU runs this package in the Python that loads '
               'it.')


def add_arguments(parser) -> None:
    """The options of ``fmu``."""
    parser.add_argument('--config', type=path_argument, metavar='PATH',
                        help='the configuration (default: Table 1 of the paper, '
                             'config/paper_table1.yaml)')
    parser.add_argument('--out', type=path_argument, required=True, metavar='PATH',
                        help='the FMU to write [path, .fmu]')
    parser.add_argument('--fmi', choices=('2', '3'), default='2',
                        help='FMI version (default 2; 3 is not built yet)')
    parser.add_argument('--model', metavar='NAME',
                        help='a one-airspring configuration\'s model: ' + ', '.join(MODEL_NAMES))


def main(args) -> int:
    if args.fmi == '3':
        raise ConfigError('--fmi 3: FMI 3 is not built yet; --fmi 2 '
                          'co-simulation FMUs run in every FMI 3 importer that takes FMI 2')
    if args.out.suffix != '.fmu':
        raise ConfigError(f'--out {args.out}: expected a path ending in .fmu')
    if args.out.exists():
        raise ConfigError(f'--out {args.out} exists: give a new path (an FMU is never '
                          'overwritten)')
    if args.model and args.model not in MODEL_NAMES:
        raise ConfigError(f'--model {args.model!r}: expected one of ' + ', '.join(MODEL_NAMES))
    make_directory(args.out.parent, '--out')
    from ..fmi.build import build_fmu
    config = args.config or find_config_file()
    path = build_fmu(config, args.out, args.model)
    print(f'wrote {path} ({path.stat().st_size / 1e3:.0f} kB): FMI 2.0 co-simulation of '
          f'{config}; it runs in a Python host (FMPy, libcosimpy) with this package installed')
    return 0
