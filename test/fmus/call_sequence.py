"""One FMI 2 call sequence on an FMU, through FMPy, in a process of its own (a crash of the
host is then a lost process, seen by the test, not a lost test run).

    python call_sequence.py FMU CALLS_JSON [OTHER_FMU]

CALLS_JSON is a list of calls, each ``[function, *arguments]`` with FMPy's method names
(``"doStep", 0.0, 0.001``) and variables by name or by value reference; the special
calls are ``"start"`` (instantiate with logging off, setupExperiment(0),
enterInitializationMode, exitInitializationMode), ``"instantiate"`` (``guid`` and
``kind`` may be given), ``"getFMUstate"`` / ``"setFMUstate"`` / ``"serialize"`` /
``"deserialize"`` (a state kept under a name), and ``"other_state"`` (a serialised
state of OTHER_FMU, kept under its name). Prints one JSON line per call:
``{"call": ..., "status": 0..4, "value": ..., "log": [[status, message], ...]}``; the
status is what the FMU returned (0 OK, 3 error, ...), and each message's its logger was
given.
"""
from ctypes import byref
import json
from pathlib import Path
import sys

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, calloc, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE, free)
from fmpy.logging import addLoggerProxy


class Host:
    """A master's view of one FMU: its references by name, its log, its saved states."""

    def __init__(self, path: str):
        self.path = path
        self.description = read_model_description(path)
        self.refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.directory = extract(path)
        self.log, self.states = [], {}
        self.slave = self._slave()

    def _slave(self, guid=None) -> FMU2Slave:
        self.callbacks = fmi2CallbackFunctions()      # kept: the FMU calls them later
        self.callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda component, name, status, category, message: self.log.append(
                [status, message.decode()]))
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))
        return FMU2Slave(guid=guid or self.description.guid, unzipDirectory=self.directory,
                         modelIdentifier=self.description.coSimulation.modelIdentifier,
                         instanceName='hostile')

    def reference(self, name):
        return name if isinstance(name, int) else self.refs[name]

    def do(self, function, *arguments):
        slave = self.slave
        if function == 'start':
            slave.instantiate(callbacks=self.callbacks, loggingOn=False)
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            return slave.exitInitializationMode()
        if function == 'instantiate':
            options = dict(arguments[0]) if arguments else {}
            if 'guid' in options:
                self.slave = slave = self._slave(options['guid'])
            if options.get('kind') != 'me':
                slave.instantiate(callbacks=self.callbacks,
                                  loggingOn=options.get('logging', False))
                return None
            slave.component = slave.fmi2Instantiate(      # model exchange: FMPy's own call
                b'hostile', 0, slave.guid.encode(),
                Path(slave.unzipDirectory, 'resources').as_uri().encode(),
                byref(self.callbacks), False, False)
            if slave.component is None:
                raise RuntimeError('Failed to instantiate model')
            return None
        if function in ('getReal', 'getInteger', 'getBoolean', 'getString'):
            return list(getattr(slave, function)([self.reference(n) for n in arguments]))
        if function in ('setReal', 'setInteger', 'setBoolean', 'setString'):
            names, values = arguments
            return getattr(slave, function)([self.reference(n) for n in names], values)
        if function == 'getFMUstate':
            self.states[arguments[0]] = slave.getFMUstate()
            return None
        if function in ('setFMUstate', 'freeFMUstate'):
            return getattr(slave, function)(self.states[arguments[0]])
        if function == 'serialize':
            self.states[arguments[1]] = bytes(slave.serializeFMUstate(
                self.states[arguments[0]]))
            return None
        if function == 'deserialize':
            self.states[arguments[1]] = slave.deSerializeFMUstate(self.states[arguments[0]])
            return None
        if function == 'getRealStatus':
            return slave.getRealStatus(arguments[0])
        if function == 'getDirectionalDerivative':
            return slave.getDirectionalDerivative([0], [1], [1.0])
        return getattr(slave, function)(*arguments)


def other_state(path: str) -> bytes:
    """A serialised state of another FMU (started, one step)."""
    other = Host(path)
    other.do('start')
    other.do('doStep', 0.0, 1e-3)
    return bytes(other.slave.serializeFMUstate(other.slave.getFMUstate()))


def main(path: str, calls: list, other: str = None) -> None:
    # The other FMU's state first: FMPy's logger proxy is the last host's.
    theirs = other_state(other) if any(call[0] == 'other_state' for call in calls) else None
    host = Host(path)
    for call in calls:
        function, *arguments = call
        status, value = 0, None
        try:
            if function == 'other_state':
                host.states[arguments[0]] = theirs
            else:
                value = host.do(function, *arguments)
        except FMICallException as refusal:
            status = refusal.status
        except Exception as error:                  # FMPy's own refusal: no FMU status
            status, value = -1, repr(error)
        if isinstance(value, (bytes, bytearray)) or not isinstance(
                value, (type(None), bool, int, float, str, list)):
            value = repr(value)
        print(json.dumps({'call': call, 'status': status, 'value': value,
                          'log': host.log}), flush=True)
        host.log = []


if __name__ == '__main__':
    main(sys.argv[1], json.loads(sys.argv[2]), *sys.argv[3:])
