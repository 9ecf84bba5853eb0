"""FMI 2 as a master meets it: each call of the FMU's binary (``fmi2_binary.c``) lands in
:func:`dispatch`, which checks it against FMI 2's call sequence and value references,
does it on :class:`.model.FmuModel`, and returns its status.

The rules kept, with the FMI 2.0 standard's words in mind (section 2.1.3 and the
co-simulation state machine of 4.2.4):

* **A refused call is ``fmi2Error`` with a sentence, and changes nothing**: the
  instance is as it was before the call, and goes on (FMI 2 lets a master carry
  on after an error only through ``fmi2SetFMUstate`` or ``fmi2Reset``; this FMU
  takes the next call too). Never ``fmi2Fatal``, never an exception into the
  binary: a master never dies of this FMU.
* **The call sequence**: ``setupExperiment`` and ``enterInitializationMode``
  once instantiated, ``exitInitializationMode`` from initialisation mode,
  ``doStep`` between ``exitInitializationMode`` and ``terminate``, values read
  from initialisation mode on; anything else out of turn is refused, named.
* **Value references**: one the model description does not list, or of another
  type than the call's (``fmi2GetBoolean`` of a Real), is refused, named; an
  array is read or written whole or not at all.
* **Parameters are fixed** (FMI's ``variability="fixed"``): set before
  ``exitInitializationMode``, refused after it; inputs any time before
  ``terminate``; outputs never. A value outside the model description's
  ``min``/``max``, or not finite, is refused where it is set.
* **A bounded step**: a ``doStep`` may take at most :data:`MAX_INTERNAL_STEPS`
  internal steps (100 s at the default 1 ms, a second or so of computing for a
  car); a longer one is refused, so that no call runs without end.
* **Errors are always logged** (with category ``logStatusError``), whatever
  ``loggingOn`` says: a master's only clue to a refusal. ``loggingOn`` adds
  the debug messages (category ``logAll``).
"""
import ctypes
import itertools
import json
import math
from pathlib import Path
import traceback
from urllib.parse import unquote, urlparse

from .. import __version__
from ..configuration import ConfigError, read_config
from .model import FmuModel

#: FMI 2's statuses (fmi2Status).
OK, WARNING, DISCARD, ERROR, FATAL = range(5)
#: The most internal steps one doStep may take.
MAX_INTERNAL_STEPS = 100_000
CONFIGURATION_FILE = 'configuration.yaml'
OPTIONS_FILE = 'fmu.json'
#: The head of a serialised FMU state, before the GUID of its FMU.
STATE_HEADER = b'pneumatic_suspension FMU state\n'

_LOGGER = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p,
                           ctypes.c_char_p)
_TYPES = {'real': ctypes.c_double, 'integer': ctypes.c_int, 'boolean': ctypes.c_int}


class Refused(Exception):
    """A call refused, with the sentence the master is told."""


class Instance:
    """One FMU instance: its call sequence's state, its variables by value reference, its
    saved states, and its logger (the binary's ``pneumatic_log``)."""

    def __init__(self, name: str, resources: Path, component: int, log_address: int,
                 logging_on: bool):
        self.name, self.resources = name, resources
        self._component, self._log = component, _LOGGER(log_address)
        self.logging_on = logging_on
        options = json.loads((resources / OPTIONS_FILE).read_text(encoding='utf-8'))
        self.guid, self._model_option = options['guid'], options.get('model')
        self._raw = read_config(resources / CONFIGURATION_FILE)
        self._new_model()
        names = [v.name for v in self.variables]
        if names != options['variables']:
            raise Refused(f'fmi2Instantiate: this pneumatic_suspension ({__version__}) makes '
                          'other variables of this configuration than the one that built the '
                          'FMU: its value references would be wrong; build the FMU again here')
        self._states, self._state_ids = {}, itertools.count(1)

    def _new_model(self) -> None:
        """The model as instantiated (``fmi2Instantiate``, ``fmi2Reset``)."""
        self.fmu = FmuModel(self._raw, self._model_option)
        self.variables = self.fmu.variables()
        self.phase = 'instantiated'
        self.start_time = 0.0
        self._warned_rates = False

    # -- logging ---------------------------------------------------------------------------
    def log(self, status: int, message: str) -> None:
        """To the master's logger: errors and warnings always, the rest with loggingOn."""
        if status == OK and not self.logging_on:
            return
        category = {OK: 'logAll', WARNING: 'logStatusWarning',
                    DISCARD: 'logStatusDiscard'}.get(status, 'logStatusError')
        self._log(self._component, status, category.encode(),
                  message.encode('utf-8', 'replace'))

    def call(self, function: str, arguments: tuple) -> int:
        """One FMI function with its arguments (:func:`dispatch`'s), its status."""
        if function.startswith('fmi2'):
            raise Refused(f'{function} is not provided by this FMU (its model description '
                          'says so)')
        method = getattr(self, function, None)
        if method is None or function.startswith('_'):
            raise Refused(f'{function}: not an FMI function')
        return method(*arguments)

    # -- the call sequence -----------------------------------------------------------------
    def _expect(self, function: str, *phases: str) -> None:
        if self.phase not in phases:
            raise Refused(f'fmi2{function} in {_PHASE_WORDS[self.phase]}: allowed in '
                          f'{" or ".join(_PHASE_WORDS[p] for p in phases)} only')

    def set_debug_logging(self, logging_on, n_categories, categories, *_):
        self.logging_on = bool(logging_on)
        return OK

    def setup_experiment(self, _a, _b, _c, start_time, _y):
        self._expect('SetupExperiment', 'instantiated')
        if not math.isfinite(start_time):
            raise Refused(f'fmi2SetupExperiment: start time {start_time!r}: expected a '
                          'finite time [s]')
        self.start_time = start_time
        return OK

    def enter_initialization_mode(self, *_):
        self._expect('EnterInitializationMode', 'instantiated')
        self.phase = 'initialisation'
        return OK

    def exit_initialization_mode(self, *_):
        self._expect('ExitInitializationMode', 'initialisation')
        problem = self.fmu.start(self.start_time)
        if problem is not None:
            raise Refused(f'fmi2ExitInitializationMode: {problem} (still in initialisation '
                          'mode: set other values and exit again)')
        self.phase = 'step'
        return OK

    def terminate(self, *_):
        self._expect('Terminate', 'step')
        self.phase = 'terminated'
        return OK

    def reset(self, *_):
        self._new_model()
        return OK

    def do_step(self, _a, _b, _c, t: float, h: float):
        self._expect('DoStep', 'step')
        internal = self.fmu.values['internal_step_s']
        if not (math.isfinite(t) and math.isfinite(h) and h > 0.0):
            raise Refused(f'fmi2DoStep({t!r}, {h!r}): expected a finite start [s] and a '
                          'positive, finite step [s]')
        if h / internal > MAX_INTERNAL_STEPS:
            raise Refused(f'fmi2DoStep of {h:g} s: {h / internal:.3g} internal steps of '
                          f'{internal:g} s, more than the {MAX_INTERNAL_STEPS} a step may take '
                          f'({MAX_INTERNAL_STEPS * internal:g} s): take shorter communication '
                          'steps, or a longer internal_step_s')
        derived = self.fmu.derived_rates()
        if derived and not self._warned_rates:
            self._warned_rates = True
            names = ', '.join(f'{n}.crushing_rate_m_s' for n in derived)
            self.log(WARNING, f'{names} never set while the crushing is: the rate is derived '
                     'from the crushings set at each step (a quadratic through the last '
                     'three); connect the rate for the exact one')
        problem = self.fmu.do_step(t, h)
        if problem is not None:
            raise Refused(f'fmi2DoStep({t:.9g}, {h:.9g}): {problem} (the FMU stays at '
                          f'{self.fmu.time():.9g} s)')
        return OK

    def get_status(self, kind, address, value_type, *_):
        # Only the two a co-simulation slave of this kind can say (FMI 2, 4.2.3).
        if kind == 2 and value_type == 1:           # fmi2LastSuccessfulTime, a Real
            ctypes.c_double.from_address(_pointer(address)).value = self.fmu.time()
            return OK
        if kind == 3 and value_type == 3:           # fmi2Terminated, a Boolean
            ctypes.c_int.from_address(_pointer(address)).value = 0
            return OK
        self.log(DISCARD, 'fmi2Get*Status: this FMU answers fmi2GetRealStatus('
                 'fmi2LastSuccessfulTime) and fmi2GetBooleanStatus(fmi2Terminated) only '
                 '(it never returns fmi2Pending)')
        return DISCARD

    # -- values ----------------------------------------------------------------------------
    def _variables(self, function: str, type_name: str, vr_address: int, n: int) -> list:
        """The variables of ``n`` value references at ``vr_address``, each checked."""
        if n == 0:
            return []
        references = (ctypes.c_uint * n).from_address(_pointer(vr_address))
        variables = []
        for reference in references:
            if reference >= len(self.variables):
                raise Refused(f'fmi2{function}: value reference {reference}: this FMU has '
                              f'value references 0 to {len(self.variables) - 1}')
            variable = self.variables[reference]
            if variable.type != type_name:
                raise Refused(f'fmi2{function}: value reference {reference} is '
                              f'{variable.name}, a {variable.type.capitalize()}, not '
                              f'{_article(type_name)} {type_name.capitalize()}')
            variables.append(variable)
        return variables

    def _get(self, type_name: str, vr_address: int, n: int, value_address: int) -> int:
        function = f'Get{type_name.capitalize()}'
        if self.phase == 'instantiated':
            raise Refused(f'fmi2{function} before fmi2EnterInitializationMode: the FMU\'s '
                          'values are read from initialisation mode on')
        variables = self._variables(function, type_name, vr_address, n)
        values = [self.fmu.value(v.name) for v in variables]
        for variable, value in zip(variables, values):
            if type_name == 'real' and not math.isfinite(value):
                raise Refused(f'fmi2{function}: {variable.name} = {value!r}: not finite, '
                              'nothing written')
        if variables:
            array = (_TYPES[type_name] * n).from_address(_pointer(value_address))
            array[:] = [int(bool(v)) if type_name == 'boolean' else v for v in values]
        return OK

    def _set(self, type_name: str, vr_address: int, n: int, value_address: int) -> int:
        function = f'Set{type_name.capitalize()}'
        if self.phase == 'terminated':
            raise Refused(f'fmi2{function} after fmi2Terminate: only fmi2Get*, fmi2Reset '
                          'and fmi2FreeInstance are left')
        variables = self._variables(function, type_name, vr_address, n)
        if not variables:
            return OK
        array = (_TYPES[type_name] * n).from_address(_pointer(value_address))
        values = [bool(v) if type_name == 'boolean' else float(v) for v in array]
        for variable, value in zip(variables, values):      # every one checked, then set
            self._check_settable(function, variable, value)
        for variable, value in zip(variables, values):
            self.fmu.set_value(variable.name, value)
        return OK

    def _check_settable(self, function: str, variable, value) -> None:
        if variable.causality == 'output':
            raise Refused(f'fmi2{function}: {variable.name} is an output: it is read, not set')
        if variable.causality == 'parameter' and self.phase == 'step':
            raise Refused(f'fmi2{function}: {variable.name} is a fixed parameter: set before '
                          'fmi2ExitInitializationMode, or after fmi2Reset')
        if isinstance(value, bool):
            return
        if not math.isfinite(value):
            raise Refused(f'fmi2{function}: {variable.name} = {value!r}: expected a finite '
                          f'value [{variable.unit or "-"}]')
        low, high = variable.minimum, variable.maximum
        if (low is not None and value < low) or (high is not None and value > high):
            raise Refused(f'fmi2{function}: {variable.name} = {value!r}: expected '
                          f'{_range(low, high)} [{variable.unit or "-"}]')

    def get_real(self, vr, n, value, *_):
        return self._get('real', vr, n, value)

    def set_real(self, vr, n, value, *_):
        return self._set('real', vr, n, value)

    def get_boolean(self, vr, n, value, *_):
        return self._get('boolean', vr, n, value)

    def set_boolean(self, vr, n, value, *_):
        return self._set('boolean', vr, n, value)

    def get_integer(self, vr, n, value, *_):
        return self._get('integer', vr, n, value)      # it has none: refused unless n = 0

    def set_integer(self, vr, n, value, *_):
        return self._set('integer', vr, n, value)

    def get_string(self, vr, n, value, *_):
        return self._get('string', vr, n, value)

    def set_string(self, vr, n, value, *_):
        return self._set('string', vr, n, value)

    # -- the FMU's state -------------------------------------------------------------------
    def _state_of(self, function: str, number: int) -> dict:
        if number not in self._states:
            raise Refused(f'fmi2{function}: {hex(number)} is not a state this instance took '
                          '(fmi2GetFMUstate, fmi2DeSerializeFMUstate) and kept')
        return self._states[number]

    def get_fmu_state(self, address, *_):
        if self.phase not in ('step', 'terminated'):
            raise Refused('fmi2GetFMUstate before fmi2ExitInitializationMode: the state is '
                          'taken once the model has started')
        slot = ctypes.c_void_p.from_address(_pointer(address))
        number = slot.value if slot.value in self._states else next(self._state_ids)
        self._states[number] = {'model': self.fmu.snapshot(), 'phase': self.phase}
        slot.value = number
        return OK

    def set_fmu_state(self, number, *_):
        state = self._state_of('SetFMUstate', number)
        before = self.fmu.snapshot() if self.phase in ('step', 'terminated') else None
        try:
            self.fmu.restore(state['model'])
        except (KeyError, TypeError, ValueError, IndexError) as error:
            if before is not None:
                self.fmu.restore(before)
            raise Refused(f'fmi2SetFMUstate: the state does not fit this FMU ({error!r}); '
                          'nothing changed') from None
        self.phase = state['phase']
        return OK

    def free_fmu_state(self, address, *_):
        slot = ctypes.c_void_p.from_address(_pointer(address))
        if slot.value is not None:
            self._state_of('FreeFMUstate', slot.value)
            del self._states[slot.value]
        slot.value = None
        return OK

    def _serialised(self, number: int) -> bytes:
        state = self._state_of('SerializeFMUstate', number)
        return STATE_HEADER + self.guid.encode() + b'\n' + json.dumps(state).encode()

    def serialized_fmu_state_size(self, number, size_address, *_):
        ctypes.c_size_t.from_address(_pointer(size_address)).value = len(
            self._serialised(number))
        return OK

    def serialize_fmu_state(self, number, bytes_address, size, *_):
        data = self._serialised(number)
        if size < len(data):
            raise Refused(f'fmi2SerializeFMUstate: {size} bytes given, the state takes '
                          f'{len(data)} (fmi2SerializedFMUstateSize)')
        ctypes.memmove(_pointer(bytes_address), data, len(data))
        return OK

    def deserialize_fmu_state(self, bytes_address, size, address, *_):
        data = ctypes.string_at(_pointer(bytes_address), size) if size else b''
        head = STATE_HEADER + self.guid.encode() + b'\n'
        if not data.startswith(head):
            raise Refused('fmi2DeSerializeFMUstate: these bytes are not a state of this FMU '
                          f'(its GUID {self.guid}): another FMU\'s, or damaged')
        try:
            state = json.loads(data[len(head):])
            if state['phase'] not in ('step', 'terminated'):
                raise ValueError(state['phase'])
            self.fmu.check_snapshot(state['model'])
        except (ValueError, KeyError, TypeError) as error:
            raise Refused(f'fmi2DeSerializeFMUstate: the state is damaged ({error!r})') from None
        slot = ctypes.c_void_p.from_address(_pointer(address))
        number = next(self._state_ids)
        self._states[number] = state
        slot.value = number
        return OK


_PHASE_WORDS = {'instantiated': 'the instantiated state (before initialisation)',
                'initialisation': 'initialisation mode',
                'step': 'step mode (after fmi2ExitInitializationMode)',
                'terminated': 'the terminated state'}


def _pointer(address: int) -> int:
    if address == 0:
        raise Refused('a null pointer where FMI 2 asks an array or a place to write')
    return address


def _article(word: str) -> str:
    return 'an' if word[0] in 'aeiou' else 'a'


def _range(low, high) -> str:
    if low is None:
        return f'at most {high:g}'
    if high is None:
        return f'at least {low:g}'
    return f'a value in [{low:g}, {high:g}]'


def resources_path(location: str) -> Path:
    """The folder of an FMU's ``resources`` URI (``file:///tmp/x/resources``, RFC 8089's
    forms ``file:/``, ``file://localhost/``; percent-escapes decoded).

    >>> resources_path('file:///tmp/my%20fmu/resources/')
    PosixPath('/tmp/my fmu/resources')
    """
    parsed = urlparse(location)
    if parsed.scheme != 'file' or parsed.netloc not in ('', 'localhost'):
        raise Refused(f'fmi2Instantiate: resource location {location!r}: expected a file: '
                      'URI of this machine')
    return Path(unquote(parsed.path))


_instances = {}
_handles = itertools.count(1)


def _instantiate(name: str, guid: str, location: str, kind: str, component: int,
                 log_address: int, flags: int, _y) -> int:
    """A new instance's handle, or 0 with the reason logged."""
    logger = _LOGGER(log_address)
    try:
        if kind != 'cs':
            raise Refused('fmi2Instantiate: this FMU is for co-simulation (fmi2CoSimulation) '
                          'only')
        resources = resources_path(location)
        instance = Instance(name, resources, component, log_address, bool(flags & 1))
        if guid != instance.guid:
            raise Refused(f'fmi2Instantiate: GUID {guid!r} is not this FMU\'s '
                          f'({instance.guid}): its model description and binary differ')
    except (Refused, ConfigError, OSError, ValueError, KeyError) as error:
        logger(component, FATAL, b'logStatusFatal', str(error).encode('utf-8', 'replace'))
        return 0
    except BaseException:                                     # noqa: B902 -- never outward
        logger(component, FATAL, b'logStatusFatal',
               ('an error of pneumatic_suspension (please report it): '
                + traceback.format_exc()).encode('utf-8', 'replace'))
        return 0
    handle = next(_handles)
    _instances[handle] = instance
    return handle


def dispatch(handle: int, function: str, arguments: tuple) -> int:
    """The binary's one entry: FMI function ``function`` of instance ``handle`` with its
    ``arguments`` (three integers, two reals); its fmi2Status. Never raises: a refusal is
    ``fmi2Error`` with its sentence logged, and so is a defect of this package (with its
    traceback)."""
    if function == 'instantiate':      # a handle, or 0 (never a status: 3 would be a handle)
        return _instantiate(*arguments)
    try:
        instance = _instances.get(handle)
        if instance is None:
            return ERROR
        if function == 'free_instance':
            del _instances[handle]
            return OK
        try:
            return instance.call(function, arguments)
        except Refused as refusal:
            instance.log(ERROR, str(refusal))
        except BaseException:                                 # noqa: B902 -- never outward
            instance.log(ERROR, 'an error of pneumatic_suspension (please report it): '
                         + traceback.format_exc())
        return ERROR
    except BaseException:                                     # noqa: B902 -- never outward
        return ERROR
