"""The laws of the air: the perfect gas, pipe friction, Fanno flow, orifices and valves (ISO
6358)."""
