"""Files written whole or not at all, and read only if they are files.

A file is written under a temporary name beside its own and renamed to it when
complete (``os.replace``, atomic on one file system), so that a command stopped
midway (Ctrl-C, SIGKILL, a full disk) never leaves a truncated file under the
name a reader opens: the previous one stays, or none. A file to read is opened
without blocking and refused if it is not a regular file (a FIFO would block the
reader for ever, a device never end).
"""
from contextlib import contextmanager
import json
import math
import os
from pathlib import Path
import stat
import tempfile


class NotARegularFile(OSError):
    """A path to read that is a folder, a FIFO, a device: not a file of data."""


def open_regular(path, what: str = 'a file'):
    """``path`` opened to read bytes, if it is a regular file: a :class:`NotARegularFile`
    naming ``what`` otherwise, at once (opened without blocking, then checked, so that a
    FIFO with no writer does not hang the open).

    >>> try:
    ...     open_regular('/dev/null', 'a bag')
    ... except NotARegularFile as error:
    ...     print(error)
    /dev/null: not a regular file (a character device); expected a bag
    """
    descriptor = os.open(path, os.O_RDONLY | getattr(os, 'O_NONBLOCK', 0))
    try:
        mode = os.fstat(descriptor).st_mode
        if not stat.S_ISREG(mode):
            raise NotARegularFile(f'{path}: not a regular file ({_kind(mode)}); expected {what}')
        os.set_blocking(descriptor, True)
        return os.fdopen(descriptor, 'rb')
    except BaseException:
        os.close(descriptor)
        raise


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, 'a folder'), (stat.S_ISFIFO, 'a FIFO'),
                       (stat.S_ISCHR, 'a character device'), (stat.S_ISBLK, 'a block device'),
                       (stat.S_ISSOCK, 'a socket')):
        if test(mode):
            return name
    return 'not a file'


@contextmanager
def written_whole(path, mode: str = 'w', **options):
    """A stream to write ``path`` with (``open``'s ``mode`` and ``options``), renamed to it
    when the block ends without an exception; removed otherwise.

    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / 'a.txt'
    >>> with written_whole(path) as stream:
    ...     _ = stream.write('whole')
    >>> path.read_text()
    'whole'
    """
    path = Path(path)
    if 'b' not in mode:
        options.setdefault('encoding', 'utf-8')
    with partial_name(path) as partial:
        with open(partial, mode, **options) as stream:
            yield stream


@contextmanager
def partial_name(path):
    """A temporary name beside ``path`` (its suffix kept, for writers that choose a format by
    it) to write ``path`` under: renamed to ``path`` when the block ends without an
    exception, removed otherwise."""
    path = Path(path)
    descriptor, partial = tempfile.mkstemp(dir=path.parent, prefix=f'.{path.stem}.',
                                           suffix=f'.partial{path.suffix}')
    os.close(descriptor)
    try:
        yield Path(partial)
        os.chmod(partial, 0o666 & ~_UMASK)
        os.replace(partial, path)
    except BaseException:
        Path(partial).unlink(missing_ok=True)
        raise


def check_writable(path, what: str) -> Path:
    """``path`` as a file to be written later, checked now (its folder made): a ValueError
    naming ``what`` if it is a folder or its folder takes no file, so that a run does not
    end in a file it cannot write."""
    path = Path(path)
    if not str(path) or path.is_dir():
        raise ValueError(f'{what} {str(path)!r}: expected a file\'s path, not a folder')
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f'.{path.stem}.'):
            pass
    except OSError as error:
        raise ValueError(f'{what} {path}: cannot write in {path.parent} '
                         f'({error.strerror or error})') from None
    return path


def write_text_whole(path, text: str) -> Path:
    """``path`` with ``text`` (UTF-8), whole or not at all."""
    with written_whole(path) as stream:
        stream.write(text)
    return Path(path)


def strict_json(value) -> str:
    """``value`` as strict JSON (RFC 8259: no NaN, no Infinity), indented: a number that is
    not finite is ``null``; a reader is told why beside it where the writer knows.

    >>> strict_json({'a': float('nan'), 'b': [1.0, float('inf')]}).split()
    ['{', '"a":', 'null,', '"b":', '[', '1.0,', 'null', ']', '}']
    """
    return json.dumps(_finite_or_null(value), indent=2, allow_nan=False) + '\n'


def _finite_or_null(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _finite_or_null(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_null(item) for item in value]
    if hasattr(value, 'dtype') and hasattr(value, 'tolist'):    # numpy scalars and arrays
        return _finite_or_null(value.tolist())
    return value


def save_figure_whole(figure, path, **options) -> Path:
    """``figure.savefig(path, ...)``, whole or not at all (its format from ``path``'s
    suffix)."""
    path = Path(path)
    with partial_name(path) as partial:
        figure.savefig(partial, format=path.suffix.lstrip('.') or None, **options)
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: The process's umask, read once (mkstemp makes its files 0600; a finished file has the
#: permissions ``open`` would have given it).
_UMASK = _umask()
