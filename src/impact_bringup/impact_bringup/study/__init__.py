"""Impact maps at scale, no DDS: the surface, one case (plans, the nominal posture, lockstep
impacts of the simulator's stepper and the controller's law), the resumable result store, the
Dask engine, the progress bar, the maps and summary, and the command
(``python -m impact_bringup.study``); the detection-delay report."""
