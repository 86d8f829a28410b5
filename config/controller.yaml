# Parameters of `ros2 run impact_control impact_controller --ros-args --params-file config/controller.yaml`.
# SI units. kd, h1, h2 and torque_limit can be changed while running (ros2 param set); invalid
# values (negative, non-finite, wrong length) are refused with a reason and the old value stays.
/**/impact_controller:  # any namespace (-r __ns:=/left)
  ros__parameters:
    robot: paper_3r                    # paper_3r | planar_4r | panda
    tip_frame: ""                      # empty: the robot's own (tip, panda_hand_tcp)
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
    gravity: [0.0, 0.0, 0.0]             # [m/s^2] non-zero: gravity compensation G(q) in the command
    command_format: joint_state          # joint_state | float64_multi_array (ros2_control forward effort)
    command_topic: joint_commands        # topic of the torque command (relative: in the namespace)
    wrench_topic: wall/wrench            # WrenchStamped of the wall's force on the tip (relative)
