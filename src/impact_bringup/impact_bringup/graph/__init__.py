"""The suite's ROS graph: its node processes (one per node, or the lockstep pair in one
container), the container executable, the job's private DDS domain, the Fast DDS discovery
profile, and the job's client of the graph."""
