"""``pneumatic-suspension reindex``: make a bag readable again after its recorder was killed."""
import sys

from .options import path_argument


HELP = ('make a bag readable again after its recorder was killed')
DESCRIPTION = ('Recover a bag directory whose recorder was killed (kill -9, a crash) or '
               'stopped by a full disk: every message up to the last chunk written out (at '
               'most half a second is lost) is kept, the damaged MCAP files are rewritten '
               'complete, and metadata.yaml is written anew, as `ros2 bag reindex` does. '
               'Complete files are left as they are.')


def add_arguments(parser) -> None:
    """The options of ``reindex``."""
    parser.add_argument('bag', type=path_argument, metavar='BAG_DIR', help='the bag directory')


def main(args) -> int:
    from ..recording.reindex import reindex
    repairs = reindex(args.bag)
    for repair in repairs:
        print(repair.describe())
    print(f'wrote {args.bag / "metadata.yaml"}')
    if not any(repair.messages for repair in repairs):
        print(f'pneumatic-suspension reindex: {args.bag} holds no message: nothing was '
              'published to it, or its recorder was stopped before its first chunk reached '
              'the disk (half a second after its first message)', file=sys.stderr)
        return 1
    return 0
