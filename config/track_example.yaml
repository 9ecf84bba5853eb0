# A ride's track of your own (pneumatic-suspension ride --track-file, graph
# --vehicle --track-file, vehicle_node track_file): its designed geometry,
# segment after segment from the start, and its rails' irregularities.
# Assumption: an illustrative line, not a surveyed one.
track:
  layout:
    - {kind: straight, length_m: 400.0}
    # Into a left-hand curve of 1200 m (negative radius: to the left) with
    # 120 mm of cant on the right rail (negative cant: the right rail raised).
    - {kind: transition, length_m: 120.0, radius_m: -1200.0, cant_m: -0.12}
    - {kind: curve, length_m: 500.0, radius_m: -1200.0, cant_m: -0.12}
    - {kind: transition, length_m: 120.0}
    - {kind: straight, length_m: 300.0}
    # A twist of 3 per mille over 6 m, up and down (the running-safety test).
    - {kind: twist, length_m: 6.0, cant_m: 0.018}
    - {kind: twist, length_m: 6.0, cant_m: 0.0}
    - {kind: straight, length_m: 548.0}
  # none, a spectrum (erri_low, erri_high, fra_1 ... fra_6; seeded), or
  # {csv: measured.csv}: distance_m,left_m,right_m with a header line, the
  # path from this file's directory.
  irregularities: erri_high
