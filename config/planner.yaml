# Parameters of `ros2 run impact_planner impact_planner --ros-args --params-file config/planner.yaml`.
impact_planner:
  ros__parameters:
    kd: [200.0, 150.0, 100.0]            # K_D diagonal [N m s/rad] (Table 1)
    wall_stiffness: 100000.0             # default K_e [N/m]
