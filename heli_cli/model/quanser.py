"""The Quanser 2-DOF helicopter's own parameters, derived from the manufacturer's numbers.

Source: Quanser's ``setup_heli_2d_configuration.m`` (Copyright 2006 Quanser
Consulting; public copies in the GitHub repositories
``vulcan-332/Twin-Rotor-MIMO-System`` and ``DiegoRguezUP/ControlDifuso2025``),
which derives the model parameters from the primitive numbers below, and the
lab setup script ``setup_lab_heli_2d.m`` beside it (amplifier limits, encoder
resolution, rate filter). The Quanser 2DOF Helicopter user manual, Table 2,
prints the derived values rounded (K_pp 0.204, K_yy 0.072, K_py 0.0068, K_yp
0.0219 N m/V, B_p 0.800, B_y 0.318, m_heli 1.3872 kg, l_cm 0.186 m, J_eq,p
0.0384, J_eq,y 0.0432 kg m^2) and the encoders (4096 and 8192 counts/rev).

Mapping onto eqs. (1)-(7) (docs/rig.md): J_opp = J_eq,p, J_oyy = J_eq,y,
M_o = m_heli, l_o = l_cm, D_opp = B_eq,p, D_oyy = B_eq,y, K_opp = K_pp,
K_opy = K_py, K_oyp = K_yp, K_oyy = K_yy, g_o = g. The input u is the motor
voltage [V] (heli's reading: with it the level hover needs 12.5 V of the 24 V
amplifier; see docs/rig.md for the other reading of the script's cable gains).

Caveats of the manufacturer's model, inherited as it is (docs/rig.md, "Caveats"):

- ``l_cm`` adds the moments of the two motor assemblies although they sit on
  opposite sides of the pivot; signed, their moment is 0.0407 kg m (0.029 m at
  m_heli) against m_heli l_cm = 0.258 kg m, so the gravity torque may be about
  6 times too large.
- ``J_eq_p``, ``J_eq_y`` already hold the assemblies' m r^2, and (1)-(2) add
  m_heli l_cm^2 (built from the same distances) on top: counted twice.
- The cable gains 5 and 3 are in ``K_f_p``, ``K_f_y`` (so in K_pp, K_yy) but not
  in K_py = K_t,y / R_m,y, K_yp = K_t,p / R_m,p.
- The 12.5 V hover needs about 13 N from one 8-inch propeller, about 166 W of
  ideal induced power against at most 47 W the pitch motor delivers at 12.5 V.
- In heli's rig runs the controller's model equals this plant (Delta N = 0), and
  up to 10 ms the barrier does not change the margins (``no_blf`` has the same
  to 1e-4 rad).

Pure numbers and functions; ``conf/plant/quanser.yaml`` holds the same values
(tests/model/test_rig_plant.py checks one against the other).
"""

from __future__ import annotations

from heli_cli.model.plant import PlantParams

INCH = 0.0254  #: [m]

#: Primitive numbers of setup_heli_2d_configuration.m, with its units.
SOURCE = {
    "g": 9.81,  # gravitational constant [m/s^2]
    "R_m_p": 0.83, "R_m_y": 1.60,  # motor armature resistances [Ohm]
    "K_t_p": 0.0182, "K_t_y": 0.0109,  # motor current-torque constants [N m/A]
    "B_eq_p": 0.8,  # pitch viscous damping [N m s/rad], "tuned while running simulation and experiment in parallel"
    "B_eq_y": 0.318,  # yaw viscous damping [N m s/rad], "identified as described in manual"
    "m_heli": 1.3872, "m_heli_case": 1.421,  # moving mass, with the yoke [kg]
    "r_p": 7.75 * INCH, "r_y": (6 + 5 / 8) * INCH,  # pivot to pitch / yaw motor [m]
    "K_f_p": 5 * 0.2074, "K_f_y": 3 * 0.1426,  # propeller force-thrust constants [N/V] (cable gains 5 and 3 included)
    "m_motor_p": 0.292, "m_motor_y": 0.128, "m_shield": 0.143 + 0.024,  # [kg]
    "m_shaft": 0.151, "L_body": 19 * INCH, "L_shaft": 11 * INCH,  # [kg], [m], [m]
    "J_m_p": 1.91e-6, "J_m_y": 1.374e-4,  # motor rotor inertias [kg m^2]
}

#: Amplifier limits [V] (setup_lab_heli_2d.m: "PITCH has UPM-24-05", "YAW has UPM-15-03").
AMPLIFIER_LIMITS = (24.0, 15.0)
#: Encoder resolution [counts/rev] (setup_lab_heli_2d.m: K_EC_P = -2 pi/(4 x 1024), K_EC_Y = 2 pi/(8 x 1024)).
ENCODER_COUNTS = (4096, 8192)
#: Second-order rate filter of the lab script: cut-off wcf = 2 pi 20 rad/s, damping zetaf = 0.85.
RATE_FILTER = (20.0, 0.85)  # [Hz], [-]


def derive(src: dict = SOURCE) -> dict:
    """The model parameters of setup_heli_2d_configuration.m from its primitive numbers (its formulas)."""
    s = src
    m_props = s["m_motor_p"] + s["m_motor_y"] + 2 * s["m_shield"]
    J_p = (s["m_motor_p"] + s["m_shield"]) * s["r_p"] ** 2  # pitch motor + guard about the pivot
    J_y = (s["m_motor_y"] + s["m_shield"]) * s["r_y"] ** 2
    J_body_p = (s["m_heli"] - m_props) * s["L_body"] ** 2 / 12
    J_body_y = (s["m_heli_case"] - m_props) * s["L_body"] ** 2 / 12
    J_shaft = s["m_shaft"] * s["L_shaft"] ** 2 / 3
    return {
        "K_pp": s["K_f_p"] * s["r_p"], "K_yy": s["K_f_y"] * s["r_y"],
        "K_py": s["K_t_y"] / s["R_m_y"], "K_yp": s["K_t_p"] / s["R_m_p"],
        "J_eq_p": s["J_m_p"] + J_body_p + J_p + J_y,
        "J_eq_y": s["J_m_y"] + J_body_y + J_p + J_y + J_shaft,
        "B_p": s["B_eq_p"], "B_y": s["B_eq_y"], "m_heli": s["m_heli"],
        "l_cm": ((s["m_motor_p"] + s["m_shield"]) * s["r_p"] + (s["m_motor_y"] + s["m_shield"]) * s["r_y"]) / m_props,
        "g": s["g"],
    }


def plant_params(src: dict = SOURCE) -> PlantParams:
    """The derived parameters in the paper's names (the mapping of docs/rig.md)."""
    q = derive(src)
    return PlantParams(J_opp=q["J_eq_p"], J_oyy=q["J_eq_y"], M_o=q["m_heli"], D_opp=q["B_p"], D_oyy=q["B_y"],
                       l_o=q["l_cm"], K_opp=q["K_pp"], K_opy=q["K_py"], K_oyp=q["K_yp"], K_oyy=q["K_yy"], g_o=q["g"])
