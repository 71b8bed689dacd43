"""Moving the arm: kinematics, inverse kinematics, reach and clearance checks, timed trajectories, collision-free paths, view tours."""
