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

# The largest penetration and force reached *within* the step that ended at this state (from
# the simulator's RK4 substeps, refined between them by the cubic Hermite through x and its
# rate), not only at its end: a 1 ms sample misses the top of a pulse lasting a few ms. For a
# reset state (no step integrated) they are the current values at the stamp.
float64 peak_penetration        # [m] (< 0 when the tip stayed outside the wall)
float64 peak_penetration_time   # simulated time of that peak [s], the clock of header.stamp
float64 peak_force              # [N]: exact for the ideal spring (f at the penetration peak);
                                # rate-dependent walls: the largest of that and the substeps
float64 peak_force_time         # [s], the clock of header.stamp
float64 contact_onset_time      # when the penetration turned > 0 within the step [s], the
                                # clock of header.stamp; NaN when it did not in this step
                                # (REP 117: no such instant)
float64 separation_time         # when it turned <= 0 within the step [s]; NaN when it did not

bool diverged                   # the divergence guard stopped integration
string status                   # human-readable state ("ok", or why integration stopped)

uint64 dropped_commands         # commands rejected since start (non-finite, wrong size, names)
uint64 timeout_steps            # realtime: steps taken with zero torque (no fresh command in time);
                                # lockstep never steps without the command of its state: 0
uint64 late_steps               # realtime mode: timer ticks that came later than one period
uint64 stalls                   # lockstep: waits for a command longer than lockstep_timeout
                                # (each reported; the simulator went on waiting)
bool paused                     # lockstep: the run asked for ends at this state (paused here)
