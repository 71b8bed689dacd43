"""What the scan planner runs with."""
