"""The humanoid robot: spec, MJCF model and simulator."""
