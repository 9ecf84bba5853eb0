"""The one place where the physics is compiled.

Functions marked ``@kernel`` are plain Python that numba compiles to machine
code on first call (nopython mode) and caches on disk, so that a real-time
step costs microseconds instead of tens of microseconds of interpreter
overhead. They take and return floats and numpy arrays only; called from
Python they behave like the Python functions they are. Setting the
environment variable ``NUMBA_DISABLE_JIT=1`` runs them uncompiled (for a
debugger or a coverage tool).

``@kernel(inline=True)`` marks a small function that takes arrays and is called
in the hot loops (a chamber's volume, a table's value, booking a flow): numba
inlines it into its callers. A call that is not inlined passes its arrays by
reference count (an atomic increment and decrement each), which cost more than
such a function's arithmetic: measured, a chamber's volume 34 ns a call, 13
inlined. Only small ones: inlining the big dispatchers too made the first
compilation take minutes.

``@kernel(nrt=False)`` compiles a function that allocates nothing (its arrays are
given, written in place) without numba's reference counting at all (numba's
``_nrt`` option: a target option of numba's since its runtime came in 2015, used
by its own tests but not in its documented API; the package's tests step every
model through it): no atomic operation for the arrays it passes on, or the
views it takes. An inlined kernel still counts the references of the arrays it
is passed (two atomic increments and decrements for a chamber's volume, 25 ns
a call, measured) unless its caller is compiled this way. ROS2's step
(``_method_template.py``) and what it calls are: Table 1's right-hand side 350
ns a call with arrays of its own, 62-68 ns this way.

A kernel that sets neither takes the setting of the first compiled function
that calls it, in this process or (numba's cache is keyed by argument types,
not by this flag) in the one that cached it. So a kernel that may be called
from both kinds says which it is (``nrt=False``, or ``inline=True``: then it
is compiled within each caller), or it is only a question of speed which
variant runs; one that allocates must not be called from ``nrt=False`` code.
"""
import atexit
import hashlib
import importlib
import importlib.util
import inspect
import os
from pathlib import Path
import shutil
import sys
import tempfile
import time
from typing import Optional

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic


def kernel(function=None, *, inline: bool = False, nrt: bool = True):
    """Compile ``function`` with numba (nopython, cached on disk); ``inline``: into callers;
    ``nrt=False``: without reference counting (it must allocate nothing)."""
    def compile_(f):
        options = {} if nrt else {'_nrt': False}
        return njit(cache=True, inline='always' if inline else 'never', **options)(f)
    return compile_ if function is None else compile_(function)


# -- functions compiled around kernels, cached too ---------------------------------------
#
# A function that calls kernels it is given (the steppers around a model's
# right-hand side, the batch around a step) cannot be a closure if numba is to
# cache it: numba keys a captured dispatcher by a per-process identity, and a
# closure is compiled again in every process (5 s for a stepper, 9 for a batch,
# measured). So such functions are written as source, into a file of their own
# per kernel, in a cache directory, and numba caches them beside it.

def kernel_name(kernel) -> Optional[str]:
    """``module.name`` of a kernel importable by that name, ``'None'`` for None, else None
    (a kernel made at run time)."""
    if kernel is None:
        return 'None'
    function = getattr(kernel, 'py_func', kernel)          # NUMBA_DISABLE_JIT: the function
    module, name = function.__module__, function.__name__
    try:
        return f'{module}.{name}' if getattr(importlib.import_module(module), name,
                                             None) is kernel else None
    except ImportError:
        return None


def kernel_identity(*kernels) -> Optional[str]:
    """What compiled code around these kernels depends on: their names and the source of
    their modules; None if one is not importable by name (never cached)."""
    names = [kernel_name(k) for k in kernels]
    if None in names:
        return None
    digest = hashlib.sha256(repr(names).encode())
    for path in sorted({inspect.getsourcefile(getattr(k, 'py_func', k)) for k in kernels
                        if k is not None}):
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def cached_module(source: str, identity: Optional[str]):
    """A fresh module of ``source``, whose ``cache=True`` functions numba caches on disk.

    Its file is named by ``identity`` (:func:`kernel_identity`), the source and this
    package's physics (where what a kernel calls may have changed: numba does not
    notice a changed callee), in a per-user cache directory (``$NUMBA_CACHE_DIR``,
    else ``$XDG_CACHE_HOME`` or ``~/.cache``, then ``pneumatic_suspension``). With
    no identity, or no writable cache, it goes to a temporary directory: compiled
    in this process only, removed at exit. The module is registered by its name
    (numba finds a cached function's module by it), so that one such module can
    import another. Each use marks its file used; modules unused for
    :data:`UNUSED_DAYS` are removed (:func:`_prune_unused`), so that the copies for
    older physics do not pile up.
    """
    digest = hashlib.sha256(f'{identity}\n{source}'.encode())
    for path in sorted(Path(__file__).parent.rglob('*.py')):     # physics/ and its rooms
        digest.update(path.read_bytes())
    stem = f'compiled_{digest.hexdigest()[:20]}'
    directory = _cache_directory() if identity is not None else None
    if directory is None:
        directory = Path(tempfile.mkdtemp(prefix='pneumatic_suspension_'))
        atexit.register(shutil.rmtree, directory, ignore_errors=True)
    _prune_unused(directory)
    path = directory / f'{stem}.py'
    if path.exists():
        _mark_used(path)
    else:
        # Written whole, then renamed: a process that imports it never reads half a file.
        partial = directory / f'{stem}.{os.getpid()}.tmp'
        partial.write_text(source)
        os.replace(partial, path)
    name = f'pneumatic_suspension_{stem}'
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


#: Days a cached module may go unused before :func:`cached_module` removes it.
UNUSED_DAYS = 30
_PRUNED = set()                      # the directories pruned in this process


def _mark_used(path: Path) -> None:
    """Set the module's modification time to now: the mark of its last use."""
    try:
        os.utime(path)
    except OSError:                  # another's file, read-only: it stays
        pass


def _prune_unused(directory: Path) -> None:
    """Remove, once per process, the modules of ``directory`` unused for
    :data:`UNUSED_DAYS`, with what Python and numba cached of them beside them
    (``__pycache__/<module>.*``; under ``$NUMBA_CACHE_DIR`` numba keeps its own copies in
    that tree instead). A process still using one recompiles it, as a fresh machine."""
    if directory in _PRUNED:
        return
    _PRUNED.add(directory)
    unused_since = time.time() - UNUSED_DAYS * 86400.0
    for module in directory.glob('compiled_*.py'):
        try:
            if module.stat().st_mtime >= unused_since:
                continue
            for cached in (directory / '__pycache__').glob(f'{module.stem}.*'):
                cached.unlink(missing_ok=True)
            module.unlink(missing_ok=True)
        except OSError:              # gone already, or not ours to remove
            continue


def _cache_directory() -> Optional[Path]:
    """The directory of the cached modules, created if need be; None if it cannot be."""
    try:
        root = os.environ.get('NUMBA_CACHE_DIR') or os.environ.get('XDG_CACHE_HOME') or (
            Path.home() / '.cache')                  # RuntimeError: no home directory
        directory = Path(root) / 'pneumatic_suspension'
        directory.mkdir(parents=True, exist_ok=True)
        probe = directory / f'.probe.{os.getpid()}'
        probe.write_text('')
        probe.unlink()
    except (OSError, RuntimeError):
        return None
    return directory


# -- stores past the caches ---------------------------------------------------------------
#
# A batch's run writes each step's states once into its history (10 MB for 256 airsprings
# over a second), which is read after the run. Stored the usual way, each line of it is
# first read into the cache and then pushes the step's working set out of it; a
# non-temporal store (x86's MOVNTI) goes to memory directly (measured: 9 -> ~4 ns a
# lane-step of Table 1's airspring). numba has no such store: these two emit LLVM's.


@intrinsic
def store_streaming(typingctx, array, index, value):
    """``array[index] = value`` (a float64 array and value, ``index`` a tuple of integers
    from 0, one per dimension: no negative index, no bounds check) by a non-temporal store;
    :func:`streaming_fence` before anything reads it."""
    if not (isinstance(array, types.Array) and array.dtype == types.float64
            and isinstance(index, types.UniTuple) and isinstance(index.dtype, types.Integer)
            and index.count == array.ndim and value == types.float64):
        return None

    def codegen(context, builder, signature, arguments):
        array_type = signature.args[0]
        view = context.make_array(array_type)(context, builder, arguments[0])
        indices = cgutils.unpack_tuple(builder, arguments[1], array_type.ndim)
        pointer = cgutils.get_item_pointer(context, builder, array_type, view, indices)
        # As a 64-bit integer: LLVM emits x86's MOVNTI for it (a double's non-temporal
        # store has no x86 instruction of its own).
        word = ir.IntType(64)
        store = builder.store(builder.bitcast(arguments[2], word),
                              builder.bitcast(pointer, word.as_pointer()))
        store.set_metadata('nontemporal', builder.module.add_metadata(
            [ir.Constant(ir.IntType(32), 1)]))
        return context.get_dummy_value()
    return types.void(array, index, value), codegen


@intrinsic
def streaming_fence(typingctx):
    """A full memory fence: :func:`store_streaming`'s stores are ordered before whatever
    follows (they are not ordered by the usual stores' rules)."""
    def codegen(context, builder, signature, arguments):
        builder.fence('seq_cst')
        return context.get_dummy_value()
    return types.void(), codegen
