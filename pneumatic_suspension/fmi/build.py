"""Build the FMU of a configuration: PythonFMU's builder, a two-line script, the resources.

The FMU runs this package's Python (:mod:`.slave`) in the importing tool's
Python or the ``libpython`` PythonFMU finds: that Python needs this package
and its dependencies (``pip install pneumatic_suspension[fmu]``). The
script says so, in one sentence, if they are missing.
"""
import json
import keyword
from pathlib import Path
import re
import shutil
import tempfile
from typing import Optional

import yaml

from .. import __version__
from ..config import read_config
from .model import FmuModel
from .slave import CONFIGURATION_FILE, OPTIONS_FILE

SCRIPT = '''"""The FMU's class (built by pneumatic-suspension fmu {version})."""
try:
    from pneumatic_suspension.fmi.slave import ConfigurationSlave, hold_script_namespace
except ImportError as error:
    raise ImportError('this FMU runs the Python package pneumatic_suspension ({version}) in '
                      'the Python that loads it, which cannot import it ({{}}): pip install '
                      '"pneumatic_suspension[fmu]" there'.format(error)) from None
hold_script_namespace(globals())      # PythonFMU 0.7 releases it once per instance (slave.py)


class {identifier}(ConfigurationSlave):
    __doc__ = {description!r}
'''


def model_identifier(path: Path) -> str:
    """A C identifier of a configuration file's name (``car.yaml`` -> ``car``), the FMU's
    modelIdentifier, its binary's name and its script's class: ASCII, not a Python
    keyword (``class.yaml`` -> ``fmu_class``).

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
    configuration checked first (a mistake is the configuration's ConfigError)."""
    from pythonfmu import FmuBuilder
    raw = read_config(config)                   # a train expanded to its circuit
    fmu = FmuModel(raw, model)                  # the configuration's mistakes, before the build
    identifier = model_identifier(Path(config))
    kind = (f'circuit of {len(fmu.airspring_names)} airsprings ({", ".join(fmu.airspring_names)})'
            if fmu.is_circuit else f'one airspring, {fmu.model.name}')
    description = f'The pneumatic suspension of {Path(config).name}: {kind}.'
    with tempfile.TemporaryDirectory() as directory:
        directory = Path(directory)
        script = directory / f'{identifier}.py'
        script.write_text(SCRIPT.format(version=__version__, identifier=identifier,
                                        description=description), encoding='utf-8')
        resources = directory / 'resources'
        resources.mkdir()
        (resources / CONFIGURATION_FILE).write_text(yaml.safe_dump(raw), encoding='utf-8')
        (resources / OPTIONS_FILE).write_text(json.dumps(
            {'model': model, 'description': description}), encoding='utf-8')
        # Built beside, then moved: a build that fails leaves no partial FMU at ``out``.
        built = directory / 'built' / f'{identifier}.fmu'
        FmuBuilder.build_FMU(script, dest=built,
                             project_files=[resources / CONFIGURATION_FILE,
                                            resources / OPTIONS_FILE],
                             canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(built, out)
    return out
