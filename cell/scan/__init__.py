"""The laser scan along the seam: executed by the simulated robot, validated against the scene, exported as URScript."""
