"""``pneumatic-suspension replay``: run a model offline over the displacement recorded in a
bag."""
import sys

from ..configuration import MODEL_NAMES, ConfigError, build_model, read_config
from .options import (add_config_options, bellow_names_of, checked_png, model_configuration,
                      path_argument, progress_printer, refuse_one_airspring_options)


HELP = ('run a model offline over the displacement recorded in a bag')
DESCRIPTION = ('Read the JointState displacement samples of BAG, advance the model to each '
               "sample's stamp (as the node does in lockstep), faster than real time, and "
               'write the samples and the outputs as a new bag.')


def add_arguments(parser) -> None:
    """The options of ``replay``."""
    parser.add_argument('bag', type=path_argument, metavar='BAG', help='bag directory to read')
    parser.add_argument('--out', type=path_argument, required=True, metavar='DIR',
                        help='bag directory to write')
    parser.add_argument('--topic', metavar='NAME',
                        help='the displacement topic (default: the only JointState one)')
    parser.add_argument('--airspring-name', default='', metavar='NAME',
                        help='which JointState entry (default: the first)')
    add_config_options(parser)
    parser.add_argument('--model', metavar='NAME', help='model: ' + ', '.join(MODEL_NAMES))
    parser.add_argument('--png', type=path_argument, metavar='PATH',
                        help='also a figure of the replayed bag (holes in the samples '
                             'shaded)')
    parser.add_argument('--quiet', action='store_true', help='no progress output')


def main(args) -> int:
    from ..studies.replay import replay
    if args.out.exists():
        raise ValueError(f'--out {args.out} exists: give a new directory')
    raw = read_config(args.config) if args.config else {}
    vehicle = None
    if 'circuit' in raw:            # a car's bag: every airspring by name
        from ..configuration import build_circuit, circuit_section
        refuse_one_airspring_options(args)
        if args.airspring_name:
            raise ConfigError('--airspring-name: for one airspring; a circuit\'s airsprings '
                              'are read by their names')
        vehicle = build_circuit(circuit_section(raw))
        model = vehicle.circuit
    else:
        model = build_model(model_configuration(args)[1])
    if args.png:
        args.png = checked_png(args.png)
    result = replay(args.bag, args.out, model, topic=args.topic,
                    airspring_name=args.airspring_name,
                    progress=progress_printer('replay', args.quiet), vehicle=vehicle,
                    say=lambda line: print(line, file=sys.stderr))
    print(result.summary)
    print(f'{result.samples} samples, {result.simulated_s:.3f} s simulated in '
          f'{result.wall_s:.3f} s ({result.real_time_factor:.0f} x real time)')
    if args.png:
        from ..figures import plot_bag, plot_circuit_bag
        title = f'Replayed: {args.bag.name}, {model.name}'
        written = (plot_circuit_bag(args.out, args.png, title, bellow_names_of(vehicle))
                   if vehicle else plot_bag(args.out, args.png, title))
        print(f'wrote {written}')
    if result.refused:
        print(f'warning: {result.refused} samples refused, without outputs in {args.out} '
              f'(the first: {result.first_refusal})', file=sys.stderr)
    return 0
