"""The arm: the paper's constants, the URDF model (Pinocchio), the named robots, batched H and J
of a serial or planar chain, the planar 3R's closed forms, the link frames.
"""
