"""Mathematics of "Exploiting Redundancy to Reduce Impact Force" (Gertz, Kim, Khosla) on Pinocchio.

No ROS import anywhere in this package. All functions take and return numpy arrays in SI units
and radians. Five subpackages, one concept each: ``model`` (the arm), ``law`` (control,
Section 3), ``measures`` (the indices and eq. 35), ``linear`` (the sampled linear model and
stability), ``planning`` (Section 4). Modules:

- :mod:`.conditions`: one record of an impact's conditions (the wall, the approach and the
  controller as it runs: K_D, h1, h2, the period, the gate, the torque limits, gravity);
- :mod:`.law.gate`, :mod:`.law.held_command`: the controller's contact gate and the torque it
  sends for a period (the gravity compensation whatever the gate says);
- :mod:`.model.paper`: the paper's constants (Table 1's K_D, the test configuration, the wall);
- :mod:`.model.arm`: the URDF arm (H, Cθ̇, J, J̇, tip position, forward dynamics);
- :mod:`.law.operational`: task-space mass M and the inertia-weighted pseudoinverse J_H⁺ (eqs. 6–8,
  15);
- :mod:`.law.damping`: the damping torque and its net/null split (eqs. 16–20);
- :mod:`.law.closed_form_2d`: the same damping law for a 2-D task written out on floats (1 kHz
  loop);
- :mod:`.law.saturation`: actuator saturation that gives up null torque before net torque;
- :mod:`.measures.indices`: A, a_x, c_x, K_T, k_x/m_x (eqs. 33–37), at one configuration and
  batched (2×2 closed forms or any task dimension);
- :mod:`.measures.impact_1d`: closed-form peak penetration of ẍ + a ẋ + c x = 0 (eq. 35), also
  batched;
- :mod:`.model.planar_chain`: the planar closed forms (:class:`PlanarChain`): H, J and the tip of
  a planar revolute chain, batched; for three joints the tip and a wall-normal Jacobian row on
  floats (the simulator's) and the inverse kinematics by the redundancy angle (the planner's);
- :mod:`.planning.plan_request`: a planning request's criteria, accepted ranges and check;
- :mod:`.planning.impact_plan`: a planner's answer (:class:`ImpactPlan`) and its sweep;
- :mod:`.planning.planner`: the impact planner (:class:`.ImpactPlanner`: the ``plan`` entry,
  its settings, the safe speed), its self-motion explored by one mechanism;
- :mod:`.planning.closed_form_search`: the closed-form mechanism (a planar 3R, the paper's arm):
  a grid search over the self-motion of a point;
- :mod:`.linear.sampled_impact`: the sampled linear impact model (joint space, the controller's
  torque held over each control period, exact by the matrix exponential);
- :mod:`.linear.sampled_simulation`: its time stepping (contact, peak and separation found between
  periods), also batched;
- :mod:`.linear.sampled_stability`: the stability limit on h1 of the sampled loop;
- :mod:`.linear.error_budget`: the 1-D model's error split into its causes by the linear model;
- :mod:`.linear.hermite`: cubic Hermite peaks and zero crossings between samples of a value and
  rate;
- :mod:`.model.robots`: the arms known by name (``paper_3r``, ``planar_4r``, ``panda``) and
  loading;
- :mod:`.model.serial_chain`: H and J of any revolute chain, batched over configurations;
- :mod:`.measures.task_indices`: the indices of eqs. 15, 33–37 at one configuration, 2-D or 3-D
  task;
- :mod:`.law.damping_nd`: one control cycle of eqs. 16–20 for a task of any dimension;
- :mod:`.planning.null_space`: the searched mechanism (r ≥ 2: many-start search of the
  self-motion along the null space);
- :mod:`.planning.traced_self_motion`: the traced mechanism (r = 1 without a closed form);
- :mod:`.planning.chain_search`: what the traced and searched mechanisms share (starts, criterion,
  answer);
- :mod:`.planning.null_space_search`: its local search numerics (inverse kinematics, the steppers'
  driver, the free-joint grid, shoulder flips);
- :mod:`.planning.ascent`: its steppers (batched quasi-Newton screening, tangent-space Newton
  polish);
- :mod:`.planning.criterion_batch`: a planner criterion and its analytic gradient for many
  configurations; :mod:`.measures.task_batch` and :mod:`.planning.task_gradient` their task-space
  matrices and derivatives; :mod:`.measures.batch_linalg`: small batched Cholesky solves and
  inverses;
- :mod:`.model.link_frames`: every URDF joint's parent → child transform (/tf, /tf_static);
- :mod:`.planning.planner_choice`: the one planner entry (``impact_planner``), the mechanism chosen
  by the self-motion's dimension r = n − d and the chain's geometry;
- :mod:`.planning.contact_configuration`: inverse kinematics onto a contact point, and the
  neighbours of a configuration along the null space.
"""

from .law.damping import TorqueSplit, damping_torque, scaled_damping_torque, split_net_null
from .law.operational import (
    OperationalInertia,
    SingularConfigurationError,
    effective_mass_free,
    effective_mass_locked,
    inverse_task_mass,
    operational_inertia,
    unit_direction,
)
from .measures.impact_1d import ImpactPrediction, predict_impact
from .measures.indices import (
    ImpactConditions,
    cartesian_damping,
    damping_map,
    damping_to_mass_ratio,
    effective_damping,
    effective_stiffness_ratio,
    task_space_damping,
)
from .model import paper
from .model.arm import ArmModel, Kinematics, default_urdf_path
from .model.planar_chain import PlanarChain, UnreachableError, wrap_angle

__all__ = [
    "ArmModel",
    "ImpactConditions",
    "ImpactPrediction",
    "Kinematics",
    "OperationalInertia",
    "PlanarChain",
    "SingularConfigurationError",
    "TorqueSplit",
    "UnreachableError",
    "cartesian_damping",
    "damping_map",
    "damping_to_mass_ratio",
    "damping_torque",
    "default_urdf_path",
    "effective_damping",
    "effective_mass_free",
    "effective_mass_locked",
    "effective_stiffness_ratio",
    "inverse_task_mass",
    "operational_inertia",
    "paper",
    "predict_impact",
    "scaled_damping_torque",
    "split_net_null",
    "task_space_damping",
    "unit_direction",
    "wrap_angle",
]
