# The coach of vehicle_node at one step: where it is on its track, what its
# floor and its wheels feel, how it moves. One message a step, beside the
# bellow_displacement it sends the model node. SI units; each value array is
# parallel to the names array before it.

# stamp: the simulation time of the step (the bellow_displacement's stamp);
# frame_id: the node's frame_id.
std_msgs/Header header

# The body centre's place along the track [m], the speed [m/s], and the
# centripetal acceleration v^2/R there [m/s^2] (> 0 in a right-hand curve).
float64 distance_m
float64 speed_m_s
float64 centripetal_acceleration_m_s2

# The body floor's vertical acceleration above bogie 1 (front), at the
# centre and above bogie 2 (rear) [m/s^2], up positive: the ride comfort's
# input (pneumatic_suspension.criteria).
string[] floor_names
float64[] floor_acceleration_m_s2

# Each wheel's vertical force on its rail Q [N] (wheelset 1 front, L left),
# and its unloading dQ/Q0 [-] against the static force Q0: the running
# safety's input.
string[] wheel_names
float64[] wheel_force_n
float64[] wheel_unloading

# The airsprings (the circuit's names): bellow crushing z [m] (positive
# compresses) and the vertical force on the body [N]: the model's airspring
# force plus the emergency spring's or the extension stop's where they act.
string[] airspring_names
float64[] crushing_m
float64[] force_n

# The coach's degrees of freedom: displacements [m or rad] from the static
# equilibrium and their rates [m/s or rad/s] (names say which).
string[] dof_names
float64[] position
float64[] velocity
