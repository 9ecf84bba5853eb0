"""Build the FMI 2.0 co-simulation FMU of a configuration: its model description, its
binary (``fmi2_binary.c``, compiled here with the C compiler), its resources.

The FMU runs this package's Python (:mod:`.binding`) in the importing tool's Python
(FMPy's, libcosimpy's): that Python needs this package installed. The binary says
so, in one sentence naming where to get it, if it is not.

The archive (FMI 2.0, section 2.4)::

    modelDescription.xml
    binaries/linux64/<identifier>.so      the FMI functions (fmi2_binary.c)
    resources/configuration.yaml          the configuration, a train expanded
    resources/fmu.json                    the GUID, the model, the description, the
                                          variables' names by value reference
    sources/fmi2_binary.c                 the binary's source, for a rebuild elsewhere
"""
from datetime import datetime, timezone
import json
import keyword
import os
from pathlib import Path
import platform
import re
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from typing import Optional
import uuid
from xml.etree.ElementTree import Element, SubElement, indent, tostring
import zipfile

import yaml

from .. import __version__
from ..configuration import ConfigError, read_config
from .binding import CONFIGURATION_FILE, OPTIONS_FILE
from .model import BASE_UNITS, INTERNAL_STEP_S, FmuModel, unit_powers

BINARY_SOURCE = Path(__file__).with_name('fmi2_binary.c')


def model_identifier(path: Path) -> str:
    """A C identifier of a configuration file's name (``car.yaml`` -> ``car``), the FMU's
    modelIdentifier and its binary's name: ASCII, not a Python keyword (``class.yaml`` ->
    ``fmu_class``).

    >>> model_identifier(Path('2 cars.yaml')), model_identifier(Path('café.yaml'))
    ('fmu_2_cars', 'caf_')
    """
    identifier = re.sub(r'\W', '_', path.stem, flags=re.ASCII)
    if not re.match(r'[A-Za-z_]', identifier) or keyword.iskeyword(identifier) \
            or keyword.issoftkeyword(identifier):
        identifier = f'fmu_{identifier}'
    return identifier


def build_fmu(config: Path, out: Path, model: Optional[str] = None) -> Path:
    """Write the FMI 2 co-simulation FMU of ``config`` to ``out`` (a ``.fmu`` path); its
    configuration checked first (a mistake is the configuration's ConfigError), the FMU
    written whole or not at all."""
    raw = read_config(config)                   # a train expanded to its circuit
    try:
        fmu = FmuModel(raw, model)              # the configuration's mistakes, before the build
    except ConfigError as error:
        raise ConfigError(f'{config}: {error}') from None
    identifier = model_identifier(Path(config))
    kind = (f'circuit of {len(fmu.airspring_names)} airsprings ({", ".join(fmu.airspring_names)})'
            if fmu.is_circuit else f'one airspring, {fmu.model.name}')
    description = f'The pneumatic suspension of {Path(config).name}: {kind}.'
    guid = '{' + str(uuid.uuid4()) + '}'
    with tempfile.TemporaryDirectory() as directory:
        directory = Path(directory)
        binary = compile_binary(directory, identifier)
        files = {
            'modelDescription.xml': model_description(fmu, identifier, guid, description),
            f'binaries/{platform_folder()}/{binary.name}': binary.read_bytes(),
            # In the configuration's order: the value references follow it.
            f'resources/{CONFIGURATION_FILE}': yaml.safe_dump(raw, sort_keys=False).encode(),
            f'resources/{OPTIONS_FILE}': json.dumps(
                {'guid': guid, 'model': model, 'description': description,
                 'variables': [v.name for v in fmu.variables()]}).encode(),
            f'sources/{BINARY_SOURCE.name}': BINARY_SOURCE.read_bytes(),
        }
        # Written beside, then renamed: a build stopped midway leaves no partial FMU.
        partial = directory / 'partial.fmu'
        with zipfile.ZipFile(partial, 'w', zipfile.ZIP_DEFLATED) as archive:
            for name, data in files.items():
                archive.writestr(name, data)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(partial, out)
    return out


# -- the binary --------------------------------------------------------------------------------
def platform_folder() -> str:
    """FMI 2's name of this platform's binaries folder (``linux64``, ``darwin64``)."""
    system, bits = platform.system(), 64 if sys.maxsize > 2 ** 32 else 32
    folders = {'Linux': f'linux{bits}', 'Darwin': f'darwin{bits}'}
    if system not in folders:
        raise ConfigError(f'the FMU\'s binary is built for Linux and macOS; this is {system}')
    return folders[system]


def install_hint() -> str:
    """Where the package comes from, for an FMU that runs where it cannot be imported: its
    source folder if this is a source install, with the FMU's extra."""
    source = Path(__file__).resolve().parents[2]
    if (source / 'setup.py').is_file() and (source / 'package.xml').is_file():
        where = f'pip install "{source}[fmu]" (the source this FMU was built from'
    else:
        where = ('pip install the pneumatic_suspension source (its repository) with its '
                 '[fmu] extra (the package this FMU was built from')
    return f'{where}, version {__version__}) in the Python that loads the FMU'


def _c_string(text: str) -> str:
    """A C string literal of ``text``: printable ASCII as it is, the rest in octal escapes."""
    out = []
    for byte in text.encode('utf-8'):
        char = chr(byte)
        out.append(char if 32 <= byte < 127 and char not in '"\\?' else f'\\{byte:03o}')
    return '"' + ''.join(out) + '"'


def compiler() -> list:
    """The C compiler's command: $CC, else the one Python was built with, else cc."""
    command = os.environ.get('CC') or sysconfig.get_config_var('CC') or 'cc'
    words = shlex.split(command)
    if not words or shutil.which(words[0]) is None:
        raise ConfigError(f'the FMU\'s binary is compiled from {BINARY_SOURCE.name} with a C '
                          f'compiler, and {command!r} is not found: install one (gcc, clang) '
                          'or name it in $CC')
    return words


def compile_binary(directory: Path, identifier: str) -> Path:
    """``<identifier>.so`` (``.dylib`` on macOS) in ``directory``: the FMI functions."""
    (directory / 'install_hint.h').write_text(
        '/* Written by pneumatic_suspension.fmi.build. */\n'
        f'#define INSTALL_HINT {_c_string(install_hint())}\n', encoding='ascii')
    suffix = '.dylib' if platform.system() == 'Darwin' else '.so'
    binary = directory / f'{identifier}{suffix}'
    command = [*compiler(), '-shared', '-fPIC', '-O2', '-fvisibility=hidden', '-std=c99',
               '-D_GNU_SOURCE', '-I', str(directory), '-o', str(binary), str(BINARY_SOURCE)]
    if platform.system() == 'Linux':
        command.append('-ldl')
    run = subprocess.run(command, capture_output=True, text=True)
    if run.returncode != 0:
        raise ConfigError(f'the FMU\'s binary did not compile ({shlex.join(command)}): '
                          + (run.stderr.strip().splitlines() or ['no message'])[-1])
    return binary


# -- the model description ----------------------------------------------------------------------
_VARIABILITY = {'input': 'continuous', 'output': 'continuous', 'parameter': 'fixed'}


def model_description(fmu: FmuModel, identifier: str, guid: str, description: str) -> bytes:
    """FMI 2.0's ``modelDescription.xml`` of ``fmu``: its variables with units, ranges and
    start values, in the order of their value references (0, 1, ...)."""
    root = Element('fmiModelDescription', {
        'fmiVersion': '2.0', 'modelName': identifier, 'guid': guid,
        'description': description, 'author': 'pneumatic_suspension',
        'version': __version__, 'license': 'Apache-2.0',
        'generationTool': f'pneumatic_suspension {__version__}',
        'generationDateAndTime': datetime.now(timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ'),
        # The configuration's names as they are (1L.crushing_m): FMI's structured convention
        # would quote a name that starts with a digit ('1L'.crushing_m).
        'variableNamingConvention': 'flat', 'numberOfEventIndicators': '0'})
    SubElement(root, 'CoSimulation', {
        'modelIdentifier': identifier, 'needsExecutionTool': 'false',
        'canHandleVariableCommunicationStepSize': 'true', 'canInterpolateInputs': 'false',
        'maxOutputDerivativeOrder': '0', 'canRunAsynchronuously': 'false',
        'canBeInstantiatedOnlyOncePerProcess': 'false',
        'canNotUseMemoryManagementFunctions': 'true', 'canGetAndSetFMUstate': 'true',
        'canSerializeFMUstate': 'true', 'providesDirectionalDerivative': 'false'})
    variables = fmu.variables()
    units = sorted({v.unit for v in variables if v.unit})
    definitions = SubElement(root, 'UnitDefinitions')
    for unit in units:
        SubElement(SubElement(definitions, 'Unit', name=unit), 'BaseUnit',
                   {base: str(power) for base, power in unit_powers(unit).items()
                    if base in BASE_UNITS})
    categories = SubElement(root, 'LogCategories')
    for name, meaning in (('logStatusWarning', 'a warning (a rate derived from the crushings)'),
                          ('logStatusDiscard', 'a status the FMU cannot give'),
                          ('logStatusError', 'a call refused, with its reason'),
                          ('logStatusFatal', 'an instance that cannot be made, with its reason'),
                          ('logAll', 'the debug messages (loggingOn)')):
        SubElement(categories, 'Category', name=name, description=meaning)
    SubElement(root, 'DefaultExperiment', startTime='0.0', stepSize=repr(INTERNAL_STEP_S))
    listed = SubElement(root, 'ModelVariables')
    for reference, variable in enumerate(variables):
        _scalar_variable(listed, reference, variable)
    structure = SubElement(root, 'ModelStructure')
    outputs = [str(k + 1) for k, v in enumerate(variables) if v.causality == 'output']
    for section in ('Outputs', 'InitialUnknowns'):   # outputs are calculated at start too
        element = SubElement(structure, section)
        for index in outputs:
            SubElement(element, 'Unknown', index=index)
    indent(root)
    return tostring(root, encoding='utf-8', xml_declaration=True)


def _scalar_variable(parent: Element, reference: int, variable) -> None:
    attributes = {'name': variable.name, 'valueReference': str(reference),
                  'description': variable.description, 'causality': variable.causality,
                  'variability': _VARIABILITY[variable.causality]}
    if variable.causality == 'output':
        attributes['initial'] = 'calculated'
    element = SubElement(parent, 'ScalarVariable', attributes)
    if variable.type == 'boolean':
        SubElement(element, 'Boolean', start='true' if variable.start else 'false')
        return
    real = {}
    if variable.unit:
        real['unit'] = variable.unit
    for name, value in (('min', variable.minimum), ('max', variable.maximum)):
        if value is not None:
            real[name] = f'{value:.16g}'
    if variable.causality != 'output':
        real['start'] = f'{variable.start:.17g}'
    SubElement(element, 'Real', real)
