# Parameters of `ros2 run impact_control impact_controller --ros-args --params-file config/controller.yaml`.
# SI units. kd, h1, h2 and torque_limit can be changed while running (ros2 param set); invalid
# values (negative, non-finite, wrong length) are refused with a reason and the old value stays.
impact_controller:
  ros__parameters:
    kd: [200.0, 150.0, 100.0]            # K_D diagonal [N m s/rad] (Table 1), > 0
    h1: 1.0                              # net damping scale (eq. 18), >= 0
    h2: 1.0                              # null damping scale (eq. 19), >= 0
    torque_limit: [1000.0, 1000.0, 1000.0]  # per-joint limit [N m]; null torque is cut first
    activation: on_contact               # on_contact | always
    contact_force_threshold: 1.0         # wall force that means contact [N]
    release_time: 0.05                   # out of contact this long -> free motion [s, stamp time]
    state_timeout: 0.5                   # no valid state this long -> one zero command [s, steady]
    default_normal: [-1.0, 0.0]          # wall normal for a_x before any contact (outward)
    max_joint_speed: 0.0                 # [rad/s] faster states are dropped; 0: the URDF's limits
    max_wall_force: 10000.0              # [N] larger wrenches are dropped
    urdf_path: ""                        # empty: the paper's arm
    wall_stiffness: 100000.0             # K_e assumed by the sampled-loop stability check [N/m]
    control_period: 0.001                # state period = torque hold, for that check [s]
    use_sim_time: false                  # true when the simulator publishes /clock
    executor: hot_loop                   # hot_loop | single_threaded (rclpy's SingleThreadedExecutor)
