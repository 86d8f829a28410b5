"""Impact planning (Section 4): the request and the answer, the one planner entry chosen by the
self-motion's dimension, the traced (r = 1) and the searched (r ≥ 2) self-motion and its
numerics, moves on the self-motion.
"""
