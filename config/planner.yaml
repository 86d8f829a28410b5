# Parameters of `ros2 run impact_planner impact_planner --ros-args --params-file config/planner.yaml`.
# All may change at run time (`ros2 param set`); bad values are refused with a reason.
impact_planner:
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
    samples: 720                         # grid samples per elbow branch over a full turn of phi
    tolerance: 1.0e-6                    # refinement tolerance on the last link's angle [rad]
    max_condition: 10000.0               # cond(J H^-1 J^T) above this counts as singular
    starts: 512                          # starts of a searched (r >= 2) or continuation-traced (r = 1) self-motion
