# Parameters of `ros2 run impact_planner impact_planner --ros-args --params-file config/planner.yaml`.
# All may change at run time (`ros2 param set`); bad values are refused with a reason.
/**/impact_planner:  # any namespace (-r __ns:=/left)
  ros__parameters:
    robot: paper_3r                    # paper_3r | planar_4r | panda
    tip_frame: ""                      # empty: the robot's own (tip, panda_hand_tcp)
    urdf_path: ""                        # empty: the robot's own URDF
    kd: [200.0, 150.0, 100.0]            # K_D diagonal [N m s/rad] (Table 1)
    wall_stiffness: 100000.0             # default K_e [N/m] when a request gives 0
    approach_speed: 0.1                  # default v0 along -n [m/s] when a request gives 0
    h1: 1.0                              # default net damping scale (eq. 18) when a request gives 0
    h2: 1.0                              # default null scale (eq. 19) of the linear model, request 0
    control_period: 0.001                # default controller period [s] of the linear model
                                         # (0: the continuous law), when a request gives 0
    gravity: [0.0, 0.0, 0.0]             # [m/s^2] the controller's and the simulator's: the
                                         # prediction holds its compensation G(q) over each period
    torque_limit: [1000.0, 1000.0, 1000.0]  # the controller's limits [N m] the prediction saturates with
    contact_force_threshold: 1.0         # the controller's gate [N]: the prediction's damping starts
                                         # at the first sample whose wall force exceeds it
    release_time: 0.05                   # the controller's gate: out of contact this long -> off [s]
    samples: 720                         # grid samples per elbow branch over a full turn of phi
    tolerance: 1.0e-6                    # refinement tolerance on the last link's angle [rad]
    max_condition: 10000.0               # cond(J H^-1 J^T) above this counts as singular
    starts: 512                          # starts of a searched (r >= 2) or continuation-traced (r = 1) self-motion
