# Contact between the arm's tip and the spring wall, published by the simulator every step.
# Conventions: n is the wall's outward unit normal (toward the arm); penetration
# x = (p_wall - p_tip) . n is positive inside the wall.
std_msgs/Header header

bool in_contact                 # penetration > 0
float64 penetration             # [m], > 0 inside the wall
float64 normal_velocity         # [m/s], > 0 moving into the wall (= -n . tip velocity)
float64 normal_force            # [N], magnitude of the wall's push along n (>= 0)
geometry_msgs/Point tip         # tip position in frame world [m]
geometry_msgs/Point wall_point  # a point on the wall surface [m]
geometry_msgs/Vector3 wall_normal  # outward unit normal of the wall
float64 wall_stiffness          # K_e [N/m]

bool diverged                   # the divergence guard stopped integration
string status                   # human-readable state ("ok", or why integration stopped)

uint64 dropped_commands         # commands rejected since start (non-finite, wrong size, names)
uint64 timeout_steps            # steps taken with zero torque because no command arrived in time
uint64 late_steps               # realtime mode: timer ticks that came later than one period
