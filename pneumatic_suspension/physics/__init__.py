"""The physics core: pure numpy/scipy, SI units, the paper's equation numbers in the code.

Nothing here imports ROS. Every model offers the same small interface
(:class:`pneumatic_suspension.physics.model.Model`): a state vector, a pure
right-hand side ``rhs(t, x, inputs)`` and ``outputs(t, x, inputs)``, so that
the fixed-step stepper, the ``solve_ivp`` reference path, a ROS node and a
test drive the same code.
"""
