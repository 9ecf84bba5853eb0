"""The vehicle side of the graph: the track a car runs on, the car, and what it feels.

Pure numpy/scipy, no ROS: :mod:`.track` (designed geometry and irregularities
along the distance), and the criteria of ride comfort and running safety in
:mod:`.criteria`.
"""
