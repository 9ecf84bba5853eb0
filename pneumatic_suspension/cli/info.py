"""``pneumatic-suspension info``: what a bag holds: files, size, duration, topics and counts."""

from .options import path_argument


HELP = ('what a bag holds: files, size, duration, topics and counts')
DESCRIPTION = ('Print what a bag directory (or .mcap file) holds, as `ros2 bag info` does '
               '(rosbag2 has no PyPI wheel): its files and size, its first and last message, '
               "and each topic with its type and message count, from the files' summaries. A "
               'bag whose recorder was killed has none: `reindex` mends it.')


def add_arguments(parser) -> None:
    """The options of ``info``."""
    parser.add_argument('bag', type=path_argument, metavar='BAG', help='the bag directory or .mcap')


def main(args) -> int:
    from ..recording.info import bag_info
    print(bag_info(args.bag).describe())
    return 0
