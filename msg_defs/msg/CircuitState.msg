# The whole pneumatic circuit at one step of pneumatic_model_node: one message
# per step instead of one small message per quantity. SI units, absolute
# pressures; each value array is parallel to the names array before it.

# stamp: the simulation time of the state; frame_id: the node's frame_id.
std_msgs/Header header

# Chambers: bellows, reservoirs, supplies and atmospheres, by their names in
# the circuit's configuration.
string[] chamber_names
float64[] pressure_pa           # absolute pressure [Pa]
float64[] temperature_k         # air temperature [K]
float64[] mass_kg               # air mass [kg]; of a supply or an atmosphere: the net mass it took in

# Connectors: pipes, orifices, valves.
string[] connector_names
float64[] mass_flow_kg_s        # from the connector's `from` chamber to its `to` [kg/s]

# The connectors that open and close (levelling, check, differential
# pressure valves, leaks): their opening [-], 0 closed to 1 fully open; a
# levelling valve's is signed, > 0 filling the bellow, < 0 venting it.
string[] valve_names
float64[] valve_opening

# Airsprings, by the JointState names of the displacement they follow.
string[] airspring_names
float64[] crushing_m            # bellow crushing z [m], positive compresses
float64[] force_n               # bellow force A_e(z) (p_b - p_a) [N]

# Air consumption since the model's start (or its last restart).
float64 air_drawn_kg            # given by every supply [kg]
float64 air_vented_kg           # taken by every atmosphere [kg]
