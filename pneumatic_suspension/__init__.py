"""pneumatic_suspension: railway airspring, pipe and tank models for real-time simulation.

Layout:

* :mod:`pneumatic_suspension.physics` -- the equations (no ROS import):
  gas, friction, Fanno flow, chambers, pipes, monolithic models, steppers.
* :mod:`pneumatic_suspension.config` -- YAML to a validated model: the one
  factory that the command line, the nodes and the tests all use.
* :mod:`pneumatic_suspension.excitation` -- imposed bellow crushing signals.
* :mod:`pneumatic_suspension.simulation` -- offline runs and their summaries.
* :mod:`pneumatic_suspension.cli` -- the ``pneumatic-suspension`` command.
"""

__version__ = '0.1.0'
