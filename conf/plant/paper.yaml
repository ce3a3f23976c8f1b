# Table 1 of the paper (Quanser 2-DOF helicopter).
defaults:
  - base_plant
  - _self_
J_opp: 0.0215   # pitch moment of inertia [kg m^2]
J_oyy: 0.0237   # yaw moment of inertia [kg m^2]
M_o: 1.0750     # body mass [kg]
D_opp: 0.0071   # pitch viscous friction [N m s/rad] (printed N/V)
D_oyy: 0.0220   # yaw viscous friction [N m s/rad] (printed N/V)
l_o: 0.002      # centre of mass to pivot [m]
K_opp: 0.022    # pitch torque per pitch-rotor volt [N m/V]
K_opy: 0.0221   # pitch torque per yaw-rotor volt [N m/V]
K_oyp: -0.0227  # yaw torque per pitch-rotor volt [N m/V]
K_oyy: 0.0022   # yaw torque per yaw-rotor volt [N m/V]
g_o: 9.8        # gravitational acceleration [m/s^2]
