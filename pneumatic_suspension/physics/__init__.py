"""The physics core: pure numpy/scipy, SI units, the paper's equation numbers in the code.

Nothing here imports ROS. Every model offers the same small interface
(:class:`pneumatic_suspension.physics.model.Model`): a state vector, a pure
right-hand side ``rhs(t, x, inputs)`` and ``outputs(t, x, inputs)``, so that
the fixed-step stepper, the ``solve_ivp`` reference path, a ROS node and a
test drive the same code.

Its rooms, each importing only those listed before it (and ``model`` and ``_jit``,
the interface and the compiler, at this level):

* :mod:`.laws` -- the laws of the air: ``gas`` (the perfect gas, viscosity),
  ``friction`` (Eq. 18), ``fanno`` (Eqs. 10-16), ``orifice`` (ISO 6358, the valves);
* :mod:`.components` -- ``chamber`` (Eqs. 4-6), ``pipe`` (the loss and flow laws,
  Eqs. 7-9, 17), ``pipe_models`` (the four pipe connectors), ``connectors`` (every
  connector kind), ``monolithic`` (Eqs. 1-3 and Berg's model);
* :mod:`.assembly` -- ``circuit`` (chambers and connectors compiled into one
  right-hand side and its Jacobian by blocks), ``unrolled`` (the same for one small
  topology, written out);
* :mod:`.numerics` -- ``steppers`` (fixed step, Rosenbrock ROS2), ``batch`` (many
  instances), ``lanes`` (Table 1's airspring in vector lanes).
"""
