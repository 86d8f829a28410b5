# Parameters of `ros2 run impact_sim simulator --ros-args --params-file config/simulator.yaml`.
# SI units and radians; *_deg keys are in degrees. Invalid values stop the node at start (exit 2).
/**/impact_sim:  # any namespace (-r __ns:=/left)
  ros__parameters:
    robot: paper_3r                              # paper_3r | planar_4r | panda
    tip_frame: ""                                # empty: the robot's own (tip, panda_hand_tcp)
    initial_position_deg: [60.0, -60.0, -60.0]   # the paper's test configuration (Figure 4)
    approach_speed: 0.1                          # [m/s] tip speed along -n at start, net motion only
    wall_point: [2.0, 0.0]                       # [m] a point on the wall (the tip at the paper's configuration)
    wall_normal: [-1.0, 0.0]                     # outward unit normal (toward the arm)
    wall_stiffness: 100000.0                     # K_e [N/m] (Figure 3)
    contact_model: ideal_spring                  # ideal_spring | kelvin_voigt | hunt_crossley
    wall_damping: 0.0                            # [N s/m] kelvin_voigt: f = max(K x + D x_dot, 0)
    hunt_crossley_damping: 0.0                   # [s/m] hunt_crossley: f = max(K x (1 + d x_dot), 0)
    gravity: [0.0, 0.0, 0.0]                     # [m/s^2] zero, as in the paper (Section 5.2)
    publish_period: 0.001                        # [s] one step: 1 kHz
    substep: 0.0001                              # [s] RK4 step; must divide publish_period
    mode: realtime                               # realtime | lockstep
    command_reliability: best_effort             # /joint_commands QoS: reliable | best_effort
    real_time_factor: 1.0                        # realtime: sim seconds per wall second
    command_timeout: 0.005                       # [s sim time] realtime: older command -> zero torque
    lockstep_timeout: 1.0                        # [s wall] lockstep: a longer wait for a command is a stall (reported, state re-sent; never a zero-torque step)
    start_run_duration: 0.0                      # [s sim] lockstep: run this long from the start, then pause (0: paused)
    reset_run_duration: 1.0                      # [s sim] lockstep: run this long after a reset without run_duration
    max_penetration: 0.05                        # [m] divergence guard
    max_joint_speed: 0.0                         # [rad/s] faster resets are refused; 0: the URDF's limits
    urdf_path: ""                                # empty: the installed config/arm.urdf
    realtime_priority: 0                         # realtime: SCHED_FIFO priority 1..99 of the timer thread (0: normal)
    rate_report_period: 5.0                      # [s wall] realtime: how often the achieved rate is logged
    tf_rate: 50.0                                # [Hz wall] /tf of every moving URDF joint for viewers; 0: off
    marker_rate: 50.0                            # [Hz wall] ~/markers (/impact_sim/markers) for viewers; 0: off
    frame_prefix: ""                             # before every frame of /tf, /tf_static, markers, wrench (e.g. left/)
    publish_clock: true                          # /clock (sim time); false for all but one simulator of a graph
    marker_force_scale: 0.01                     # [m/N] length of the wall-force arrow per newton
    marker_path_length: 100                      # tip positions kept for the drawn path
    executor: hot_loop                           # hot_loop | single_threaded (rclpy's SingleThreadedExecutor)
