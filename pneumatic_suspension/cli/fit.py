"""``pneumatic-suspension fit``: the equivalent mechanical model fitted to a sweep of a
nonlinear one."""
import math
from pathlib import Path
import sys

import yaml

from ..configuration import MODEL_NAMES, ConfigError, read_config
from ..files import write_text_whole
from .options import (add_circuit_sweep_options, add_config_options, add_grid_options,
                      check_sweep_size, checked_png, make_directory, path_argument,
                      progress_printer, settling_of, sweep_grid, warn_unsettled)


HELP = ('the equivalent mechanical model fitted to a sweep of a nonlinear one')
DESCRIPTION = ('Sweep the nonlinear model (a pipe model and its chambers, or the oscillating '
               'air mass) over --frequencies and --amplitudes, then fit the Berg-type '
               'equivalent mechanical model (k1, k2, M, c; scipy least squares on the dynamic'
               ' stiffness and loss angle, from its linearisation of the geometry) and write '
               'it as a configuration (model: equivalent_mechanical) with the fit error: the '
               'linear element a multibody code takes.')


def add_arguments(parser) -> None:
    """The options of ``fit``."""
    add_config_options(parser)
    parser.add_argument('--model', metavar='NAME',
                        help='the nonlinear model to fit to (default: the configuration\'s)')
    add_grid_options(parser, '0.3,1,3,10', cycles=3)
    add_circuit_sweep_options(parser, 'the airspring to fit, one joined to its reservoir by a '
                                    'pipe (the fit starts from its linearisation)')
    parser.add_argument('--out', type=path_argument,
                        default=Path('out/fit/equivalent_mechanical.yaml'), metavar='PATH',
                        help='the fitted configuration to write '
                             '(default out/fit/equivalent_mechanical.yaml)')
    parser.add_argument('--png', type=path_argument, metavar='PATH',
                        help='also a figure of the fit against the sweep (stiffness and loss '
                             'angle over frequency)')
    parser.add_argument('--quiet', action='store_true', help='no progress output')


def main(args) -> int:
    from ..studies.fit import fit_equivalent_mechanical
    from ..studies.sweep import run_sweep
    settling = settling_of(args)
    raw = read_config(args.config)
    points, overrides, _, gains, models = sweep_grid(args, raw)
    if 'circuit' in raw:               # one airspring of the circuit, carried away
        from ..configuration import airspring_configuration, build_circuit, circuit_section
        names = sorted({p.airspring for p in points})
        if len(names) != 1:
            raise ConfigError('--airspring: fit characterises one airspring of the circuit; '
                              'give one of ' + ', '.join(names))
        fitted_raw = airspring_configuration(build_circuit(circuit_section(raw)), names[0])
        fitted_overrides, subject = {}, f'airspring {names[0]} of {args.config}'
    else:
        subject = points[0].model
        if len({p.model for p in points}) != 1 or subject == 'equivalent_mechanical':
            raise ConfigError(f'--model {args.model or subject!r}: expected the nonlinear model '
                              'to fit to, one of ' + ', '.join(
                                  n for n in MODEL_NAMES if n != 'equivalent_mechanical'))
        fitted_raw, fitted_overrides = raw, overrides
    check_sweep_size(points, 1, settling, args.step)
    if args.out.exists() and args.out.is_dir():
        raise ConfigError(f'--out {args.out}: a directory; give the configuration file to write')
    make_directory(args.out.parent, '--out')
    if args.png:
        args.png = checked_png(args.png)
    print(f'fit: the sweep of {subject} ({len(points)} points)', file=sys.stderr)
    sweep = run_sweep(raw, points, settling, args.step, overrides,
                      progress=progress_printer('sweep', args.quiet), gains=gains)
    warn_unsettled(sweep, settling, models, 'the fit takes their last cycles')
    targets = [(r.row['frequency_Hz'], r.row['amplitude_m'], r.row['dynamic_stiffness_N_m'],
                r.row['loss_angle_deg']) for r in sweep]
    if not all(math.isfinite(t[2]) and math.isfinite(t[3]) for t in targets):
        raise ConfigError('the sweep has points without a first harmonic: give amplitudes > 0')
    # The equivalent model's points cycle as long as the sweep's did at their frequency.
    cycles = {}
    for result in sweep:
        frequency = result.row['frequency_Hz']
        cycles[frequency] = max(cycles.get(frequency, 0), result.row['cycles'])
    print('fit: least squares of the equivalent mechanical model', file=sys.stderr)
    fit = fit_equivalent_mechanical(fitted_raw, targets, cycles, args.step, fitted_overrides)
    _write_fitted_configuration(args.out, fitted_raw, fitted_overrides, fit, subject, args)
    if args.png:
        from ..figures import plot_fit
        title = f'Equivalent mechanical fitted to {subject}'
        print(f'wrote {plot_fit(fit.points, args.png, title)}')
    print(f'{"f [Hz]":>8s} {"A [mm]":>7s} {"k target":>10s} {"k fit":>10s} '
          f'{"loss target":>11s} {"loss fit":>9s}   (kN/m, deg)')
    for f, a, k, fk, loss, fl in fit.points:
        print(f'{f:8.3g} {a * 1e3:7.3g} {k / 1e3:10.1f} {fk / 1e3:10.1f} {loss:11.2f} '
              f'{fl:9.2f}')
    print(f'fit error: stiffness {100 * fit.stiffness_rms_error:.2f} % rms, loss angle '
          f'{fit.loss_angle_rms_error_deg:.2f} deg rms ({fit.evaluations} evaluations)')
    print(f'wrote {args.out}')
    return 0


def _write_fitted_configuration(path: Path, raw: dict, overrides: dict, fit, model: str,
                                args) -> None:
    """The configuration with the fitted equivalent mechanical model, its fit error on top."""
    import copy
    fitted = copy.deepcopy(raw)
    for key, value in overrides.items():          # --set and --pipe-length, kept
        section, _, name = key.rpartition('.')
        (fitted.setdefault(section, {}) if section else fitted)[name] = value
    fitted['model'] = 'equivalent_mechanical'
    section = fitted.setdefault('equivalent_mechanical', {})
    for key, value in fit.parameters.items():
        section[key.split('.', 1)[1]] = float(f'{value:.6g}')
    header = (f'# The equivalent mechanical model fitted (pneumatic-suspension fit) to a sweep of\n'
              f'# {model}: frequencies {args.frequencies} Hz, amplitudes {args.amplitudes} m,\n'
              f'# {args.cycles} to {args.max_cycles} cycles each. Fit error: stiffness '
              f'{100 * fit.stiffness_rms_error:.2f} % rms, loss angle '
              f'{fit.loss_angle_rms_error_deg:.2f} deg rms.\n')
    if args.gain:
        header += f'# The other airsprings driven: {", ".join(args.gain)} (the rest held).\n'
    write_text_whole(path, header + yaml.safe_dump(fitted, sort_keys=False))
