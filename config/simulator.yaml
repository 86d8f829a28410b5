# Parameters of `ros2 run impact_sim simulator --ros-args --params-file config/simulator.yaml`.
# SI units and radians; *_deg keys are in degrees.
impact_sim:
  ros__parameters:
    initial_position_deg: [60.0, -60.0, -60.0]   # the paper's test configuration (Figure 4)
    approach_speed: 0.1                          # [m/s] tip speed along -n at reset, net motion only
    wall_point: [2.0, 0.0]                       # [m] a point on the wall (the tip at the paper's configuration)
    wall_normal: [-1.0, 0.0]                     # outward unit normal (toward the arm)
    wall_stiffness: 100000.0                     # K_e [N/m] (Figure 3)
    contact_model: ideal_spring                  # ideal_spring | kelvin_voigt | hunt_crossley
