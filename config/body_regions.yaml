# Body regions for the safe approach speed (issue 35): EXAMPLE VALUES, to be checked against the
# standard before any use on a real cell.
#
# Source: ISO/TS 15066:2016, Robots and robotic devices - Collaborative robots, Annex A:
#   Table A.2 (biomechanical limits: maximum permissible quasi-static contact force per body
#   region; for transient contact the standard allows twice the quasi-static value, except for
#   the skull, forehead and face, where no transient contact is permitted: here the same value)
#   and Table A.3 (effective spring constant k and effective mass of each body region, as the
#   standard's two-body energy model uses them: v = F / sqrt(mu k), mu the reduced mass).
#
# Each region: force_quasi_static [N], force_transient [N], stiffness [N/m], mass [kg].
regions:
  skull_forehead: {force_quasi_static: 130.0, force_transient: 130.0, stiffness: 150000.0, mass: 4.4}
  face:           {force_quasi_static: 65.0,  force_transient: 65.0,  stiffness: 75000.0,  mass: 4.4}
  neck:           {force_quasi_static: 150.0, force_transient: 300.0, stiffness: 50000.0,  mass: 1.2}
  back_shoulders: {force_quasi_static: 210.0, force_transient: 420.0, stiffness: 35000.0,  mass: 40.0}
  chest:          {force_quasi_static: 140.0, force_transient: 280.0, stiffness: 25000.0,  mass: 40.0}
  abdomen:        {force_quasi_static: 110.0, force_transient: 220.0, stiffness: 10000.0,  mass: 40.0}
  pelvis:         {force_quasi_static: 180.0, force_transient: 360.0, stiffness: 25000.0,  mass: 40.0}
  upper_arm:      {force_quasi_static: 150.0, force_transient: 300.0, stiffness: 30000.0,  mass: 3.0}
  lower_arm:      {force_quasi_static: 160.0, force_transient: 320.0, stiffness: 40000.0,  mass: 2.0}
  hand:           {force_quasi_static: 140.0, force_transient: 280.0, stiffness: 75000.0,  mass: 0.6}
  thigh_knee:     {force_quasi_static: 220.0, force_transient: 440.0, stiffness: 50000.0,  mass: 75.0}
  lower_leg:      {force_quasi_static: 130.0, force_transient: 260.0, stiffness: 60000.0,  mass: 75.0}
