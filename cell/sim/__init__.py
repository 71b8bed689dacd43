"""The simulated cell: the scene's MJCF, the robot, the tools on its flange, the marker sheets, rendering and visibility."""
