"""The impact indices of eqs. 33–37 (one configuration and batched) and the paper's 1-D impact
model (eq. 35).
"""
