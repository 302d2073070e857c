"""Arm execution in MuJoCo: set-up, simulation, policies, runner."""
