"""The pneumatic model as an FMI 2.0 co-simulation FMU (``pneumatic-suspension fmu``).

:mod:`.model` is what the FMU computes, pure (no FMI); :mod:`.binding` is FMI 2
as a master meets it (the call sequence, the statuses, the value references),
which the FMU's binary (``fmi2_binary.c``) calls; :mod:`.build` writes the FMU
of a configuration.
"""
