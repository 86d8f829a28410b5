"""The sampled linear impact model: the held 1 kHz law at the contact configuration, its time
stepping, the same model linearised at every period along its path with the controller's
torque saturation (path_impact), the stability limit on h1, the 1-D model's error budget,
Hermite peaks.
"""
