# A railway car's secondary air suspension: two bogies, four airsprings, each
# bellow with its auxiliary reservoir, four-point levelling from a main
# reservoir fed by the train's supply pipe, a differential pressure valve per
# bogie. Every value says where it comes from; "assumption" marks those no
# source gave (make them yours). Load it with
#   python -c "from pneumatic_suspension.configuration import load_circuit; load_circuit('config/car.yaml')"
# and see `pneumatic-suspension keys` for every key, its unit and range.
circuit:
  # Absolute pressures. The bellows carry the car body at rest:
  # p = p_a + F / A_e with F = 40 t x 9.81 / 4 = 98.1 kN (assumption: a 40 t
  # body on four airsprings) and A_e = 0.20 m^2: 101325 + 98100 / 0.20.
  initial_pressure_Pa: 591825.0
  initial_temperature_K: 293.15
  atmospheric_pressure_Pa: 101325.0

  chambers:
    # The main reservoir pipe: 7 bar gauge (Indian Railways coaches: 7 bar
    # feed, bellows limited to 6 kg/cm^2), 8.01 bar absolute.
    supply: {kind: supply, pressure_Pa: 801325.0}
    atmosphere: {kind: atmosphere}
    # 150 l main reservoir (Indian Railways coach notes), full at rest.
    main_reservoir: {kind: tank, volume_m3: 0.150, initial_pressure_Pa: 801325.0}

    # Bellows: 40 l at the set height, A_e = dV/dz = 0.20 m^2 (assumption: a
    # bellow of about 500 mm, linear law), stroke -60 to +60 mm (assumption:
    # bump stops). Heat exchange: the defaults (docs/models.md, 100 W/(m^2 K)).
    bellow_1L: {kind: bellow, volume_m3: 0.040, volume_gradient_m2: 0.20,
                effective_area_m2: 0.20, crushing_min_m: -0.06, crushing_max_m: 0.06}
    bellow_1R: {kind: bellow, volume_m3: 0.040, volume_gradient_m2: 0.20,
                effective_area_m2: 0.20, crushing_min_m: -0.06, crushing_max_m: 0.06}
    bellow_2L: {kind: bellow, volume_m3: 0.040, volume_gradient_m2: 0.20,
                effective_area_m2: 0.20, crushing_min_m: -0.06, crushing_max_m: 0.06}
    bellow_2R: {kind: bellow, volume_m3: 0.040, volume_gradient_m2: 0.20,
                effective_area_m2: 0.20, crushing_min_m: -0.06, crushing_max_m: 0.06}
    # 40 l auxiliary reservoirs (Indian Railways coach notes).
    reservoir_1L: {kind: tank, volume_m3: 0.040}
    reservoir_1R: {kind: tank, volume_m3: 0.040}
    reservoir_2L: {kind: tank, volume_m3: 0.040}
    reservoir_2R: {kind: tank, volume_m3: 0.040}

  connectors:
    # Bogie 1: bellow and reservoir joined by a 20 mm pipe (the branch pipe of
    # the Indian Railways notes), 1 m long (assumption).
    pipe_1L: {kind: fanno_differential, from: reservoir_1L, to: bellow_1L,
              length_m: 1.0, diameter_m: 0.020}
    pipe_1R: {kind: fanno_differential, from: reservoir_1R, to: bellow_1R,
              length_m: 1.0, diameter_m: 0.020}
    # Bogie 2: a damping orifice instead (the pipe's loss often replaces a
    # vertical damper): 15 mm, C_d 0.8 (assumption), b 0.3 (a sharp edge).
    orifice_2L: {kind: orifice, from: reservoir_2L, to: bellow_2L,
                 diameter_m: 0.015, discharge_coefficient: 0.8, critical_ratio: 0.3}
    orifice_2R: {kind: orifice, from: reservoir_2R, to: bellow_2R,
                 diameter_m: 0.015, discharge_coefficient: 0.8, critical_ratio: 0.3}

    # The supply feeds the main reservoir through a non-return valve (the
    # Indian Railways notes): cracking 0.1 bar, 20 mm (assumptions).
    feed: {kind: check_valve, from: supply, to: main_reservoir, diameter_m: 0.020,
           critical_ratio: 0.3, cracking_pressure_Pa: 10000.0, opening_band_Pa: 5000.0}

    # Four-point levelling. Dead band 5 mm: a truck valve's dead angle of 2
    # degrees on a lever of 80-320 mm is 3-11 mm of height (Haldex, BPW
    # manuals); fully open 10 mm beyond it, a 6 mm port (assumptions); a lag of
    # 2 s so that ride motions do not open it (assumption: valves react to the
    # mean height only, heightcontrolvalve.com).
    levelling_1L: {kind: levelling_valve, from: main_reservoir, to: bellow_1L, vent: atmosphere,
                   diameter_m: 0.006, critical_ratio: 0.3, dead_band_m: 0.005, span_m: 0.010,
                   time_constant_s: 2.0, sensors: [1L]}
    levelling_1R: {kind: levelling_valve, from: main_reservoir, to: bellow_1R, vent: atmosphere,
                   diameter_m: 0.006, critical_ratio: 0.3, dead_band_m: 0.005, span_m: 0.010,
                   time_constant_s: 2.0, sensors: [1R]}
    levelling_2L: {kind: levelling_valve, from: main_reservoir, to: bellow_2L, vent: atmosphere,
                   diameter_m: 0.006, critical_ratio: 0.3, dead_band_m: 0.005, span_m: 0.010,
                   time_constant_s: 2.0, sensors: [2L]}
    levelling_2R: {kind: levelling_valve, from: main_reservoir, to: bellow_2R, vent: atmosphere,
                   diameter_m: 0.006, critical_ratio: 0.3, dead_band_m: 0.005, span_m: 0.010,
                   time_constant_s: 2.0, sensors: [2R]}
    # (Three-point levelling: one valve for a bogie, sensors: [2L, 2R], their mean.)

    # A differential pressure valve per bogie, left to right: it limits the
    # body's tilt when one bellow loses air. Cracking 1.5 bar (assumption: of
    # order 1-2 bar), 10 mm (assumption).
    dpv_1: {kind: differential_valve, from: bellow_1L, to: bellow_1R, diameter_m: 0.010,
            critical_ratio: 0.3, cracking_pressure_Pa: 150000.0}
    dpv_2: {kind: differential_valve, from: bellow_2L, to: bellow_2R, diameter_m: 0.010,
            critical_ratio: 0.3, cracking_pressure_Pa: 150000.0}

  # JointState names of the airsprings, and their bellows (the input pairs' order).
  airsprings:
    1L: bellow_1L
    1R: bellow_1R
    2L: bellow_2L
    2R: bellow_2R
