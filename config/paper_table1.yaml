# Table 1 of Docquier, Fisette, Jeanmart: the bellow-pipe-tank test case.
# Every value SI, the unit at the end of each key. Load it with
#   pneumatic-suspension simulate --config config/paper_table1.yaml
# and see `pneumatic-suspension config --help` for every key and its range.

# One of: incompressible_algebraic, incompressible_differential,
# fanno_algebraic, fanno_differential, oscillating_air_mass, equivalent_mechanical
model: fanno_differential

# "4 bar" read as absolute pressure (docs/models.md, Modelling choices).
initial_pressure_Pa: 4.0e5
initial_temperature_K: 293.0
atmospheric_pressure_Pa: 101325.0

bellow:
  volume_m3: 11.6e-3            # V_b0, nominal bellow volume
  volume_gradient_m2: 0.13      # dV_b/dz
  effective_area_m2: 0.13       # A_e
  # The paper's test is adiabatic. Long runs need wall heat exchange
  # (10 W/(m^2 K) is the default when this key is left out).
  heat_transfer_coefficient_W_m2K: 0.0

tank:
  volume_m3: 27.0e-3            # V_r
  heat_transfer_coefficient_W_m2K: 0.0

pipe:
  length_m: 1.0                 # L_p
  diameter_m: 0.018             # d_p
  roughness_m: 0.15e-3          # epsilon; lambda = 0.03567 by Eq. 18
  friction: fully_rough         # Eq. 18 (or colebrook_white with design_reynolds_number)
  lumped_loss: 1.0              # zeta: the exit loss (docs/models.md, Modelling choices)
  fanno_delay_per_kg: 1250.0    # alpha of Eq. 17
