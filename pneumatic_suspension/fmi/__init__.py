"""The pneumatic model as an FMI co-simulation FMU (``pneumatic-suspension fmu``).

:mod:`.model` is what the FMU computes, pure (no FMI); :mod:`.slave` its FMI 2
slave for PythonFMU; :mod:`.build` writes the FMU of a configuration.
"""
