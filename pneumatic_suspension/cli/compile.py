"""``pneumatic-suspension compile``: compile the models' kernels into numba's cache (make
does)."""
import sys

from ..configuration import ConfigError, build_model, read_config, validate
from .options import path_argument


HELP = ("compile the models' kernels into numba's cache (make does)")
DESCRIPTION = ('Compile every kernel a node or command steps for these configurations '
               '(default: the shipped ones: Table 1 with each model, the car, the train, and '
               "the ride's compiled loop of the shipped vehicle with each model ride runs) "
               "into numba's on-disk cache, so that their first run starts at once. A cold "
               'cache takes some 20 s a model; nodes and commands compile what they need '
               'themselves, before their first sample, and say so.')


def add_arguments(parser) -> None:
    """The options of ``compile``."""
    parser.add_argument('--config', type=path_argument, action='append', metavar='FILE',
                        help='a configuration file, one airspring or a circuit '
                             '(repeatable; default: the shipped ones)')


def main(args) -> int:
    from ..compilation import compile_models, compile_rides, shipped_models
    models = [(str(path), _model_of_file(path)) for path in args.config] if args.config \
        else shipped_models()
    print('compiling into numba\'s cache (seconds each; a warm cache takes a fraction of one):',
          file=sys.stderr)

    def say(line):
        print(line, file=sys.stderr)
    seconds = compile_models(models, say=say)
    if not args.config:
        seconds += compile_rides(say=say)
    print(f'compiled in {seconds:.1f} s')
    return 0


def _model_of_file(path):
    """The model of a configuration file, one airspring or a circuit, read once; a mistake
    names the file (several may be given)."""
    from ..configuration import build_circuit, circuit_section
    try:
        raw = read_config(path)
        return (build_circuit(circuit_section(raw)).circuit if 'circuit' in raw
                else build_model(validate(raw)))
    except ConfigError as error:
        message = str(error)
        raise ConfigError(message if message.startswith(str(path)) else f'{path}: {message}') \
            from None
