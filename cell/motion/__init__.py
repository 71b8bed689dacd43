"""Moving the arm: kinematics, inverse kinematics, reach and clearance checks, timed trajectories,
collision-free paths, view tours."""

import lazy_loader

# imported on first use: a module of the package costs only what it imports itself
__getattr__, __dir__, __all__ = lazy_loader.attach(__name__, submod_attrs={
    "kinematics": ["ArmKinematics"],
    "ik": ["IKOptions", "IKResult", "solve_ik", "solve_ik_all"],
    "planning": ["MotionPlanningOptions", "NoClearPath", "plan_clear_path"],
    "reachability": ["ReachChecker"],
    "tour": ["order_views"],
    "trajectory": ["JointLimits", "JointTrajectory", "check_limits", "plan_motion"],
})
