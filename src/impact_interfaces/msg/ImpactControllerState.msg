# Diagnostics of the impact controller (paper Section 3), published once per control cycle.
std_msgs/Header header          # stamp = stamp of the joint state answered

bool active                     # the contact gate is open: the damping is applied (else only
                                # the gravity compensation G(q), zero without gravity)
bool in_contact                 # the measured wall force is above contact_force_threshold

float64[] tau_net               # h1-scaled net damping torque (eq. 18) after saturation [N m]
float64[] tau_null              # h2-scaled null damping torque (eq. 19) after saturation [N m]
float64[] tau_command           # the published torque (eq. 20, saturated, + G(q)) [N m]

bool saturated                  # some joint torque had to be limited
bool[] clamped                  # per joint: its limit was reached
float64 null_scale              # factor in [0, 1] saturation applied to the null part
float64 net_scale               # factor in [0, 1] saturation applied to the net part
bool damped_pseudoinverse       # J H^-1 J^T was ill-conditioned: damped inverse used
float64 condition               # condition number of J H^-1 J^T (added by the controller)

geometry_msgs/Vector3 contact_normal  # wall normal used for a_x (from the wrench, else last known)
float64 a_x                     # effective damping along u = -n (eqs. 33-35), h1 included [1/s]
float64 effective_mass          # 1 / (u^T M^-1 u): mass the frictionless wall feels [kg]
float64 effective_mass_locked   # u^T M u (eq. 15): tangential motion locked [kg]

# Stability of the sampled loop (torque held over control_period; impact_dynamics.sampled_impact)
# at the configuration of the last check (refreshed every second and on gain changes), for the
# K_D, h2, wall_stiffness and control_period parameters. Beyond the limit the node warns.
float64 h1_stable_limit         # largest stable h1 in contact (NaN: not known yet; +inf: no
                                # limit, REP 117)
float64 stability_margin        # h1_stable_limit / h1: > 1 stable (NaN: not known; +inf: no
                                # limit or h1 = 0)

float64 compute_time            # control-law compute time of this cycle [s]
float64 latency                 # state callback entry -> command published, in this process
                                # (steady clock) [s]. The state's stamp is simulated time in
                                # lockstep, so "now - stamp" would compare two clocks; the
                                # cross-process state->command latency is measured by an observer
                                # of both topics (bench/bench_control.py).

uint64 commands_sent
uint64 dropped_states           # joint states rejected (non-finite, wrong size, unknown names)
uint64 dropped_wrenches         # wrenches rejected (non-finite)
string status
