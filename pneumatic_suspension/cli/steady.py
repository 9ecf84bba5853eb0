"""``pneumatic-suspension steady``: steady flow of one pipe against the pressure ratio (the
paper's Fig. 6)."""
import math
from pathlib import Path

from ..configuration import build_model, validate
from ..files import strict_json, write_text_whole
from ..studies.steady import pressure_ratios, steady_characteristic
from .options import (add_config_options, configuration_of, make_directory, number_type,
                      path_argument)


HELP = ("steady flow of one pipe against the pressure ratio (the paper's Fig. 6)")
DESCRIPTION = ('Mass flow of the incompressible (Eq. 7) and exact Fanno (Eqs. 10-16) models '
               'and the Fanno exit Mach number against p2/p0, the upstream reservoir at the '
               "configuration's initial pressure and temperature.")


def add_arguments(parser) -> None:
    """The options of ``steady``."""
    add_config_options(parser, several_pipe_lengths=True)
    parser.add_argument('--points', type=number_type(2, 100_000, integer=True), default=101,
                        metavar='N',
                        help='number of pressure ratios in (0, 1] (default 101)')
    parser.add_argument('--json', type=path_argument, metavar='PATH',
                        help='write the curves as JSON')
    parser.add_argument('--out-dir', type=path_argument, default=Path('out/steady'), metavar='DIR',
                        help='directory for steady.png (default out/steady)')
    parser.add_argument('--no-plots', action='store_true', help='skip the PNG figure')


def main(args) -> int:
    raw, overrides, base = configuration_of(args)       # each --pipe-length is a curve
    lengths = args.pipe_length or [base['pipe.length_m']]
    pipes = []
    for length in lengths:
        model = build_model(validate(raw, {**overrides, 'pipe.length_m': length,
                                           'model': 'fanno_algebraic'}))
        pipe = model.connectors[0].pipe
        pipes.append(steady_characteristic(pipe, model.gas, model.initial_pressure_Pa,
                                           model.initial_temperature_K,
                                           pressure_ratios(args.points)))
    for pipe in pipes:
        choked = [p for p in pipe['points'] if p['choked']]
        print(f'L_p = {pipe["pipe_length_m"]:g} m: lambda L/d = {pipe["friction_parameter"]:.4f}, '
              f'critical p2/p0 = {pipe["critical_pressure_ratio"]:.6f}, choked flow = '
              f'{choked[0]["mass_flow_fanno_kg_s"] if choked else math.nan:.5f} kg/s')
    written = []
    if args.json:
        make_directory(args.json.parent, '--json')
        write_text_whole(args.json, strict_json({'pipes': pipes}))
        written.append(args.json)
    if not args.no_plots:
        from ..figures import plot_steady
        make_directory(args.out_dir, '--out-dir')
        written.append(plot_steady(pipes, args.out_dir / 'steady.png', 'Steady pipe flow from '
                                   f'p0 = {base["initial_pressure_Pa"] / 1e5:g} bar'))
    if written:
        print('wrote ' + ', '.join(map(str, written)))
    return 0
