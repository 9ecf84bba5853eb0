"""The FMI 2 co-simulation slave of a configuration, for PythonFMU (:mod:`.model` does the work).

An FMU built by :func:`.build.build_fmu` holds, in its ``resources/``, the
configuration (``configuration.yaml``, a circuit's train expanded), the
options it was built with (``fmu.json``) and a two-line script whose class
derives from :class:`ConfigurationSlave`. PythonFMU's binary runs that
script in the Python of the importing process (FMPy's), or in the
``libpython`` it finds: this package must be importable there.
"""
import ctypes
import json
from pathlib import Path

from pythonfmu import (Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability,
                       Real)
from pythonfmu.enums import Fmi2Status
from xml.etree.ElementTree import Element, SubElement

from .. import __version__
from ..config import read_config
from .model import BASE_UNITS, INTERNAL_STEP_S, FmuModel, unit_powers

CONFIGURATION_FILE = 'configuration.yaml'
OPTIONS_FILE = 'fmu.json'

_CAUSALITY = {'input': Fmi2Causality.input, 'output': Fmi2Causality.output,
              'parameter': Fmi2Causality.parameter}
_VARIABILITY = {'input': Fmi2Variability.continuous, 'output': Fmi2Variability.continuous,
                'parameter': Fmi2Variability.fixed}


class UnitReal(Real):
    """A Real with FMI's ``unit``, ``min`` and ``max`` (PythonFMU writes the start alone)."""

    def __init__(self, name: str, unit: str = '', minimum=None, maximum=None, **kwargs):
        super().__init__(name, **kwargs)
        self.unit, self.minimum, self.maximum = unit, minimum, maximum

    def to_xml(self) -> Element:
        parent = super().to_xml()
        real = parent.find('Real')
        if self.unit:
            real.set('unit', self.unit)
        for attribute, value in (('min', self.minimum), ('max', self.maximum)):
            if value is not None:
                real.set(attribute, f'{value:.16g}')
        return parent


def hold_script_namespace(namespace: dict) -> None:
    """One more reference to the FMU script's namespace (its ``globals()``): the script
    calls this at its top, each time it runs.

    PythonFMU 0.7's binary, finding the class of each instance it makes, imports
    the script (running it once), runs it again in the module's namespace, and
    then releases a reference to that namespace it never took (``Py_DECREF`` of
    ``PyModule_GetDict``'s borrowed one, PySlaveInstance.cpp ``findClass``). A
    script whose namespace nothing else holds loses it at once: the second
    instance in a process finds the module empty ("module has no attribute")
    and the interpreter crashes when it collects. One reference per run of the
    script (two the first time, one each later time) pays for each release
    before it happens, and keeps one: the module lives as long as the process.
    """
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(namespace))


class ConfigurationSlave(Fmi2Slave):
    """The FMU of the configuration in its resources: inputs, outputs and parameters of
    :class:`.model.FmuModel`, each step its lockstep."""

    author = 'pneumatic_suspension'
    license = 'Apache-2.0'

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        resources = Path(self.resources)
        options = json.loads((resources / OPTIONS_FILE).read_text(encoding='utf-8'))
        self.description = options['description']
        self.version = __version__
        # A tool's default run: from 0 at the internal step (the importer chooses its own).
        self.default_experiment = DefaultExperiment(start_time=0.0, step_size=INTERNAL_STEP_S)
        self.fmu = FmuModel(read_config(resources / CONFIGURATION_FILE), options.get('model'))
        self._units = set()
        for variable in self.fmu.parameters:
            self._register(variable, lambda name=variable.name: self.fmu.values[name],
                           lambda value, name=variable.name: self._set_parameter(name, value))
        for variable in self.fmu.input_variables():
            self._register(variable, lambda name=variable.name: self.fmu.inputs[name],
                           lambda value, name=variable.name: self._set_input(name, value))
        for variable in self.fmu.output_variables():
            getter = (lambda name=variable.name: self.fmu.force(name)) if (
                variable.name.endswith('.force_N')) else (
                lambda name=variable.name: self.fmu.output_values()[name])
            self._register(variable, getter, None)
        # By value reference, the Reals' (PythonFMU's own get_real and set_real check each
        # one's type, every call): None where the variable is not a Real, or not settable.
        self._getters = [v.getter if isinstance(v, Real) else None for v in self.vars.values()]
        self._setters = [v.setter if isinstance(v, Real) else None for v in self.vars.values()]

    def _set_parameter(self, name: str, value) -> None:
        # Used when the model starts; a switch keeps its truth value.
        self.fmu.values[name] = bool(value) if isinstance(value, bool) else float(value)

    def _set_input(self, name: str, value) -> None:
        # The motion at the next step's end (or start: inputs_at_step_end).
        self.fmu.inputs[name] = float(value)

    def _register(self, variable, getter, setter) -> None:
        common = dict(causality=_CAUSALITY[variable.causality],
                      variability=_VARIABILITY[variable.causality],
                      description=variable.description, getter=getter, setter=setter,
                      start=None if variable.causality == 'output' else variable.start)
        if variable.type == 'boolean':
            self.register_variable(Boolean(variable.name, **common), nested=False)
            return
        self.register_variable(UnitReal(variable.name, unit=variable.unit,
                                        minimum=variable.minimum, maximum=variable.maximum,
                                        **common), nested=False)
        if variable.unit:
            self._units.add(variable.unit)

    def to_xml(self, model_options=None) -> Element:
        """PythonFMU's model description, with the units' definitions FMI 2 asks for."""
        root = super().to_xml(model_options or {})
        # The configuration's names as they are (1L.crushing_m): FMI's structured convention
        # would quote a name that starts with a digit ('1L'.crushing_m).
        root.set('variableNamingConvention', 'flat')
        definitions = Element('UnitDefinitions')
        for unit in sorted(self._units):
            SubElement(SubElement(definitions, 'Unit', name=unit), 'BaseUnit',
                       {base: str(power) for base, power in unit_powers(unit).items()
                        if base in BASE_UNITS})
        # After CoSimulation, before the rest (the schema's order).
        place = list(root).index(root.find('CoSimulation')) + 1
        root.insert(place, definitions)
        # The outputs are calculated at initialisation too (FMI 2's InitialUnknowns).
        structure = root.find('ModelStructure')
        outputs = structure.find('Outputs')
        if outputs is not None:
            initial = SubElement(structure, 'InitialUnknowns')
            for unknown in outputs:
                SubElement(initial, 'Unknown', index=unknown.get('index'))
        return root

    def get_real(self, vrs):
        getters = self._getters
        try:
            return [float(getters[vr]()) for vr in vrs]
        except TypeError:                 # None: not a Real
            bad = next(vr for vr in vrs if getters[vr] is None)
            raise TypeError(f'{self.vars[bad].name} is not a Real') from None

    def set_real(self, vrs, values):
        setters = self._setters
        for vr, value in zip(vrs, values):
            if setters[vr] is None:
                raise TypeError(f'{self.vars[vr].name} is not a Real that can be set (an '
                                'output, or another type)')
            setters[vr](value)

    # -- the steps ---------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time, tolerance):
        self._start_time = float(start_time)

    def exit_initialization_mode(self):
        problem = self.fmu.start(getattr(self, '_start_time', 0.0))
        if problem is not None:
            self.log(problem, Fmi2Status.error)
            raise RuntimeError(problem)

    def do_step(self, current_time: float, step_size: float) -> bool:
        problem = self.fmu.do_step(float(current_time), float(step_size))
        if problem is not None:
            self.log(problem, Fmi2Status.error)
            return False
        return True

    # -- the FMU's state (a master that iterates a step) -------------------------------------
    def _get_fmu_state(self):
        return {'model': self.fmu.snapshot(), 'parameters': dict(self.fmu.values)}

    def _set_fmu_state(self, state):
        self.fmu.values = dict(state['parameters'])
        self.fmu.restore(state['model'])
