"""Impact planning (Section 4): the request and the answer, the one planner (``ImpactPlanner``,
built by ``planner_choice.impact_planner``) whose self-motion is explored by one mechanism
chosen by r = n − d (the planar 3R's closed form, traced curves for r = 1, a many-start search
for r ≥ 2) and their numerics, moves on the self-motion.
"""
