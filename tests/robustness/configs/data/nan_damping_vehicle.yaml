# A copy of the shipped morpheus set where a spreadsheet export left NaN for the new solid tyre damping.
# MORPHEUS (TU Darmstadt / FZD) reference parameters of the vertical vibration models.
# Section numbers (§) refer to the dissertation; "digest" to docs/shared seed digest; every
# value not printed in the dissertation is derived in docs/vehicle-model.md (section named).
# SI units throughout (angles in rad).
schema_version: 1
vehicle:
  name: morpheus
  # MRB of the tyre-sprung system at 4000 N (§7.3.2): zero sqrt(3 c_T/m_BP) = 8.5 Hz and pole
  # sqrt(3 c_T/(m_BP+m_TP)) = 7.8 Hz with c_T(4000 N) = 959.9 kN/m (new tyre, k_Ro) gives
  # m_BP = 1009.6 kg, m_BP + m_TP = 1199.0 kg (docs/vehicle-model.md §2.1).
  mass_hbp_kg: 1009.6
  mass_htp_kg: 189.4
  # digest §1.1 rough estimate (tyre-sprung mass per wheel with a suspension, §8.2.2)
  wheel_mass_kg: 60.0
  # Not printed. 3-fold symmetric base => J_x = J_y; chosen so that the angular DB poles sit
  # ≈ 15 % above the heave pole ("slightly higher natural frequency of the angular DoFs",
  # §7.4.3): 9.0 Hz roll/pitch vs 7.8 Hz heave at 4000 N (docs/vehicle-model.md §2.2).
  inertia_hbp_x_kg_m2: 450.0
  inertia_hbp_y_kg_m2: 450.0
  inertia_hbp_z_kg_m2: 850.0
  inertia_htp_x_kg_m2: 60.0
  inertia_htp_y_kg_m2: 70.0
  inertia_htp_z_kg_m2: 50.0
  # Not printed; ℓ = 1.85 m reproduces the static tilts 0.15° (solid) / 0.63° (pneumatic) at
  # 8 m/s² (§6.2, digest §1.1/§7.5) with h_tot below (docs/vehicle-model.md §2.3).
  wheel_distance_m: 1.85
  # h_tot/ℓ = 0.21692: EMC front wheel reaches μ = 0.7 at 4.5 m/s² (eq. 8.55, 8.45).
  cg_height_total_m: 0.4013
  # h_B/ℓ = tan(39.6°)/(2√3) = 0.23881 (eq. 8.52 with m_B = m_tot − 3 m_TS).
  cg_height_body_m: 0.4418
  # Head of the seated subject relative to the HTP CG (n.g.; §8.7.1 uses the head):
  # centred, 0.8 m above the HTP CG (seat ≈ 0.1 m + seated head height ≈ 0.7 m).
  subject_offset_m: [0.0, 0.0, 0.8]
  htp_cg_height_m: 0.71
  hexapod_pivot_height_m: 0.47
  solid_tyre:
    radius_m: 0.150             # §2.6.1.1
    width_m: 0.075              # §2.6.1.1
    friction_coefficient: 0.8   # μ_max, §2.6.1.1
    reference_wheel_load_n: 3440.0   # 1052 kg · 9.81 / 3, §4.1.1
    new:
      linear_stiffness_n_per_m: 353700.0      # c_T1 = 353.7 N/mm, §4.1.1
      quadratic_stiffness_n_per_m2: 113.7e+6   # c_T2 = 113.7 N/mm², §4.1.1
      roll_factor: 0.49                       # k_Ro, §4.1.2.2 (rolling heave 8.0 Hz)
      stiffness_reduction_factor: 0.6867      # k_c,red from eq. 4.3 with k_Ro = 0.49 at 3440 N
      damping_n_s_per_m: .nan                # d_T, §4.1.2.3 ("0.95 Ns/m" typo, digest §10.4)
      rubber_thickness_m: 0.030               # §4.1.1
    worn:
      linear_stiffness_n_per_m: 265900.0      # c_T1 = 265.9 N/mm, §4.1.1
      quadratic_stiffness_n_per_m2: 441.5e+6   # c_T2 = 441.5 N/mm², §4.1.1 (unit typo)
      roll_factor: 0.4744                     # eq. 4.3 with the same k_c,red (docs §2.4)
      stiffness_reduction_factor: 0.6867      # assumed equal to the new tyre (not measured)
      damping_n_s_per_m: 950.0                # not measured worn; same as new
      rubber_thickness_m: 0.020               # §4.1.1
  pneumatic_tyre:
    # 205/60R15 91V, 2.2 bar (§6.1). F0, r0: Pacejka, Tyre and Vehicle Dynamics 2nd ed. (2006)
    # Table A3.1. VERTICAL_STIFFNESS 209651 N/m and Q_FZ2 15.4: TNO MF-Tyre 6.1 example file of
    # the same tyre; q_Fz1 = sqrt((C_z r0/F0)² − 4 q_Fz2) (docs/vehicle-model.md §2.5).
    nominal_load_n: 4000.0
    unloaded_radius_m: 0.313
    q_fz1: 14.406
    q_fz2: 15.4
    belt_mass_kg: 7.25                  # ≈ 78 % of the 9.3 kg tyre mass (docs §2.5)
    sidewall_stiffness_n_per_m: 1.5903e+6  # vertical belt mode 80 Hz at F0, rim fixed (docs §2.5)
    sidewall_damping_n_s_per_m: 340.0   # 2·0.05·sqrt(c_Be m_Be), belt-mode ζ = 0.05
    residual_damping_n_s_per_m: 416.0   # DAMP_RESIDUAL 0.002 s × k1 (208.2 kN/m)
    friction_coefficient: 1.0           # μ = 0.9–1.1, §5.2.2.1
  suspension:
    natural_frequency_hz: 1.0           # f0, §8.2.4
    damping_ratio: 0.1                  # D, §8.2.4
    support_angle_rad: 0.67719          # 38.8° achieved, §8.6.2.1
    support_angle_gradient_rad_per_m: -0.76794   # −44 °/m, §8.6.2.1
    lever_ratio: 1.1                    # §8.6.2.2
    critical_stroke_m: -0.166           # §8.6.2.1
