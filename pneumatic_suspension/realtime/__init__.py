"""The real-time core, without ROS: the model as the model node steps it (``model``:
timer mode, the lockstep, what a sample must be), the excitation signals
(``excitation``), the thermal runaway watch (``monitoring``)."""
