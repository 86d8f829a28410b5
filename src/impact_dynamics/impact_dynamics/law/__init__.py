"""The control law of Section 3: the operational inertia and J_H⁺ (eqs. 6–8, 15), the damping
torque and its net/null split (eqs. 16–20) for any task, its 2-D float cycle, saturation.
"""
