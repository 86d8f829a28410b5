# Parameters of `ros2 run impact_control impact_controller --ros-args --params-file config/controller.yaml`.
impact_controller:
  ros__parameters:
    kd: [200.0, 150.0, 100.0]            # K_D diagonal [N m s/rad] (Table 1)
    h1: 1.0                              # net damping scale (eq. 18)
    h2: 1.0                              # null damping scale (eq. 19)
